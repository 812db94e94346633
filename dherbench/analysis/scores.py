"""One run's scores (final success, AUC, early AUC, drop from the peak, success at an x or over a window) and a
cell's, over its complete runs.

The figures, the sweep figure and the report score runs the same way; this is the one place that says how.
"""

from __future__ import annotations

import math

import numpy as np

from . import stats

FINAL_FRACTION = 0.1  # final success: the mean over the last 10% of a run's epochs (at least its last)
EARLY_FRACTION = 0.2  # "early", "at the beginning": the first 20% of training (800 episodes on Dy-Snake's 4,000)


def run_score(x: np.ndarray, y: np.ndarray, metric) -> float:
    """One run's score: ``metric`` final, auc, early, drop, the success at an x value, or the mean success over
    an (x from, x to) window (NaN where the run does not reach it)."""
    keep = ~np.isnan(y)
    x, y = x[keep], y[keep]
    if metric == "final":
        return stats.final_score(y, FINAL_FRACTION)
    if metric == "auc":
        return stats.normalised_auc(x, y)
    if metric == "early":
        k = max(2, math.ceil(EARLY_FRACTION * len(y)))
        return stats.normalised_auc(x[:k], y[:k])
    if metric == "drop":
        return peak_drop(y)
    if isinstance(metric, tuple):
        start, end = (float(v) for v in metric)
        inside = (x >= start - 1e-9) & (x <= end + 1e-9)
        if len(x) == 0 or end > x[-1] + 1e-9 or not inside.any():
            return math.nan
        return float(np.mean(y[inside]))
    target = float(metric)
    if len(x) == 0 or target > x[-1] + 1e-9:
        return math.nan
    return float(y[int(np.argmin(np.abs(x - target)))])


def peak_drop(y: np.ndarray) -> float:
    """How far a curve ends below its best: its height at its peak minus its final success (> 0: it decreased).

    The peak is the window (the final-success window's share of the points) with the highest mean over the
    even-numbered evaluations, and its height is the mean of the odd-numbered ones in that window: a peak picked
    and measured on the same noisy evaluations would sit above the curve by chance (about +0.05 for a flat curve
    at 0.9 from 20 test episodes a point), one picked on half of them and measured on the other half does not.
    """
    y = np.asarray(y, dtype=float)
    even, odd = y[0::2], y[1::2]
    n = min(len(even), len(odd))
    if n == 0:
        return math.nan
    k = max(1, math.ceil(FINAL_FRACTION * n))
    peak = int(np.argmax(np.convolve(even[:n], np.ones(k) / k, mode="valid")))
    return float(np.mean(odd[peak:peak + k]) - stats.final_score(y, FINAL_FRACTION))


def cell_scores(data, method: str, metric, variant: str | None = None) -> np.ndarray:
    """Per complete run of ``method`` (or of its ``variant``) in a figure: its score (NaN where the metric does
    not reach)."""
    m = data.cell(method, variant)
    if m is None:
        return np.zeros(0)
    return np.array([run_score(m.x, m.matrix[i], metric) for i, c in enumerate(m.complete) if c])

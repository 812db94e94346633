"""One run's scores (final success, AUC, early AUC, success at an x) and a cell's, over its complete runs.

The figures, the sweep figure and the report score runs the same way; this is the one place that says how.
"""

from __future__ import annotations

import math

import numpy as np

from . import stats

FINAL_FRACTION = 0.1  # final success: the mean over the last 10% of a run's epochs (at least its last)
EARLY_FRACTION = 0.2  # "early", "at the beginning": the first 20% of training (800 episodes on Dy-Snake's 4,000)


def run_score(x: np.ndarray, y: np.ndarray, metric) -> float:
    """One run's score: ``metric`` final, auc, early, or the success at an x value (NaN where it does not reach)."""
    keep = ~np.isnan(y)
    x, y = x[keep], y[keep]
    if metric == "final":
        return stats.final_score(y, FINAL_FRACTION)
    if metric == "auc":
        return stats.normalised_auc(x, y)
    if metric == "early":
        k = max(2, math.ceil(EARLY_FRACTION * len(y)))
        return stats.normalised_auc(x[:k], y[:k])
    target = float(metric)
    if len(x) == 0 or target > x[-1] + 1e-9:
        return math.nan
    return float(y[int(np.argmin(np.abs(x - target)))])


def cell_scores(data, method: str, metric, variant: str | None = None) -> np.ndarray:
    """Per complete run of ``method`` (or of its ``variant``) in a figure: its score (NaN where the metric does
    not reach)."""
    m = data.cell(method, variant)
    if m is None:
        return np.zeros(0)
    return np.array([run_score(m.x, m.matrix[i], metric) for i, c in enumerate(m.complete) if c])

"""Statistics over seeds: bootstrap confidence intervals, IQM, probability of improvement.

Every interval is a 95% percentile bootstrap (``scipy.stats.bootstrap``, 2,000
resamples, a fixed seed so a report is reproducible). Samples are resampled
independently of each other: for a difference between two methods, or a
statistic pooled over several tasks ("strata"), each (method, task) cell's
seeds are resampled on their own, which is rliable's stratified bootstrap.

IQM and probability of improvement follow rliable's definitions (Agarwal et
al., 2021): IQM is the 25%-trimmed mean over runs; P(X > Y) is the
Mann-Whitney probability that a run of X scores above a run of Y (ties count
half), averaged over tasks. rliable itself is not used: its 1.2.0 release pins
arch < 8, and arch 7.2 fails to import under pandas 3 (measured).

A sample with fewer than 2 values has no interval (NaN bounds); callers treat
that as "not enough data".

What a figure draws around a mean over seeds is ``seed_intervals``: the
bootstrap CI from ``MIN_SEEDS_FOR_CI`` seeds on, the seeds' range below, where a
resampled "95% CI" of so few values would be only their range anyway. Every
figure's bars and bands, and the words their captions use for them, come from
here.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats as sps

CONFIDENCE = 0.95
N_RESAMPLES = 2000
SEED = 0
IQM_TRIM = 0.25
# IQM trims int(IQM_TRIM * n) runs from each end: none below 4 runs, where it is the mean and is not shown as an IQM
IQM_MIN_RUNS = 4
MIN_SEEDS_FOR_CI = 3  # a figure's interval: a bootstrap CI from this many seeds on, the seeds' range below
SEED_INTERVAL = f"a 95% bootstrap CI from {MIN_SEEDS_FOR_CI} seeds on, the seeds' range below"  # as captions say it


@dataclass(frozen=True)
class Estimate:
    """A point estimate with its 95% interval (NaN bounds: too few values for one)."""

    value: float
    low: float
    high: float
    n: tuple[int, ...] = ()  # sample sizes behind it

    @property
    def has_ci(self) -> bool:
        return not (math.isnan(self.low) or math.isnan(self.high))

    def format(self, digits: int = 2) -> str:
        if math.isnan(self.value):
            return "-"
        if not self.has_ci:
            return f"{self.value:.{digits}f}"
        return f"{self.value:.{digits}f} [{self.low:.{digits}f}, {self.high:.{digits}f}]"


def bootstrap(samples: Sequence[np.ndarray], statistic: Callable, *, seed: int = SEED) -> Estimate:
    """``statistic(*samples, axis=-1)`` with a percentile bootstrap interval over independent resamples.

    ``statistic`` must be vectorised: it gets arrays of shape (..., n_i) and reduces the last axis.
    """
    samples = [np.asarray(s, dtype=float).ravel() for s in samples]
    sizes = tuple(len(s) for s in samples)
    if not samples or min(sizes) == 0:
        return Estimate(math.nan, math.nan, math.nan, sizes)
    value = float(statistic(*samples, axis=-1))
    if min(sizes) < 2:
        return Estimate(value, math.nan, math.nan, sizes)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # degenerate (all-equal) samples: the interval is the point
        result = sps.bootstrap(samples, statistic, n_resamples=N_RESAMPLES, confidence_level=CONFIDENCE,
                               method="percentile", vectorized=True, paired=False, axis=-1,
                               rng=np.random.default_rng(seed))
    low, high = float(result.confidence_interval.low), float(result.confidence_interval.high)
    # The percentile interval of a constant sample is that constant; guard float noise around the point.
    return Estimate(value, min(low, value), max(high, value), sizes)


def _mean(x, axis=-1):
    return np.mean(x, axis=axis)


def mean(values) -> Estimate:
    """Mean over seeds with its bootstrap interval."""
    return bootstrap([values], _mean)


def iqm(values) -> Estimate:
    """Interquartile mean (rliable's IQM: 25% trimmed from each end) with its interval."""
    return bootstrap([values], lambda x, axis=-1: sps.trim_mean(x, IQM_TRIM, axis=axis))


def pooled_mean(strata: Sequence) -> Estimate:
    """Mean over strata (tasks) of each stratum's mean over seeds; seeds resampled within each stratum."""
    k = len(strata)

    def statistic(*xs, axis=-1):
        return sum(np.mean(x, axis=axis) for x in xs) / k

    return bootstrap(list(strata), statistic)


def pooled_difference(pairs: Sequence[tuple]) -> Estimate:
    """Mean over strata of mean(a) - mean(b), every (stratum, side) resampled on its own."""
    k = len(pairs)

    def statistic(*xs, axis=-1):
        return sum(np.mean(xs[2 * i], axis=axis) - np.mean(xs[2 * i + 1], axis=axis) for i in range(k)) / k

    return bootstrap([s for pair in pairs for s in pair], statistic)


def _prob_greater(x, y):
    """P(X > Y) + P(X = Y) / 2 over all pairs, vectorised over leading axes."""
    gt = (x[..., :, None] > y[..., None, :]).mean(axis=(-2, -1))
    eq = (x[..., :, None] == y[..., None, :]).mean(axis=(-2, -1))
    return gt + 0.5 * eq


def probability_of_improvement(pairs: Sequence[tuple]) -> Estimate:
    """rliable's P(X > Y), averaged over strata, with its bootstrap interval."""
    k = len(pairs)

    def statistic(*xs, axis=-1):
        return sum(_prob_greater(xs[2 * i], xs[2 * i + 1]) for i in range(k)) / k

    return bootstrap([s for pair in pairs for s in pair], statistic)


def mean_band(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per column of a (seeds x points) matrix with NaN for absent values: mean, CI low, CI high, count.

    Columns with the same set of present seeds are bootstrapped together (one
    vectorised call per pattern); a column with one value has NaN bounds.
    """
    matrix = np.asarray(matrix, dtype=float)
    n_points = matrix.shape[1] if matrix.ndim == 2 else 0
    mean_ = np.full(n_points, np.nan)
    low, high = np.full(n_points, np.nan), np.full(n_points, np.nan)
    present = ~np.isnan(matrix)
    count = present.sum(axis=0) if n_points else np.zeros(0, dtype=int)
    patterns: dict[bytes, list[int]] = {}
    for j in range(n_points):
        if count[j]:
            patterns.setdefault(present[:, j].tobytes(), []).append(j)
    for columns in patterns.values():
        rows = present[:, columns[0]]
        block = matrix[np.ix_(rows, columns)]
        mean_[columns] = block.mean(axis=0)
        if block.shape[0] < 2:
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = sps.bootstrap((block,), _mean, n_resamples=N_RESAMPLES, confidence_level=CONFIDENCE,
                                   method="percentile", vectorized=True, axis=0, rng=np.random.default_rng(SEED))
        low[columns] = np.minimum(result.confidence_interval.low, mean_[columns])
        high[columns] = np.maximum(result.confidence_interval.high, mean_[columns])
    return mean_, low, high, count


def seed_intervals(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per column of a (seeds x points) matrix with NaN for absent values: the mean over the seeds present and
    the interval a figure draws around it, a 95% bootstrap CI from ``MIN_SEEDS_FOR_CI`` seeds on, the seeds'
    range below (one seed: its value), NaN without seeds; and the count of seeds."""
    matrix = np.asarray(matrix, dtype=float)
    mean_, low, high, count = mean_band(matrix)
    few = (count > 0) & (count < MIN_SEEDS_FOR_CI)
    if few.any():
        low[few] = np.nanmin(matrix[:, few], axis=0)
        high[few] = np.nanmax(matrix[:, few], axis=0)
    return mean_, low, high, count


def seed_interval(values) -> tuple[float, float, float] | None:
    """(mean, low, high) of one score per seed, as ``seed_intervals`` draws it; None: no seed."""
    values = np.asarray(values, dtype=float)
    if len(values) == 0:
        return None
    mean_, low, high, _ = seed_intervals(values[:, None])
    return float(mean_[0]), float(low[0]), float(high[0])


def band_label(n: int) -> str:
    """What the band around a curve of ``n`` seeds is (one seed's range is the curve itself: no band)."""
    if n >= MIN_SEEDS_FOR_CI:
        return "band: 95% bootstrap CI"
    if n >= 2:
        return f"band: range of the {n} seeds"
    return "no band"


def final_score(y: np.ndarray, fraction: float = 0.1) -> float:
    """Mean of the last ``fraction`` of a curve's points (at least the last point)."""
    y = np.asarray(y, dtype=float)
    if len(y) == 0:
        return math.nan
    k = max(1, math.ceil(fraction * len(y)))
    return float(np.mean(y[-k:]))


def normalised_auc(x: np.ndarray, y: np.ndarray) -> float:
    """Area under y(x) by the trapezoid rule divided by the x span: in [0, 1] for y in [0, 1]."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if len(y) == 0:
        return math.nan
    if len(y) == 1 or x[-1] == x[0]:
        return float(np.mean(y))
    return float(np.trapezoid(y, x) / (x[-1] - x[0]))

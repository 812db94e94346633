"""A claim's tests evaluated on the figures' runs: each test's estimate with its 95% CI, and its verdict.

A test is *supported* when the whole CI lies inside the region its claim asserts, *contradicted* when the whole
CI lies outside it, *inconclusive* otherwise; it has no data when a cell it needs has fewer than ``MIN_SEEDS``
complete seeds. Every region is open ("> 0", "< 0.5", "within 0.1"), so its border lies outside it: a CI of
[0, 0], every run on both sides at 1.00 (a tie at a bound of the score), contradicts "DHER outperforms X". A claim
is contradicted if any test is, supported if every test is, and inconclusive otherwise ("no data: ..." when tests
lack data, with how the tests that have data came out).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import stats
from .claims import CLAIMS, LIKE_FOR_LIKE, MIN_SEEDS, Claim, Test
from .figure_data import FigureData
from .load import without_task
from .scores import cell_scores


@dataclass
class TestResult:
    test: Test
    verdict: str  # supported, contradicted, inconclusive, no data
    estimate: stats.Estimate | None = None
    poi: stats.Estimate | None = None
    missing: list[tuple[str, str, str]] = field(default_factory=list)  # (figure id, legend, why)
    warnings: list[str] = field(default_factory=list)


@dataclass
class ClaimResult:
    claim: Claim
    verdict: str
    tests: list[TestResult]
    # another reading's name -> (its verdict, its tests' results); empty: the claim has one reading only
    alternatives: dict[str, tuple[str, list[TestResult]]] = field(default_factory=dict)

    @property
    def headline(self) -> str:
        return _headline(self.verdict, self.tests)

    def reading_headline(self, name: str) -> str:
        """The verdict in reading ``name`` (READINGS), "-" where the claim is not read that way."""
        if name == LIKE_FOR_LIKE:
            return self.headline
        if name not in self.alternatives:
            return "-"
        return _headline(*self.alternatives[name])

    def reading_seeds(self, name: str) -> str:
        """The complete seeds per cell behind the verdict in reading ``name``: "3 seeds", "2-3 seeds"; "" where
        no test has data or the claim is not read that way. A verdict from 3 seeds is not one from 10."""
        tests = self.tests if name == LIKE_FOR_LIKE else self.alternatives.get(name, (None, []))[1]
        counts = [n for t in tests if t.estimate is not None for n in t.estimate.n]
        if not counts:
            return ""
        low, high = min(counts), max(counts)
        return f"{low} seed{'s' if high > 1 else ''}" if low == high else f"{low}-{high} seeds"

    def reading_summary(self, name: str, style=str) -> str:
        """The verdict in reading ``name`` (set in ``style``) with the seeds behind it, for the summaries."""
        seeds = self.reading_seeds(name)
        return style(self.reading_headline(name)) + (f" ({seeds})" if seeds else "")


def _headline(verdict: str, tests: list[TestResult]) -> str:
    """The verdict, and for an undecided claim what is missing and how the tests that have data came out (so a
    claim waiting on cells a later grid runs still says what the runs so far show)."""
    if verdict == "inconclusive":
        missing = [m for t in tests for m in t.missing]
        if missing:
            decided = [t.verdict for t in tests if t.verdict != "no data"]
            tally = ", ".join(f"{decided.count(v)} {v}" for v in ("supported", "contradicted", "inconclusive")
                              if v in decided)
            so_far = f"; tests with data: {len(decided)} of {len(tests)}, {tally}" if decided else ""
            return f"inconclusive (no data: {group_missing(missing)}{so_far})"
    return verdict


def group_missing(missing: list[tuple[str, str, str]]) -> str:
    """[(fig, legend, why)] -> 'fewer than 2 complete seeds in fig 3a (DDPG, DHER), fig 6 (DQN)'."""
    groups: dict[str, dict[str, list[str]]] = {}
    for figure_id, legend, why in missing:
        names = groups.setdefault(why, {}).setdefault(figure_id, [])
        if legend not in names:
            names.append(legend)
    return "; ".join(f"{why} in " + ", ".join(f"fig {f} ({', '.join(names)})" for f, names in figs.items())
                     for why, figs in groups.items())


def _legend(data: FigureData, method: str, variant: str | None = None) -> str:
    m = data.cell(method, variant)
    return m.legend if m is not None else method + (f" ({variant})" if variant else "")


TIE = "a tie"  # a warning's start: every run on both sides scores the same


def tie_warning(value: float) -> str:
    """Why a "greater" test with every run on both sides at ``value`` is contradicted: no difference at all, and at
    0 or 1 none was possible (the score's bound)."""
    bound = " at a bound" if value in (0.0, 1.0) else ""
    return f"{TIE}{bound}: every run on both sides scores {value:.2f}"


def decide(kind: str, low: float, high: float, threshold: float = 0.0, center: float = 0.0) -> str:
    """A test's verdict from its statistic's CI [low, high]: inside the open region its kind asserts (supported),
    wholly outside it, border included (contradicted), or across the border (inconclusive)."""
    t = threshold
    if kind == "greater":  # statistic > 0
        return "supported" if low > 0 else "contradicted" if high <= 0 else "inconclusive"
    if kind == "below":  # statistic < t
        return "supported" if high < t else "contradicted" if low >= t else "inconclusive"
    if kind == "above":  # statistic > t
        return "supported" if low > t else "contradicted" if high <= t else "inconclusive"
    if kind == "close":  # |statistic - center| < t
        lo, hi = low - center, high - center
        return "supported" if (-t < lo and hi < t) else "contradicted" if (lo >= t or hi <= -t) else "inconclusive"
    raise ValueError(f"unknown test kind {kind!r}; choose one of greater, below, above, close")


def _metric_end(metric) -> str:
    """Where a metric needs a run to reach: an x value, a window's end, or (a named score) the metric itself."""
    if isinstance(metric, str):
        return metric
    return f"{metric[1]:g}" if isinstance(metric, tuple) else f"{metric:g}"


def evaluate_test(test: Test, figures: dict[str, FigureData]) -> TestResult:
    missing, warnings, samples = [], [], []
    schedules = set()
    for side in (test.a, test.b):
        row = []
        for figure_id, method, *variant in side:
            variant = variant[0] if variant else None
            data = figures.get(figure_id)
            if data is None:  # a figure the caller did not draw: nothing to score
                missing.append((figure_id, method + (f" ({variant})" if variant else ""), "no figure data"))
                row.append(np.zeros(0))
                continue
            scores = cell_scores(data, method, test.metric, variant)
            valid = scores[~np.isnan(scores)]
            if len(valid) < MIN_SEEDS:
                why = f"fewer than {MIN_SEEDS} complete seeds"
                if len(scores) and not len(valid):
                    end = _metric_end(test.metric)
                    why = f"runs too short for {end}" if isinstance(test.metric, str) else f"runs end before x = {end}"
                missing.append((figure_id, _legend(data, method, variant), why))
            row.append(valid)
            if data.selection is not None and data.selection.schedule is not None:
                schedules.add((data.spec.task, data.selection.schedule))
        samples.append(row)
    if missing:
        return TestResult(test, "no data", missing=missing)
    if len({task for task, _ in schedules}) > 1:  # another task is another task: compare how they trained
        schedules = {(None, without_task(key)) for _, key in schedules}
    if len(schedules) > 1 and test.metric != "final":
        warnings.append("the compared cells were trained on different schedules")
    a, b = samples
    if b:
        scored = np.concatenate([*a, *b])
        if test.kind in ("greater", "above") and np.all(scored == scored[0]):  # contradicted by a tie: say so
            warnings.append(tie_warning(float(scored[0])))
        estimate = stats.pooled_difference(list(zip(a, b)))
        poi = stats.probability_of_improvement(list(zip(a, b)))
    else:
        estimate, poi = stats.pooled_mean(a), None
    verdict = decide(test.kind, estimate.low, estimate.high, test.threshold, test.center)
    return TestResult(test, verdict, estimate, poi, warnings=warnings)


def combine(results: list[TestResult]) -> str:
    verdicts = [r.verdict for r in results]
    if "contradicted" in verdicts:
        return "contradicted"
    if verdicts and all(v == "supported" for v in verdicts):
        return "supported"
    return "inconclusive"


def evaluate_claims(figures: dict[str, FigureData], claims: tuple[Claim, ...] = CLAIMS) -> list[ClaimResult]:
    """Each claim's verdict in each of its readings (default: the paper's claims as the verdicts table reads them)."""
    results = []
    for claim in claims:
        tests = [evaluate_test(t, figures) for t in claim.tests]
        alternatives = {}
        for reading in claim.alternatives:
            evaluated = [evaluate_test(t, figures) for t in reading.tests]
            alternatives[reading.name] = (combine(evaluated), evaluated)
        results.append(ClaimResult(claim, combine(tests), tests, alternatives))
    return results

"""REPORT.md: per figure a table of scores, and a verdict on each of the paper's claims.

Scores per complete run (runs still training are counted, not scored):
- final success: mean test success over the last 10% of the run's epochs (at
  least its last epoch);
- AUC: area under the test-success curve over the evaluated epochs divided by
  their span (trapezoid rule), in [0, 1]; "early AUC" is the same over the first
  20% of the evaluated points;
- success at x: the value at the evaluated point nearest x (e.g. epoch 5).

Each claim is a list of tests. A test is a statistic (a mean over seeds, or a
difference of means; pooled over tasks where a claim speaks of several) with
its 95% bootstrap CI, and the region the claim asserts (> 0, < threshold,
within a margin). A test is *supported* when the whole CI lies inside that
region, *contradicted* when the whole CI lies outside it, *inconclusive*
otherwise; it has no data when a cell it needs has fewer than 2 complete seeds.
A claim is contradicted if any test is, supported if every test is, and
inconclusive otherwise ("no data: ..." when tests lack data, with how the tests that have data came out).

A claim may be read more than one way (``Reading``): *like for like* (the
grids' own cells: every method sees the live goal; on Dy-Snake every DQN trains
with the companion's Huber loss), *as published* (Figure 3's baselines read the
goal at reset, its ``published`` variant, beside DHER live) and *squared TD
loss* (every Dy-Snake cell with DQN's TD loss squared, the grids' ``squared``
variants). A cell of a test names its variant as a third element: ("3a",
"her", "published"). The sections "Why the paper's Figure 3 looks as it does"
and "Why Dy-Snake's DQN fails" test the goal-view and the TD-loss hypotheses the
same way and say what the data show, "no" included.

The report is a function of the stored runs and the code: the same runs give
the same bytes (no clock, and the commit named is the last one that changed
the analysis code or the grids, not the checkout's head).
"""

from __future__ import annotations

import math
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..environments import get_task
from ..experiment import provenance, store
from ..baselines.methods import METHODS
from . import stats
from .figures import FIGURES, FINAL_FRACTION, FigureData, MethodData, figure_data, make_figures
from .load import load, without_task

EARLY_FRACTION = 0.2  # "early", "at the beginning": the first 20% of training (800 episodes on Dy-Snake's 4,000)
WORKS = 0.5  # "works well" / "a good result": mean success >= 0.5; "fails", "does not work well": below
ZERO = 0.05  # "stays at 0": mean success over training below 0.05 (1 test episode in 20)
CLOSE = 0.1  # "close", "approaches", "no benefit": a difference within 0.1
MIN_SEEDS = 2
# The report names the packages that made the runs (provenance's list) and those that made the report itself.
PACKAGES = (*provenance.PACKAGES, "pandas", "pyarrow", "matplotlib")
METRIC_NAMES = {"final": "final success", "auc": "AUC", "early": "early AUC (first 20% of training)"}


@dataclass(frozen=True)
class Test:
    """One checkable part of a claim; ``a`` and ``b`` are (figure id, method) cells, one per task."""

    label: str
    kind: str  # greater (a - b > 0), below / above (a or a - b against threshold), close (|a - b| < threshold)
    metric: str | float  # "final", "auc", "early", or an x value (success at that epoch / episode)
    a: tuple[tuple, ...]  # cells (figure id, method) or (figure id, method, variant)
    b: tuple[tuple, ...] = ()
    threshold: float = 0.0
    note: str = ""


@dataclass(frozen=True)
class Reading:
    """Another reading of a claim: the same claim tested on other cells (e.g. the baselines as published)."""

    name: str  # a column of the verdicts table (READINGS)
    tests: tuple[Test, ...]
    text: str  # how the claim was turned into these tests


@dataclass(frozen=True)
class Claim:
    number: int
    text: str
    tests: tuple[Test, ...]  # like for like: the grids' own cells
    reading: str  # how the claim was turned into tests
    alternatives: tuple[Reading, ...] = ()


LIKE_FOR_LIKE, AS_PUBLISHED, SQUARED_LOSS = "like for like", "as published", "squared TD loss"
READINGS = (LIKE_FOR_LIKE, AS_PUBLISHED, SQUARED_LOSS)  # the verdicts table's columns, in this order


def _d(method: str) -> str:
    return METHODS[method].legend("ddpg")


def _q(method: str) -> str:
    return METHODS[method].legend("dqn")


def _cells(figures, method, variant=None):
    return tuple((f, method) if variant is None else (f, method, variant) for f in figures)


ROBOT = ("3a", "3b", "3c")
PUBLISHED = "published"  # fig3's variant: the baselines as the paper ran them (goal read at reset)
SQUARED = "squared"  # snake's and herplus's variant: every cell with DQN's TD loss squared
GOAL_VIEW_BASELINES = ("plain", "her", "dense", "dense2")  # the baselines fig3 runs in both goal views
HYPOTHESIS_BASELINES = ("plain", "her")  # the goal-view hypothesis: the paper's sparse-reward baselines ...
DENSE_BASELINES = ("dense", "dense2")  # ... and, asked the same way, its dense-reward ones


def _as_published(method: str) -> str | None:
    return PUBLISHED if method in GOAL_VIEW_BASELINES else None


def _claim1(published: bool) -> tuple[Test, ...]:
    tests = []
    for f in ROBOT:
        for b in ("plain", "her", "dense", "dense2"):
            variant = _as_published(b) if published else None
            cell = (f, b) if variant is None else (f, b, variant)
            name = _d(b) + (" as published" if variant else "")
            tests.append(Test(f"{f}: DHER > {name}", "greater", "final", ((f, "dher"),), (cell,)))
    return tuple(tests)

_CLAIM5 = (Test(f"fig 4: DHER success at epoch 5 > {WORKS}", "above", 5.0, (("4", "dher"),), threshold=WORKS),
           Test("final DHER: v=0.001 (fig 4) > v=0.011 (fig 3a)", "greater", "final", (("4", "dher"),),
                (("3a", "dher"),), note="paper: about +0.15"))


def _claim6(published: bool) -> tuple[Test, ...]:
    def c(method):
        return ("5", method, PUBLISHED) if published else ("5", method)

    name = " as published" if published else ""
    return (Test("final DHER: v=0.011 (fig 3a) > v=0.016 (fig 5)", "greater", "final", (("3a", "dher"),),
                 (("5", "dher"),)),
            Test(f"fig 5: DDPG{name} AUC < {ZERO}", "below", "auc", (c("plain"),), threshold=ZERO),
            Test(f"fig 5: DDPG+HER{name} AUC < {ZERO}", "below", "auc", (c("her"),), threshold=ZERO))


def _claim7(variant: str | None) -> tuple[Test, ...]:
    """Claim 7's tests on Figure 6's cells, all of one TD loss (None: the grid's own, Huber)."""
    def c(method):
        return ("6", method) if variant is None else ("6", method, variant)

    return tuple(Test(f"AUC: DHER > {_q(b)}", "greater", "auc", (c("dher"),), (c(b),))
                 for b in ("plain", "her", "dense", "dense2")) + (
        Test("final: DQN > DQN+HER", "greater", "final", (c("plain"),), (c("her"),)),
        Test(f"final: DQN+HER < {WORKS}", "below", "final", (c("her"),), threshold=WORKS),
        Test(f"success at 800 episodes: |DHER - DQN| < {CLOSE}", "close", 800.0, (c("dher"),), (c("plain"),),
             threshold=CLOSE),
        Test("early AUC: DQN (dense) > DQN", "greater", "early", (c("dense"),), (c("plain"),)),
        Test("early AUC: DQN (dense-2) > DQN", "greater", "early", (c("dense2"),), (c("plain"),)),
        Test(f"final: DQN (dense) - DQN < {CLOSE}", "below", "final", (c("dense"),), (c("plain"),), threshold=CLOSE),
        Test(f"final: DQN (dense-2) - DQN < {CLOSE}", "below", "final", (c("dense2"),), (c("plain"),),
             threshold=CLOSE))


def _claim8(variant: str | None) -> tuple[Test, ...]:
    """Claim 8's tests on Figure 7's cells, all of one TD loss (None: the grid's own, Huber)."""
    def c(method):
        return ("7", method) if variant is None else ("7", method, variant)

    return (Test("early AUC: HER+ > DQN", "greater", "early", (c("herplus"),), (c("plain"),)),
            Test("early AUC: DHER > DQN", "greater", "early", (c("dher"),), (c("plain"),)),
            Test("AUC: DHER > HER+", "greater", "auc", (c("dher"),), (c("herplus"),)))


_SQUARED_READING = ("every cell with DQN's TD loss squared instead of Huber (`td_loss=squared`), the same tests; "
                    "DHER with the companion's assembly, as in the first reading.")

CLAIMS: tuple[Claim, ...] = (
    Claim(1, "Fig. 3: DHER outperforms all baselines on the three robotic tasks; the baselines do not catch up "
             "after thousands of iterations.",
          _claim1(published=False),
          "final success of DHER above each baseline's, on each of the three tasks (12 tests; "
          "final success because the claim is about where training ends); every method sees the live goal.",
          (Reading(AS_PUBLISHED, _claim1(published=True),
                   "the same 12 tests with the four baselines as published (the goal read at reset: with a dense "
                   "reward, the reward computed against it)."),)),
    Claim(2, "Vanilla DDPG is slightly better than DDPG+HER on these tasks.",
          (Test("3a-3c pooled: DDPG > DDPG+HER", "greater", "final", _cells(ROBOT, "plain"), _cells(ROBOT, "her")),),
          "final success of DDPG minus DDPG+HER, averaged over the three tasks (seeds resampled within each task); "
          "both see the live goal.",
          (Reading(AS_PUBLISHED, (Test("3a-3c pooled: DDPG > DDPG+HER, both as published", "greater", "final",
                                       _cells(ROBOT, "plain", PUBLISHED), _cells(ROBOT, "her", PUBLISHED)),),
                   "the same difference with both baselines as published (the goal read at reset)."),)),
    Claim(3, "Dense and dense-2 rewards do not work well.",
          tuple(Test(f"{f}: {_d(m)} < {WORKS}", "below", "final", ((f, m),), threshold=WORKS)
                for f in ROBOT for m in ("dense", "dense2")),
          f"final success of DDPG (dense) and DDPG (dense-2) below {WORKS} (\"works well\": at least half the test "
          "episodes succeed) on each robotic task; both see the live goal.",
          (Reading(AS_PUBLISHED, tuple(Test(f"{f}: {_d(m)} as published < {WORKS}", "below", "final",
                                            ((f, m, PUBLISHED),), threshold=WORKS)
                                       for f in ROBOT for m in ("dense", "dense2")),
                   "the same 6 tests with both dense baselines as published (the reward computed against the goal "
                   "read at reset)."),)),
    Claim(4, "DHER learns faster on Dy-Reaching and Dy-Circling than on Dy-Pushing.",
          (Test("AUC DHER: 3a > 3c", "greater", "auc", (("3a", "dher"),), (("3c", "dher"),)),
           Test("AUC DHER: 3b > 3c", "greater", "auc", (("3b", "dher"),), (("3c", "dher"),))),
          "\"learns faster\": a larger area under the success curve (same schedule on both sides).",
          (Reading(AS_PUBLISHED, (Test("AUC DHER: 3a > 3c", "greater", "auc", (("3a", "dher"),), (("3c", "dher"),)),
                                  Test("AUC DHER: 3b > 3c", "greater", "auc", (("3b", "dher"),), (("3c", "dher"),))),
                   "DHER sees the live goal in both readings (the companion code's rollout), so both verdicts rest "
                   "on the same runs."),)),
    Claim(5, "v = 0.001: DHER reaches a good result around epoch 5, about 15% better than at v = 0.011.",
          _CLAIM5,
          f"success at epoch 5 above {WORKS} (\"a good result\"), and final success at 0.001 above that at 0.011 "
          "(the direction is tested; the size is shown against the paper's +0.15).",
          (Reading(AS_PUBLISHED, _CLAIM5, "DHER sees the live goal in both readings (the companion code's rollout), "
                                          "so both verdicts rest on the same runs."),)),
    Claim(6, "v = 0.016: DHER is worse than at 0.011; DDPG and DDPG+HER stay at 0.",
          _claim6(published=False),
          f"final success of DHER lower at 0.016 than at 0.011; \"stay at 0\": mean success over the whole "
          f"training (AUC) below {ZERO}; every method sees the live goal.",
          (Reading(AS_PUBLISHED, _claim6(published=True),
                   "the same 3 tests with DDPG and DDPG+HER as published (the goal read at reset), DHER live."),)),
    Claim(7, "Dy-Snake: DHER best; DQN better than DQN+HER; HER fails; DQN approaches DHER around 800 episodes; "
             "dense rewards help early but not in the long run.",
          _claim7(None),
          f"every DQN with the companion's Huber loss; \"best\": the largest AUC (the paper itself says DQN catches "
          f"up late, so the whole curve is meant); \"fails\": final success below {WORKS}; \"approaches\": success "
          f"within {CLOSE} at 800 episodes; \"help early\": larger AUC over the first {EARLY_FRACTION:.0%} of "
          f"training; \"not in the long run\": final success no more than {CLOSE} above DQN's.",
          (Reading(SQUARED_LOSS, _claim7(SQUARED), _SQUARED_READING),)),
    Claim(8, "Dy-Snake: HER+ and DHER both beat DQN early; DHER slightly better than HER+.",
          _claim8(None),
          f"every DQN with the companion's Huber loss; \"early\": AUC over the first {EARLY_FRACTION:.0%} of "
          "training; \"slightly better\": a larger AUC (the paper speaks of efficiency).",
          (Reading(SQUARED_LOSS, _claim8(SQUARED), _SQUARED_READING),)),
)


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
            return f"inconclusive (no data: {_group_missing(missing)}{so_far})"
    return verdict


def _group_missing(missing: list[tuple[str, str, str]]) -> str:
    """[(fig, legend, why)] -> 'fewer than 2 complete seeds in fig 3a (DDPG, DHER), fig 6 (DQN)'."""
    groups: dict[str, dict[str, list[str]]] = {}
    for figure_id, legend, why in missing:
        names = groups.setdefault(why, {}).setdefault(figure_id, [])
        if legend not in names:
            names.append(legend)
    return "; ".join(f"{why} in " + ", ".join(f"fig {f} ({', '.join(names)})" for f, names in figs.items())
                     for why, figs in groups.items())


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


def cell_scores(data: FigureData, method: str, metric, variant: str | None = None) -> np.ndarray:
    """Per complete run of ``method`` (or of its ``variant``) in a figure: its score (NaN where the metric does
    not reach)."""
    m = data.cell(method, variant)
    if m is None:
        return np.zeros(0)
    return np.array([run_score(m.x, m.matrix[i], metric) for i, c in enumerate(m.complete) if c])


def _legend(data: FigureData, method: str, variant: str | None = None) -> str:
    m = data.cell(method, variant)
    return m.legend if m is not None else method + (f" ({variant})" if variant else "")


def evaluate_test(test: Test, figures: dict[str, FigureData]) -> TestResult:
    missing, warnings, samples = [], [], []
    schedules = set()
    for side in (test.a, test.b):
        row = []
        for figure_id, method, *variant in side:
            variant = variant[0] if variant else None
            data = figures[figure_id]
            scores = cell_scores(data, method, test.metric, variant)
            valid = scores[~np.isnan(scores)]
            if len(valid) < MIN_SEEDS:
                why = f"fewer than {MIN_SEEDS} complete seeds"
                if len(scores) and not len(valid):
                    why = f"runs end before x = {test.metric:g}"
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
        if test.kind == "greater" and np.all(scored == scored[0]):  # no interval can leave 0: say why
            warnings.append(f"a tie: every run on both sides scores {scored[0]:.2f}")
        estimate = stats.pooled_difference(list(zip(a, b)))
        poi = stats.probability_of_improvement(list(zip(a, b)))
    else:
        estimate, poi = stats.pooled_mean(a), None
    lo, hi = estimate.low, estimate.high
    t = test.threshold
    if test.kind == "greater":
        verdict = "supported" if lo > 0 else "contradicted" if hi < 0 else "inconclusive"
    elif test.kind == "below":
        verdict = "supported" if hi < t else "contradicted" if lo > t else "inconclusive"
    elif test.kind == "above":
        verdict = "supported" if lo > t else "contradicted" if hi < t else "inconclusive"
    elif test.kind == "close":
        verdict = "supported" if (-t < lo and hi < t) else "contradicted" if (lo > t or hi < -t) else "inconclusive"
    else:
        raise ValueError(f"unknown test kind {test.kind!r}")
    return TestResult(test, verdict, estimate, poi, warnings=warnings)


def combine(results: list[TestResult]) -> str:
    verdicts = [r.verdict for r in results]
    if "contradicted" in verdicts:
        return "contradicted"
    if verdicts and all(v == "supported" for v in verdicts):
        return "supported"
    return "inconclusive"


def evaluate_claims(figures: dict[str, FigureData]) -> list[ClaimResult]:
    results = []
    for claim in CLAIMS:
        tests = [evaluate_test(t, figures) for t in claim.tests]
        alternatives = {}
        for reading in claim.alternatives:
            evaluated = [evaluate_test(t, figures) for t in reading.tests]
            alternatives[reading.name] = (combine(evaluated), evaluated)
        results.append(ClaimResult(claim, combine(tests), tests, alternatives))
    return results


# The goal-view hypothesis: the paper's Figure 3 compares baselines that read the goal at reset (OpenAI
# Baselines' rollout) with a DHER that reads it every step (the companion code's rollout).
def _pooled(a_method, a_variant, b_method, b_variant) -> tuple[tuple, tuple]:
    return _cells(ROBOT, a_method, a_variant), _cells(ROBOT, b_method, b_variant)


def _hypothesis_tests(baselines: tuple[str, ...]) -> tuple[Test, ...]:
    """For each baseline: live > as published, DHER > it as published, DHER > it live (pooled over 3a-3c)."""
    return tuple(
        Test(f"3a-3c pooled: {_d(b)} live > {_d(b)} as published", "greater", "final",
             *_pooled(b, None, b, PUBLISHED)) for b in baselines) + tuple(
        Test(f"3a-3c pooled: DHER > {_d(b)} as published", "greater", "final",
             *_pooled("dher", None, b, PUBLISHED)) for b in baselines) + tuple(
        Test(f"3a-3c pooled: DHER > {_d(b)} live", "greater", "final", *_pooled("dher", None, b, None))
        for b in baselines)


HYPOTHESIS = _hypothesis_tests(HYPOTHESIS_BASELINES)
DENSE_HYPOTHESIS = _hypothesis_tests(DENSE_BASELINES)


_COSTS = {"supported": "costs it final success", "contradicted": "does not cost it final success",
          "inconclusive": "is not shown to cost it final success"}
_BEATS = {"supported": "beats it", "contradicted": "does not beat it", "inconclusive": "is not shown to beat it"}


def hypothesis_finding(results: list[TestResult], baselines: tuple[str, ...] = HYPOTHESIS_BASELINES) -> str:
    """What the hypothesis tests (``_hypothesis_tests(baselines)``, two baselines) say, in words, for both together
    and for each; "no" when the data say no. The tests pool Figures 3a-3c, so a baseline's answer can differ from
    the other's."""
    by = {r.test.label: r.verdict for r in results}
    n = len(baselines)
    hurt, beats_published, beats_live = (
        {b: by[t.label] for b, t in zip(baselines, _hypothesis_tests(baselines)[k * n:(k + 1) * n])}
        for k in range(3))
    if any(v == "no data" for v in by.values()):
        missing = _group_missing([m for r in results for m in r.missing])
        return (f"**Not decided yet**: the cells it needs lack complete runs ({missing}). "
                "`dherbench run goalview --dry-run` says what is left.")
    each = " ".join(f"{_d(b)}: reading the goal at reset {_COSTS[hurt[b]]}; DHER {_BEATS[beats_published[b]]} as "
                    f"published and {_BEATS[beats_live[b]]} with the live goal." for b in baselines)
    if all(v == "supported" for v in (*hurt.values(), *beats_published.values())):
        beaten = [_d(b) for b in baselines if beats_live[b] == "supported"]
        level = [_d(b) for b in baselines if beats_live[b] != "supported"]
        if not level:
            headline = ("**Partly.** Reading the goal at reset costs both baselines final success, and DHER beats the "
                        "baselines as published, but DHER also beats them like for like: the goal view widens the "
                        "paper's gap without making all of it.")
        elif not beaten:
            headline = ("**Yes.** Reading the goal at reset costs both baselines final success, and DHER beats them as "
                        "published but not like for like: the gap in the paper's Figure 3 is what the goal view makes, "
                        "not what DHER's replay adds.")
        else:
            headline = (f"**Mostly.** Reading the goal at reset costs both baselines final success, and DHER beats "
                        f"them as published; like for like DHER beats {' and '.join(beaten)} but not "
                        f"{' and '.join(level)}: against {' and '.join(level)} the paper's gap is what the goal view "
                        "makes.")
    elif all(v == "contradicted" for v in hurt.values()):
        headline = ("**No.** The baselines do no better with the live goal than as published: the goal view does not "
                    "explain the paper's Figure 3.")
    elif any(v == "supported" for v in hurt.values()):
        costly = [_d(b) for b in baselines if hurt[b] == "supported"]
        others = [_d(b) for b in baselines if hurt[b] != "supported"]
        headline = (f"**For {' and '.join(costly)}, not for {' and '.join(others)}.** Reading the goal at reset "
                    f"costs {' and '.join(costly)} final success, pooled over the three tasks; for "
                    f"{' and '.join(others)} the intervals do not show it.")
    else:
        headline = ("**Not shown.** The intervals do not establish that reading the goal at reset costs the baselines "
                    "final success; with more seeds the answer may change.")
    return f"{headline} {each} The table above gives each task."


def versions() -> dict[str, str]:
    return {name: provenance.package_version(name) or "not installed" for name in PACKAGES}


def cpu_types(frame: pd.DataFrame) -> list[tuple[str, int]]:
    """(CPU type, number of runs) over the stored runs, most runs first: a run's bits are reproducible on its own
    CPU type only (torch picks its float kernels by CPU). Runs written before provenance named the CPU (0.3.0)
    count as "not recorded"."""
    if frame.empty:
        return []
    counts: dict[str, int] = {}
    for config in frame.drop_duplicates("run_id")["config"]:
        cpu = (config.get("provenance") or {}).get("cpu") or {}
        name = (f"{cpu.get('model') or 'unknown model'}, torch kernels {cpu.get('torch_capability') or 'unknown'}"
                if cpu else "not recorded (written before 0.3.0)")
        counts[name] = counts.get(name, 0) + 1
    return sorted(counts.items(), key=lambda item: (-item[1], item[0]))


ANALYSIS_PATHS = ("dherbench/analysis", "dherbench/sweeps", "dherbench/baselines/methods.py",
                  "dherbench/environments/registry.py")  # the code a report is a function of (besides the runs)


def git_commit() -> str:
    """The last commit that changed the analysis code or the grids (not HEAD: committing a run does not change
    what a report of the same runs says), and whether the code has uncommitted changes."""
    root = Path(__file__).resolve().parents[2]
    if not (root / "pyproject.toml").is_file():  # an installed package: any repository around it is not ours
        return "unknown (an installed package, not a checkout)"
    try:
        sha = subprocess.run(["git", "log", "-1", "--format=%H", "--", *ANALYSIS_PATHS], cwd=root,
                             capture_output=True, text=True, timeout=10)
        if sha.returncode != 0 or not sha.stdout.strip():
            return "unknown (not a git checkout)"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", "dherbench", "sweeps",
                                "pyproject.toml"], cwd=root, capture_output=True, text=True, timeout=10)
        note = " (with uncommitted changes to the code)" if dirty.stdout.strip() else ""
        return sha.stdout.strip() + note
    except (OSError, subprocess.SubprocessError):
        return "unknown (git not available)"


def _figure_table(data: FigureData) -> list[str]:
    lines = ["| method | seeds (complete / expected) | final success | final success IQM | AUC |",
             "|---|---|---|---|---|"]
    for m in data.methods:
        finals = cell_scores(data, m.method, "final", m.variant)
        aucs = cell_scores(data, m.method, "auc", m.variant)
        seeds = f"{sum(m.complete)} / {len(m.expected) if m.expected else '-'}"
        if m.in_progress:
            seeds += f" (+{m.in_progress} in progress)"
        lines.append(f"| {m.legend} | {seeds} | {stats.mean(finals).format()} | {stats.iqm(finals).format()} | "
                     f"{stats.mean(aucs).format()} |")
    return lines


def _schedule_line(data: FigureData) -> str:
    if data.selection is None or data.selection.schedule is None:
        return "No stored runs."
    import json

    d = json.loads(data.selection.schedule)
    text = (f"Runs: {d.get('algo')}, {d.get('epochs')} epochs of {d.get('episodes_per_epoch')} training episodes, "
            f"{d.get('test_episodes')} test episodes after each epoch")
    if d.get("hyperparameters"):
        text += f", hyperparameters {d['hyperparameters']}"
    if d.get("env_kwargs"):
        text += f", task parameters {d['env_kwargs']}"
    return text + "."


def _estimate_columns(r: TestResult) -> tuple[str, str, str]:
    """A test's estimate [CI], P(improvement) [CI] and seeds per sample, as table cells."""
    if r.estimate is None:
        return "-", "-", "-"
    poi = r.poi.format(2) if r.poi is not None else "-"
    return r.estimate.format(3), poi, ", ".join(str(n) for n in r.estimate.n)


def _format_test(r: TestResult) -> str:
    metric = METRIC_NAMES.get(r.test.metric, None) if isinstance(r.test.metric, str) else \
        f"success at x = {r.test.metric:g}"
    estimate, poi, seeds = _estimate_columns(r)
    missing = [f"no data: {_group_missing(r.missing)}"] if r.missing else []
    comment = "; ".join(missing + r.warnings + ([r.test.note] if r.test.note else []))
    return f"| {_table_cell(r.test.label)} | {metric} | {estimate} | {poi} | {seeds} | **{r.verdict}** | {_table_cell(comment)} |"


@dataclass
class ReportResult:
    path: Path
    claims: list[ClaimResult]
    figures: list


def write_report(results_dir: str | Path, fmt: str = "png") -> ReportResult:
    """Draw every figure and write ``<results>/REPORT.md``; returns the verdicts too."""
    results_dir = Path(results_dir)
    frame = load(results_dir)
    drawn = make_figures(results_dir, fmt=fmt, frame=frame)
    figures = {fid: figure_data(frame, spec) for fid, spec in FIGURES.items() if spec.kind == "curves"}
    claims = evaluate_claims(figures)
    hypothesis = [evaluate_test(t, figures) for t in HYPOTHESIS]
    text = render_markdown(results_dir, frame, figures, claims, drawn, fmt, hypothesis)
    path = results_dir / "REPORT.md"
    store.atomic_write(path, lambda tmp: tmp.write_text(text))
    return ReportResult(path, claims, drawn)


def _goal_view_table(figures: dict[str, FigureData]) -> list[str]:
    """Per task and baseline: final success live and as published, and DHER's, with their differences."""
    lines = ["| task | baseline | live goal | as published | live - as published | DHER | DHER - as published | "
             "DHER - live |", "|---|---|---|---|---|---|---|---|"]
    for f in ROBOT:
        data = figures[f]
        dher = cell_scores(data, "dher", "final")
        for b in GOAL_VIEW_BASELINES:
            live, published = cell_scores(data, b, "final"), cell_scores(data, b, "final", PUBLISHED)
            diff = (lambda x, y: stats.pooled_difference([(x, y)]).format() if len(x) and len(y) else "-")
            lines.append(f"| {data.spec.title.split(': ')[1].split(',')[0]} | {_d(b)} | {stats.mean(live).format()} "
                         f"({len(live)}) | {stats.mean(published).format()} ({len(published)}) | "
                         f"{diff(live, published)} | {stats.mean(dher).format()} ({len(dher)}) | "
                         f"{diff(dher, published)} | {diff(dher, live)} |")
    return lines


def _why_figure3(figures: dict[str, FigureData], hypothesis: list[TestResult]) -> list[str]:
    """The goal-view section: the table for the four baselines, the hypothesis's tests on the paper's sparse
    baselines, and the same tests on its dense ones."""
    schedule = _schedule_line(figures["3a"])
    dense = [evaluate_test(t, figures) for t in DENSE_HYPOTHESIS]
    return [
        "## Why the paper's Figure 3 looks as it does",
        "",
        "The paper takes DDPG and DDPG+HER from OpenAI Baselines, whose rollout reads the goal once, at reset: the "
        "policy's input, the stored transitions, the learning rewards and the relabelling all use where the goal "
        "was, not where it is. DHER comes from the companion code, whose rollout reads the goal after every step. "
        "The hypothesis: the paper's Figure 3 compares blind baselines with a seeing DHER. Here every method runs "
        "with the live goal (the grid's own cells) and the four baselines run again as published "
        "(`goal_view=initial`; test success is always measured on the real moving goal). For the dense-reward "
        "baselines, as published means the reward computed against the goal read at reset: Baselines' HER "
        "code computes every learning reward from the stored goal.",
        "",
        f"{schedule} Final success per run as above; cells show the mean [95% CI] (complete seeds), differences "
        "resample each side's seeds on their own.",
        "",
        *_goal_view_table(figures),
        "",
        "| test | estimate [95% CI] | P(improvement) [95% CI] | seeds | result |", "|---|---|---|---|---|",
        *[_format_hypothesis_test(r) for r in hypothesis],
        "",
        f"What the data show: {hypothesis_finding(hypothesis)}",
        "",
        "The same question for the dense-reward baselines (claim 3 asks whether they work at all):",
        "",
        "| test | estimate [95% CI] | P(improvement) [95% CI] | seeds | result |", "|---|---|---|---|---|",
        *[_format_hypothesis_test(r) for r in dense],
        "",
        f"What the data show: {hypothesis_finding(dense, DENSE_BASELINES)}",
        "",
    ]


# The TD-loss hypothesis on Dy-Snake: the companion's DQN (Baselines deepq: Huber loss, gamma 1.0) lets Q drift
# below any return and does not learn; the paper's DQN curve fits a DQN trained with a squared loss.
def return_bounds(reward_type: str) -> tuple[float, float]:
    """The range every return of Dy-Snake (its default grid, as the grids run it) lies in, per reward type.

    Sparse: -1 a step for at most ``horizon`` steps, 0 at the catch: [-horizon, 0]. Dense: -L1 distance a step,
    at most (width - 1) + (height - 1) cells: [-horizon * that, 0]; dense-2 adds 1 at the catch.
    """
    parameters = get_task("dy-snake").parameters()
    horizon, far = parameters["horizon"], parameters["width"] + parameters["height"] - 2
    if reward_type == "sparse":
        return -float(horizon), 0.0
    return -float(horizon * far), 1.0 if reward_type == "dense2" else 0.0


RETURN_BOUND = return_bounds("sparse")[0]  # -50: a step costs -1 and an episode lasts at most 50 steps
SNAKE_LOSSES = ((None, "Huber"), (SQUARED, "squared"))  # (figure 6/7's variant, the TD loss it runs)
SNAKE_TESTS: tuple[Test, ...] = (
    Test(f"Huber: DQN final < {WORKS}", "below", "final", (("6", "plain"),), threshold=WORKS),
    Test(f"squared: DQN final > {WORKS}", "above", "final", (("6", "plain", SQUARED),), threshold=WORKS),
    Test("DQN final: squared > Huber", "greater", "final", (("6", "plain", SQUARED),), (("6", "plain"),)),
    Test(f"Huber: success at 800 episodes: |DHER - DQN| < {CLOSE}", "close", 800.0, (("6", "dher"),),
         (("6", "plain"),), threshold=CLOSE),
    Test(f"squared: success at 800 episodes: |DHER - DQN| < {CLOSE}", "close", 800.0, (("6", "dher", SQUARED),),
         (("6", "plain", SQUARED),), threshold=CLOSE),
)


def _snake_cells(figures: dict[str, FigureData]) -> list[MethodData]:
    """Every Dy-Snake cell of figures 6 and 7 (the cells figure 7 shares with figure 6 once)."""
    out, seen = [], set()
    for fid in ("6", "7"):
        data = figures.get(fid)
        for m in data.methods if data is not None else ():
            key = (m.method, tuple(sorted(m.settings.items())))
            if key not in seen:
                seen.add(key)
                out.append(m)
    return out


def _q_at_end(frame: pd.DataFrame, run_id: str) -> float:
    rows = frame[frame["run_id"] == run_id]
    if rows.empty or "q_mean" not in rows or rows["q_mean"].isna().all():
        return math.nan
    return float(rows.sort_values("epoch")["q_mean"].dropna().iloc[-1])


def _snake_q_table(frame: pd.DataFrame, figures: dict[str, FigureData]) -> list[str]:
    """Per Dy-Snake cell: each complete run's final success and its mean Q at the end (seed order)."""
    lines = ["| cell | seeds | final success per seed | mean Q at the end per seed | returns lie in | "
             "runs with mean Q outside |", "|---|---|---|---|---|---|"]
    for m in _snake_cells(figures):
        low, high = return_bounds(METHODS[m.method].reward_type)
        done = sorted((seed, i) for i, (seed, c) in enumerate(zip(m.seeds, m.complete)) if c)
        if not done:
            lines.append(f"| {m.legend} | none | - | - | [{low:.0f}, {high:.0f}] | - |")
            continue
        finals = [run_score(m.x, m.matrix[i], "final") for _, i in done]
        qs = [_q_at_end(frame, m.run_ids[i]) for _, i in done]
        outside = sum(not low <= q <= high for q in qs if math.isfinite(q))
        lines.append(f"| {m.legend} | {', '.join(str(seed) for seed, _ in done)} | "
                     f"{' / '.join(f'{v:.2f}' for v in finals)} | {' / '.join(f'{q:.0f}' for q in qs)} | "
                     f"[{low:.0f}, {high:.0f}] | {outside} of {len(qs)} |")
    return lines


def dense_identity(figures: dict[str, FigureData]) -> str:
    """Whether DQN (dense) and DQN (dense-2) learned the same curves, seed by seed, in each loss: under the Huber
    loss a terminal sample whose TD error exceeds 1 pulls by its sign alone, so dense-2's +1 at the catch, which
    moves only terminal targets, changes nothing once Q is far from them."""
    data = figures.get("6")
    if data is None:
        return ""
    parts = []
    for variant, loss in SNAKE_LOSSES:
        dense, dense2 = data.cell("dense", variant), data.cell("dense2", variant)
        if dense is None or dense2 is None:
            continue
        seeds = sorted(set(s for s, c in zip(dense.seeds, dense.complete) if c)
                       & set(s for s, c in zip(dense2.seeds, dense2.complete) if c))
        same = [s for s in seeds if np.array_equal(dense.matrix[dense.seeds.index(s)],
                                                   dense2.matrix[dense2.seeds.index(s)], equal_nan=True)]
        if seeds:
            parts.append(f"with the {loss} loss on {len(same)} of {len(seeds)} seeds")
    if not parts:
        return ""
    return ("DQN (dense) and DQN (dense-2) gave the same test curve, every evaluation equal, " + "; ".join(parts) +
            ". Dense-2 differs from dense only by +1 at the catch, a terminal target; under the Huber loss a "
            "sample whose TD error exceeds 1 pulls by its sign alone, so once Q is far from the terminal targets "
            "the bonus changes nothing.")


def snake_finding(results: list[TestResult]) -> str:
    """What the data say about the paper's DQN curve ("DQN approaches DHER around 800 episodes"), from
    ``SNAKE_TESTS``' results (in their order)."""
    huber_fails, squared_works, squared_better, approach_huber, approach_squared = (r.verdict for r in results)
    if "no data" in (huber_fails, squared_works, approach_huber, approach_squared):
        return "**No data yet.** The tests above need at least 2 complete seeds of DQN and DHER in each reading."
    said = (f"With the companion's Huber loss DQN {_FAILS[huber_fails]}; with a squared loss it "
            f"{_WORKS_[squared_works]}. At 800 episodes DQN is {_CLOSE_[approach_huber]} to DHER with Huber and "
            f"{_CLOSE_[approach_squared]} with the squared loss.")
    if huber_fails == "supported" and approach_squared == "supported" and approach_huber != "supported":
        return ("**Yes: the paper's DQN curve fits a squared-loss DQN, not the companion's.** " + said +
                " The loss is an unreported setting of the paper's Dy-Snake figures, as the goal view is of Figure 3's.")
    if approach_squared == "contradicted" and approach_huber == "contradicted":
        return "**No: neither loss gives the paper's DQN curve.** " + said
    if approach_huber == "supported":
        return "**No: the companion's own loss already gives the paper's DQN curve.** " + said
    return "**Not shown.** " + said


_FAILS = {"supported": "fails (final success below 0.5)", "contradicted": "does not fail",
          "inconclusive": "is not shown to fail"}
_WORKS_ = {"supported": "learns (final success above 0.5)", "contradicted": "does not learn to 0.5",
           "inconclusive": "is not shown to learn to 0.5"}
_CLOSE_ = {"supported": "close (within 0.1)", "contradicted": "not close", "inconclusive": "not shown to be close"}


def _why_snake(frame: pd.DataFrame, figures: dict[str, FigureData]) -> list[str]:
    results = [evaluate_test(t, figures) for t in SNAKE_TESTS]
    identity = dense_identity(figures)
    return [
        "## Why Dy-Snake's DQN fails",
        "",
        "The companion code trains every Dy-Snake method with OpenAI Baselines' deepq: a Huber TD loss (delta 1), "
        "gamma 1.0, double Q. A step costs -1 and an episode lasts at most 50 steps, its time-limit end stored as "
        f"terminal, so no return is below {RETURN_BOUND:.0f}. Under the Huber loss with gamma 1.0, plain DQN's "
        "mean Q falls without bound, about 1 - 2p per target update (p: a batch's terminal fraction), because Huber "
        "clips each terminal sample's pull at 1 however far Q has fallen; a squared loss lets it settle "
        "(`benchmarks/snake_q_drift.py`). HER's and DHER's relabelled terminal successes bound theirs. The paper "
        "does not say which loss its DQN curve was trained with, so both grids run every cell in both readings: "
        "`td_loss=huber` (the default, the companion's) and `td_loss=squared`.",
        "",
        f"{_schedule_line(figures['6'])} Final success per run as above; mean Q is the last epoch's `q_mean` (the "
        "online network's greedy Q, max over actions, averaged over 256 sampled transitions). Every return lies in "
        f"[{RETURN_BOUND:.0f}, 0] under the sparse reward, and in [{return_bounds('dense')[0]:.0f}, 0] under the "
        f"dense one (-L1 distance a step, at most {return_bounds('dense')[0] / RETURN_BOUND:.0f} cells on the "
        "30 x 40 grid; dense-2 adds 1 at the catch), so a "
        "mean Q outside its range is an error of the critic, not a value.",
        "",
        *_snake_q_table(frame, figures),
        "",
        *([identity, ""] if identity else []),
        "| test | estimate [95% CI] | P(improvement) [95% CI] | seeds | result |", "|---|---|---|---|---|",
        *[_format_hypothesis_test(r) for r in results],
        "",
        f"What the data say about the paper's DQN curve (\"DQN approaches DHER around 800 episodes\"): "
        f"{snake_finding(results)}",
        "",
        "These runs use the paper's 30 x 40 grid. Figure 6's section gives what the companion code's 20 x 20 grid "
        "changes (a benchmark, 1,000 episodes): there a squared-loss DQN learns.",
        "",
    ]


# What a figure's section states beside its data: findings measured by the benchmarks named in them, not
# computed from the stored runs (their numbers change only when those benchmarks are measured again).
FIGURE_FINDINGS: dict[str, tuple[str, ...]] = {
    "3b": (
        "**Why Dy-Circling is easy here.** The companion code advances the goal's angle by v radians per step "
        "(`speed_unit=angle`, the default: the paper gives only v = 0.011), which on the 0.1 m circle is 1.1 mm per "
        "step, a ninth of the 10 mm tolerance. A policy that only follows where the goal is stays within the "
        "tolerance, so the task is close to reaching a still goal, and seeing the goal late costs little. On "
        "Dy-Reaching the goal moves 11 mm per step, more than the tolerance, and a follower always lags outside "
        "it. Read as a speed, the paper's v = 0.011 is `--env speed_unit=arc` (11 mm of arc per step), which this "
        "figure's grid does not run.",
    ),
    "6": (
        "**How plain DQN's Q was found to drift** (the mechanism is in \"Why Dy-Snake's DQN fails\" above). "
        "`benchmarks/snake_q_drift.py` recorded the update's own targets: they are computed as intended (terminal "
        "flags at catches and time limits, next observations at episode ends, the double-Q target, target updates "
        "every 500 steps), and under the Huber loss Q falls by 1 - 2p per target update (p, the batch's terminal "
        "fraction, is about 0.02; measured: -0.96). A squared loss let Q settle near -1/p (-47 after 60 epochs), "
        "and the steps left in the observation stop it at -25. Measurements: `benchmarks/README.md`, \"Why plain "
        "DQN's Q on Dy-Snake leaves the returns' bounds\".",
        "**The epoch-end fix (protocol 2).** Before 0.3.0 every Dy-Snake epoch dropped its last step, a terminal "
        "one, from the replay buffer (the train loop stopped from a callback that stable-baselines3 asks before "
        "storing the step). Runs made before the fix were moved out of the reference results "
        "(`benchmarks/results/snake-full-budget-dropped-epoch-end/`): what this section draws was made since.",
        "**The geometry does not decide the ordering.** DQN, DQN+HER and DHER on the paper's 30 x 40 grid with "
        "four actions and on the companion code's 20 x 20 grid with five (`--env geometry=companion`), 2 seeds, "
        "1,000 episodes each, final success (last 10% of epochs) of seeds 0 / 1 on the paper's grid and on the "
        "companion's: DQN 0.06 / 0.06 and 0.08 / 0.06 (a random "
        "policy catches 0.056 and 0.157), DQN+HER 0.62 / 0.72 and 0.98 / 1.00, DHER 0.78 / 0.64 and 1.00 / 1.00. "
        "On either grid plain DQN's Q falls below -50 and it stays at a random policy's level; the smaller grid "
        "makes HER and DHER easier. Neither gives the paper's \"DQN better than DQN+HER\". Runs and table: "
        "`benchmarks/results/snake-geometry-1000-episodes/` (`benchmarks/snake_geometry.py`).",
        "**With a squared TD loss the geometry decides whether DQN learns.** The same 1,000 episodes, DQN with "
        "`td_loss=squared`, seeds 0 / 1: on the companion's 20 x 20 grid final success 0.74 / 1.00 (Q settles at "
        "-34 / -19), on the paper's 30 x 40 grid 0.18 / 0.06 (Q bounded at -40 / -45, the policy near a random "
        "one's). The paper's \"DQN approaches DHER around 800 episodes\" fits a squared-loss DQN on the companion "
        "code's grid, not on the grid its text describes, which is the one this figure's grids run. Runs: the same "
        "folder (`benchmarks/snake_geometry.py run --methods plain --losses squared`).",
    ),
}


def _table_cell(text: str) -> str:
    """Text for a markdown table cell: a "|" in it (as in |DHER - DQN|) would end the cell."""
    return text.replace("|", "\\|")


def _bold(headline: str) -> str:
    return headline if headline == "-" else f"**{headline}**"


def _format_hypothesis_test(r: TestResult) -> str:
    estimate, poi, seeds = _estimate_columns(r)
    return f"| {_table_cell(r.test.label)} | {estimate} | {poi} | {seeds} | **{r.verdict}** |"


def render_markdown(results_dir: Path, frame: pd.DataFrame, figures: dict[str, FigureData], claims, drawn,
                    fmt: str, hypothesis: list[TestResult] | None = None) -> str:
    n_runs = frame["run_id"].nunique() if not frame.empty else 0
    n_complete = frame.drop_duplicates("run_id")["complete"].astype(bool).sum() if not frame.empty else 0
    hypothesis = [evaluate_test(t, figures) for t in HYPOTHESIS] if hypothesis is None else hypothesis
    out = [
        "# DHER reproduction report",
        "",
        f"Generated by `dherbench report` from `{results_dir}` ({n_runs} runs with metrics, {n_complete} complete); "
        f"analysis code and grids as of commit `{git_commit()}`. The same runs give the same report.",
        "",
        "| package | version |", "|---|---|",
        *[f"| {k} | {v} |" for k, v in versions().items()],
        "",
        "The runs' CPU types (the same run gives the same bits on the same CPU type; another type gives other bits "
        "from the same distribution): " + ("; ".join(f"{name}: {n} run{'s' * (n != 1)}" for name, n in
                                                  cpu_types(frame)) or "no runs") + ".",
        "",
        "## How the numbers are made",
        "",
        f"- **Final success**: per run, the mean test success rate over the last {FINAL_FRACTION:.0%} of its epochs "
        "(at least the last epoch); test success is the fraction of deterministic test episodes in which the goal "
        "was reached at some step (the companion code's count).",
        "- **AUC**: per run, the area under its test-success curve over the evaluated epochs divided by their span "
        "(trapezoid rule), so it lies in [0, 1]; 1 is success from the first evaluation on. **Early AUC**: the same "
        f"over the first {EARLY_FRACTION:.0%} of the evaluations.",
        f"- **Intervals**: 95% percentile bootstrap over seeds ({stats.N_RESAMPLES} resamples, fixed seed), each "
        "method and task resampled on its own; a statistic pooled over tasks is the mean over tasks of the per-task "
        "means (rliable's stratified bootstrap). **IQM** (25%-trimmed mean over runs) and **P(improvement)** "
        "(probability that a run of the first method scores above a run of the second, ties counted half) follow "
        "rliable's definitions, computed with scipy.",
        f"- Only **complete** runs are scored; runs in progress are counted in the seed column and drawn in the "
        f"figures. A cell with fewer than {MIN_SEEDS} complete seeds gives no interval.",
        "- **Verdict rule**: each claim is split into tests; a test asserts a region for a statistic (a difference "
        "> 0, a value below or above a threshold, a difference within a margin). *Supported*: the whole 95% CI lies "
        "inside the region; *contradicted*: the whole CI lies outside it; *inconclusive*: the CI straddles its "
        "border. A claim is contradicted if any of its tests is, supported if all are, inconclusive otherwise "
        "(\"no data\" when a cell it needs lacks complete seeds, followed by how the tests that have data came "
        "out). Thresholds for the paper's words: \"works well\" / "
        f"\"a good result\" = success >= {WORKS}; \"fails\" = below {WORKS}; \"stays at 0\" = mean success over "
        f"training < {ZERO}; \"close\" / \"no benefit\" = a difference within {CLOSE}.",
        "- **Read verdicts with their seeds and schedule.** A percentile bootstrap over 2 or 3 seeds gives "
        "intervals that are far too narrow, and a schedule shorter than the paper's answers a different question; "
        "each figure's section states both. Treat verdicts from fewer than 5 seeds or a reduced schedule as "
        "preliminary.",
        "",
        "## Verdicts",
        "",
        "*Like for like*: every method sees the live goal; on Dy-Snake every DQN trains with the companion's Huber "
        "loss, which is also how the paper's code ran. *As published*: the DDPG baselines (all four in Figure 3, "
        "DDPG and DDPG+HER in Figures 4 and 5) read the goal at reset, as the paper's OpenAI Baselines did, beside "
        "DHER live (claims about Figures 3 to 5 only). *Squared TD loss*: every Dy-Snake cell with DQN's TD loss "
        "squared, which keeps Q bounded (claims 7 and 8 only). In brackets: the complete seeds per cell that the "
        "verdict's tests rest on.",
        "",
        "| claim | " + " | ".join(READINGS) + " |", "|---" * (len(READINGS) + 1) + "|",
        *[f"| {c.claim.number}. {c.claim.text} | "
          + " | ".join(c.reading_summary(name, _bold) for name in READINGS) + " |" for c in claims],
        "",
        *_why_figure3(figures, hypothesis),
        *_why_snake(frame, figures),
    ]
    drawn_by_id = {d.id: d for d in drawn}
    for fid, spec in FIGURES.items():
        result = drawn_by_id.get(fid)
        state = f" ({result.state})" if result is not None and result.state else ""
        out += [f"## {spec.title}{state}", ""]
        if result is not None:
            out += [f"![{spec.title}](figures/{result.path.name})", ""]
        if spec.kind == "overview":
            out += ["Final success per method, task and velocity over every stored run (complete runs only).", ""]
        elif spec.kind == "sweep":
            from .sweep_figure import sweep_data, sweep_table

            out += ["Per cell and goal velocity: final success and AUC, mean [95% CI] over complete seeds (the "
                    "curves are Figures 4, 3a and 5).", "", *sweep_table(sweep_data(frame, spec)), ""]
        elif spec.kind == "final":
            out += ["Final success of each complete run and the mean with its interval, per task; the numbers are in "
                    "\"Why the paper's Figure 3 looks as it does\".", ""]
        else:
            data = figures[fid]
            out += [_schedule_line(data), "", *_figure_table(data), ""]
        for paragraph in FIGURE_FINDINGS.get(fid, ()):
            out += [paragraph, ""]
        if result is not None and (result.missing or result.notes):
            out += ["Missing or left out:", "", *[f"- {line}" for line in result.missing + result.notes], ""]
    out += ["## The claims, test by test", ""]
    header = ["| test | metric | estimate [95% CI] | P(improvement) [95% CI] | seeds | result | notes |",
              "|---|---|---|---|---|---|---|"]
    for c in claims:
        like = "Like for like: " if c.alternatives else ""
        out += [
            f"### Claim {c.claim.number}: {c.claim.text}",
            "",
            f"**{like or 'Verdict: '}{c.headline}.** Reading: {c.claim.reading}",
            "",
            *header,
            *[_format_test(r) for r in c.tests],
            "",
        ]
        for reading in c.claim.alternatives:
            _, results = c.alternatives[reading.name]
            out += [f"**{reading.name[0].upper() + reading.name[1:]}: {c.reading_headline(reading.name)}.** Reading: {reading.text}",
                    "", *header, *[_format_test(r) for r in results], ""]
    skipped = frame.attrs.get("skipped", [])
    out += ["## Data problems", ""]
    out += [f"- skipped unreadable run: {line}" for line in skipped] or ["None: every stored run could be read."]
    out.append("")
    return "\n".join(out)


__all__ = ["CLAIMS", "HYPOTHESIS", "READINGS", "Claim", "ClaimResult", "Reading", "Test", "TestResult", "evaluate_claims", "write_report",
           "versions", "git_commit", "hypothesis_finding", "cpu_types"]

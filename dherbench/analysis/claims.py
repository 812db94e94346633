"""The paper's claims as data: each claim a list of tests on figure cells, in one or more readings.

A test is a statistic (a mean over seeds, or a difference of means; pooled over tasks where a claim speaks of
several) and the region the claim asserts (> 0, < threshold, within a margin); ``verdicts`` evaluates it. A
claim may be read more than one way (``Reading``): *like for like* (the grids' own cells: every method sees the
live goal; on Dy-Snake every DQN trains with the companion's Huber loss), *as published* (Figure 3's baselines
read the goal at reset, its ``published`` variant, beside DHER live) and *squared TD loss* (every Dy-Snake cell
with DQN's TD loss squared, the grids' ``squared`` variants). A cell of a test names its variant as a third
element: ("3a", "her", "published").

A new claim is an entry of ``CLAIMS``; a new reading of one is an entry of its ``alternatives`` (and of
``READINGS`` if the verdicts table gains a column).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..baselines.methods import METHODS
from .scores import EARLY_FRACTION

WORKS = 0.5  # "works well" / "a good result": mean success >= 0.5; "fails", "does not work well": below
ZERO = 0.05  # "stays at 0": mean success over training below 0.05 (1 test episode in 20)
CLOSE = 0.1  # "close", "approaches", "no benefit": a difference within 0.1
MIN_SEEDS = 2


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


def ddpg_name(method: str) -> str:
    return METHODS[method].legend("ddpg")


def dqn_name(method: str) -> str:
    return METHODS[method].legend("dqn")


def cells_of(figures, method, variant=None):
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
            name = ddpg_name(b) + (" as published" if variant else "")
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

    return tuple(Test(f"AUC: DHER > {dqn_name(b)}", "greater", "auc", (c("dher"),), (c(b),))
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
          (Test("3a-3c pooled: DDPG > DDPG+HER", "greater", "final", cells_of(ROBOT, "plain"), cells_of(ROBOT, "her")),),
          "final success of DDPG minus DDPG+HER, averaged over the three tasks (seeds resampled within each task); "
          "both see the live goal.",
          (Reading(AS_PUBLISHED, (Test("3a-3c pooled: DDPG > DDPG+HER, both as published", "greater", "final",
                                       cells_of(ROBOT, "plain", PUBLISHED), cells_of(ROBOT, "her", PUBLISHED)),),
                   "the same difference with both baselines as published (the goal read at reset)."),)),
    Claim(3, "Dense and dense-2 rewards do not work well.",
          tuple(Test(f"{f}: {ddpg_name(m)} < {WORKS}", "below", "final", ((f, m),), threshold=WORKS)
                for f in ROBOT for m in ("dense", "dense2")),
          f"final success of DDPG (dense) and DDPG (dense-2) below {WORKS} (\"works well\": at least half the test "
          "episodes succeed) on each robotic task; both see the live goal.",
          (Reading(AS_PUBLISHED, tuple(Test(f"{f}: {ddpg_name(m)} as published < {WORKS}", "below", "final",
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

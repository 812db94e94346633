"""The paper's claims as data: each claim a list of tests on figure cells, in one or more readings.

A test is a statistic (a mean over seeds, or a difference of means; pooled over tasks where a claim speaks of
several) and the region the claim asserts (> 0, < threshold, within a margin); ``verdicts`` evaluates it. A
claim may be read more than one way (``Reading``): *like for like* (the grids' own cells: every method sees the
live goal; on Dy-Snake every DQN trains with the companion's Huber loss), *as published* (Figures 3-5's DDPG
baselines read the goal at reset, their ``published`` variant, beside DHER live), *mixed* (DDPG+HER as published,
every other method live) and *squared TD loss* (every Dy-Snake cell with DQN's TD loss squared, the grids'
``squared`` variants). A cell of a test names its variant as a third element: ("3a", "her", "published").

"As published" is an inference from the code the paper cites, not something the paper says: it takes DDPG and
DDPG+HER from OpenAI Baselines and does not describe how they saw a moving goal; stock Baselines HER's rollout
reads the goal once, at reset. "Mixed" infers from the companion code instead: its own DDPG (its
``replay_strategy="none"``) runs through its live-goal rollout, while DDPG+HER is stock Baselines'; the dense
baselines, which relabel nothing, are read as the companion's DDPG with a dense reward (its task carries one).

A new claim is an entry of ``CLAIMS``; a new reading of one is an entry of its ``alternatives`` (and of
``READINGS`` if the verdicts table gains a column).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..baselines.methods import METHODS
from .scores import EARLY_FRACTION, FINAL_FRACTION

WORKS = 0.5  # "works well" / "a good result": mean success >= 0.5; "fails", "does not work well": below
ZERO = 0.05  # "stays at 0", "no positive feedback": the success curve's mean height (its AUC) below 0.05 (1 test in 20)
CLOSE = 0.1  # "close", "approaches", "no benefit": a difference within 0.1; "much better": ahead by more than it
IMPROVEMENT = 0.15  # Figure 4's "get 15% improvements" over v = 0.011: 15 points of success rate
AROUND_800 = (700.0, 900.0)  # Figure 6's "around 800 episodes": the evaluations from 700 to 900 training episodes
MIN_SEEDS = 2


@dataclass(frozen=True)
class Test:
    """One checkable part of a claim; ``a`` and ``b`` are (figure id, method) cells, one per task."""

    label: str
    # greater (a - b > 0), below / above (a or a - b against threshold), close (|a - b - center| < threshold)
    kind: str
    # "final", "auc", "early", "drop" (``scores.peak_drop``), an x value (success at that epoch / episode), or an
    # (x from, x to) window (mean success over the evaluations in it)
    metric: str | float | tuple[float, float]
    a: tuple[tuple, ...]  # cells (figure id, method) or (figure id, method, variant)
    b: tuple[tuple, ...] = ()
    threshold: float = 0.0
    note: str = ""
    center: float = 0.0  # "close": the value the statistic is asserted to be near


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


LIKE_FOR_LIKE, AS_PUBLISHED, MIXED, SQUARED_LOSS = "like for like", "as published", "mixed", "squared TD loss"
READINGS = (LIKE_FOR_LIKE, AS_PUBLISHED, MIXED, SQUARED_LOSS)  # the verdicts table's columns, in this order


def ddpg_name(method: str) -> str:
    return METHODS[method].legend("ddpg")


def dqn_name(method: str) -> str:
    return METHODS[method].legend("dqn")


def cells_of(figures, method, variant=None):
    return tuple((f, method) if variant is None else (f, method, variant) for f in figures)


ROBOT = ("3a", "3b", "3c")
PUBLISHED = "published"  # fig3's variant: the baselines as stock OpenAI Baselines runs them (goal read at reset)
SQUARED = "squared"  # snake's and herplus's variant: every cell with DQN's TD loss squared
GOAL_VIEW_BASELINES = ("plain", "her", "dense", "dense2")  # the baselines fig3 runs in both goal views
HYPOTHESIS_BASELINES = ("plain", "her")  # the goal-view hypothesis: the paper's sparse-reward baselines ...
DENSE_BASELINES = ("dense", "dense2")  # ... and, asked the same way, its dense-reward ones


# The goal-view readings of Figures 3-5: which DDPG baselines each takes as published (the goal read at reset);
# every other cell, DHER's always, is the grid's own (the live goal).
AT_RESET = {LIKE_FOR_LIKE: (), AS_PUBLISHED: GOAL_VIEW_BASELINES, MIXED: ("her",)}


def view_cell(figure: str, method: str, reading: str) -> tuple:
    """A method's cell of a figure in a goal-view reading: its ``published`` variant where the reading takes it
    as published."""
    return (figure, method, PUBLISHED) if method in AT_RESET[reading] else (figure, method)


def view_name(method: str, reading: str) -> str:
    return ddpg_name(method) + (" as published" if method in AT_RESET[reading] else "")


def _claim1(reading: str) -> tuple[Test, ...]:
    return tuple(Test(f"{f}: DHER > {view_name(b, reading)}", "greater", "final", ((f, "dher"),),
                      (view_cell(f, b, reading),)) for f in ROBOT for b in GOAL_VIEW_BASELINES)


_CLAIM5 = (Test(f"fig 4: DHER success at epoch 5 > {WORKS}", "above", 5.0, (("4", "dher"),), threshold=WORKS),
           Test("final DHER: v=0.001 (fig 4) > v=0.011 (fig 3a)", "greater", "final", (("4", "dher"),),
                (("3a", "dher"),)),
           Test(f"final DHER: v=0.001 (fig 4) - v=0.011 (fig 3a) within {CLOSE} of +{IMPROVEMENT}", "close", "final",
                (("4", "dher"),), (("3a", "dher"),), threshold=CLOSE, center=IMPROVEMENT))


def _claim6(reading: str) -> tuple[Test, ...]:
    return (Test("final DHER: v=0.011 (fig 3a) > v=0.016 (fig 5)", "greater", "final", (("3a", "dher"),),
                 (("5", "dher"),)),) + tuple(
        Test(f"fig 5: {view_name(b, reading)} AUC < {ZERO}", "below", "auc", (view_cell("5", b, reading),),
             threshold=ZERO) for b in HYPOTHESIS_BASELINES)


def _claim9(reading: str) -> tuple[Test, ...]:
    """Figures 4 and 5, "much better than DDPG and HER": DHER's final success more than CLOSE above each's."""
    return tuple(Test(f"fig {f}: DHER - {view_name(b, reading)} > {CLOSE}", "above", "final", ((f, "dher"),),
                      (view_cell(f, b, reading),), threshold=CLOSE) for f in ("4", "5") for b in HYPOTHESIS_BASELINES)


def _claim10(reading: str) -> tuple[Test, ...]:
    """Figure 3c, "all the algorithms ... without receiving any positive feedback": each method's early AUC."""
    return tuple(Test(f"3c: early AUC {view_name(m, reading) if m != 'dher' else 'DHER'} < {ZERO}", "below", "early",
                      (view_cell("3c", m, reading),), threshold=ZERO) for m in (*GOAL_VIEW_BASELINES, "dher"))


_CLAIM11 = (Test("3a: DHER's drop from its peak > 0", "above", "drop", (("3a", "dher"),), threshold=0.0),
            Test(f"3a: DHER's drop from its peak < {CLOSE}", "below", "drop", (("3a", "dher"),), threshold=CLOSE))
_CLAIM12 = tuple(Test(f"long, 150 epochs: DHER > {ddpg_name(b)}", "greater", "final", (("long", "dher"),),
                      (("long", b),)) for b in ("her", "plain"))


def _claim7(variant: str | None) -> tuple[Test, ...]:
    """Claim 7's tests on Figure 6's cells, all of one TD loss (None: the grid's own, Huber)."""
    def c(method):
        return ("6", method) if variant is None else ("6", method, variant)

    return tuple(Test(f"AUC: DHER > {dqn_name(b)}", "greater", "auc", (c("dher"),), (c(b),))
                 for b in ("plain", "her", "dense", "dense2")) + (
        Test("final: DQN > DQN+HER", "greater", "final", (c("plain"),), (c("her"),)),
        Test(f"final: DQN+HER < {WORKS}", "below", "final", (c("her"),), threshold=WORKS),
        Test(f"success over {AROUND_800[0]:g}-{AROUND_800[1]:g} episodes: DHER - DQN within {CLOSE}", "close",
             AROUND_800, (c("dher"),), (c("plain"),), threshold=CLOSE),
        Test(f"success over {AROUND_800[0]:g}-{AROUND_800[1]:g} episodes: DHER > DQN", "greater", AROUND_800,
             (c("dher"),), (c("plain"),)),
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
_DHER_ONLY = ("DHER sees the live goal in every reading (the companion code's rollout), so every reading's verdict "
              "rests on the same runs.")

CLAIMS: tuple[Claim, ...] = (
    Claim(1, "Fig. 3: DHER outperforms all baselines on the three robotic tasks.",
          _claim1(LIKE_FOR_LIKE),
          "final success of DHER above each baseline's, on each of the three tasks (12 tests; "
          "final success because the claim is about where training ends); every method sees the live goal. "
          "The paper's next sentence, that the baselines do not catch up, is claim 12.",
          (Reading(AS_PUBLISHED, _claim1(AS_PUBLISHED),
                   "the same 12 tests with the four baselines as published (the goal read at reset: with a dense "
                   "reward, the reward computed against it)."),
           Reading(MIXED, _claim1(MIXED), "the same 12 tests with DDPG+HER as published, DDPG and the dense "
                                          "baselines live."))),
    Claim(2, "Vanilla DDPG is slightly better than DDPG+HER on these tasks.",
          (Test("3a-3c pooled: DDPG > DDPG+HER", "greater", "final",
                cells_of(ROBOT, "plain"), cells_of(ROBOT, "her")),),
          "final success of DDPG minus DDPG+HER, averaged over the three tasks (seeds resampled within each task); "
          "both see the live goal.",
          (Reading(AS_PUBLISHED, (Test("3a-3c pooled: DDPG > DDPG+HER, both as published", "greater", "final",
                                       cells_of(ROBOT, "plain", PUBLISHED), cells_of(ROBOT, "her", PUBLISHED)),),
                   "the same difference with both baselines as published (the goal read at reset)."),
           Reading(MIXED, (Test("3a-3c pooled: DDPG > DDPG+HER as published", "greater", "final",
                                cells_of(ROBOT, "plain"), cells_of(ROBOT, "her", PUBLISHED)),),
                   "the same difference with DDPG live and DDPG+HER as published."))),
    Claim(3, "Dense and dense-2 rewards do not work well.",
          tuple(Test(f"{f}: {ddpg_name(m)} < {WORKS}", "below", "final", ((f, m),), threshold=WORKS)
                for f in ROBOT for m in ("dense", "dense2")),
          f"final success of DDPG (dense) and DDPG (dense-2) below {WORKS} (\"works well\": at least half the test "
          "episodes succeed) on each robotic task; both see the live goal.",
          (Reading(AS_PUBLISHED, tuple(Test(f"{f}: {ddpg_name(m)} as published < {WORKS}", "below", "final",
                                            ((f, m, PUBLISHED),), threshold=WORKS)
                                       for f in ROBOT for m in ("dense", "dense2")),
                   "the same 6 tests with both dense baselines as published (the reward computed against the goal "
                   "read at reset)."),
           Reading(MIXED, tuple(Test(f"{f}: {ddpg_name(m)} < {WORKS}", "below", "final", ((f, m),), threshold=WORKS)
                                for f in ROBOT for m in ("dense", "dense2")),
                   "the mixed reading takes only DDPG+HER as published: the dense baselines are live, so these are "
                   "the like-for-like tests on the same runs."))),
    Claim(4, "DHER learns faster on Dy-Reaching and Dy-Circling than on Dy-Pushing.",
          (Test("AUC DHER: 3a > 3c", "greater", "auc", (("3a", "dher"),), (("3c", "dher"),)),
           Test("AUC DHER: 3b > 3c", "greater", "auc", (("3b", "dher"),), (("3c", "dher"),))),
          "\"learns faster\": a larger area under the success curve (same schedule on both sides).",
          (Reading(AS_PUBLISHED, (Test("AUC DHER: 3a > 3c", "greater", "auc", (("3a", "dher"),), (("3c", "dher"),)),
                                  Test("AUC DHER: 3b > 3c", "greater", "auc", (("3b", "dher"),), (("3c", "dher"),))),
                   _DHER_ONLY),
           Reading(MIXED, (Test("AUC DHER: 3a > 3c", "greater", "auc", (("3a", "dher"),), (("3c", "dher"),)),
                           Test("AUC DHER: 3b > 3c", "greater", "auc", (("3b", "dher"),), (("3c", "dher"),))),
                   _DHER_ONLY))),
    Claim(5, "v = 0.001: DHER reaches a good result around epoch 5, about 15% better than at v = 0.011.",
          _CLAIM5,
          f"success at epoch 5 above {WORKS} (\"a good result\"); final success at 0.001 above that at 0.011, and "
          f"by about the paper's \"15% improvements\": the difference within {CLOSE} of +{IMPROVEMENT}, read as 15 "
          "points of success rate, since the figures plot success rates (the other reading, 15% of DHER's success "
          "at 0.011, asks for no more, that success being at most 1, and needs a value the paper gives only as a "
          "curve).",
          (Reading(AS_PUBLISHED, _CLAIM5, _DHER_ONLY), Reading(MIXED, _CLAIM5, _DHER_ONLY))),
    Claim(6, "v = 0.016: DHER is worse than at 0.011; DDPG and DDPG+HER stay at 0.",
          _claim6(LIKE_FOR_LIKE),
          f"final success of DHER lower at 0.016 than at 0.011; \"stay at 0\": the success curve's mean height over "
          f"the whole training (its AUC: the area under it divided by its span) below {ZERO}; every method sees the "
          "live goal.",
          (Reading(AS_PUBLISHED, _claim6(AS_PUBLISHED),
                   "the same 3 tests with DDPG and DDPG+HER as published (the goal read at reset), DHER live."),
           Reading(MIXED, _claim6(MIXED), "the same 3 tests with DDPG live and DDPG+HER as published."))),
    Claim(7, "Dy-Snake: DHER best; DQN better than DQN+HER; HER fails; DQN approaches DHER around 800 episodes; "
             "dense rewards help early but not in the long run.",
          _claim7(None),
          f"every DQN with the companion's Huber loss; \"best\": the largest AUC (the paper itself says DQN catches "
          f"up late, so the whole curve is meant); \"fails\": final success below {WORKS}; \"around 800 episodes, "
          f"... close and DHER is slightly better\": DHER's mean success over the evaluations from "
          f"{AROUND_800[0]:g} to {AROUND_800[1]:g} episodes (11 evaluations, 110 test episodes a run) within {CLOSE} "
          f"of DQN's, and above it; \"help early\": larger AUC over the first {EARLY_FRACTION:.0%} of "
          f"training; \"not in the long run\": final success no more than {CLOSE} above DQN's.",
          (Reading(SQUARED_LOSS, _claim7(SQUARED), _SQUARED_READING),)),
    Claim(8, "Dy-Snake: HER+ and DHER both beat DQN early; DHER slightly better than HER+.",
          _claim8(None),
          f"every DQN with the companion's Huber loss; \"early\": AUC over the first {EARLY_FRACTION:.0%} of "
          "training; \"slightly better\": a larger AUC (the paper speaks of efficiency).",
          (Reading(SQUARED_LOSS, _claim8(SQUARED), _SQUARED_READING),)),
    Claim(9, "Figures 4 and 5: \"Overall the results show our method is much better than DDPG and HER.\"",
          _claim9(LIKE_FOR_LIKE),
          f"at v = 0.001 (Figure 4) and v = 0.016 (Figure 5), DHER's final success more than {CLOSE} above DDPG's and "
          f"DDPG+HER's (\"much better\": ahead by more than the {CLOSE} the report calls close; 4 tests); every "
          "method sees the live goal.",
          (Reading(AS_PUBLISHED, _claim9(AS_PUBLISHED), "the same 4 tests with DDPG and DDPG+HER as published."),
           Reading(MIXED, _claim9(MIXED), "the same 4 tests with DDPG live and DDPG+HER as published."))),
    Claim(10, "Figure 3c: \"In Dy-Pushing, all the algorithms take a fairly big amount of time to explore without "
              "receiving any positive feedback.\"",
          _claim10(LIKE_FOR_LIKE),
          f"\"a fairly big amount of time\": the first {EARLY_FRACTION:.0%} of training (10 of the 50 epochs, 1,000 "
          f"episodes); \"without receiving any positive feedback\": the success curve's mean height over that "
          f"stretch (early AUC) below {ZERO}, as \"stays at 0\" is read, for each of the five methods (test success "
          "stands in for the training reward, which the runs do not store per epoch); every method sees the live goal.",
          (Reading(AS_PUBLISHED, _claim10(AS_PUBLISHED), "the same 5 tests with the four baselines as published."),
           Reading(MIXED, _claim10(MIXED), "the same 5 tests with DDPG+HER as published, the other baselines live."))),
    Claim(11, "Figure 3a: \"In Figure 3a, the performance decreases a little.\"",
          _CLAIM11,
          "DHER's drop from its peak on Dy-Reaching: its success at its best stretch of training minus its final "
          f"success (the peak a window of {FINAL_FRACTION:.0%} of the evaluations, found on every other evaluation "
          "and measured on the rest, so that chance does not make one). \"Decreases\": the drop above 0; \"a "
          f"little\": below {CLOSE}.",
          (Reading(AS_PUBLISHED, _CLAIM11, _DHER_ONLY), Reading(MIXED, _CLAIM11, _DHER_ONLY))),
    Claim(12, "Figure 3: \"The two baselines are not able to catch up even after we train them for thousands of "
              "iterations.\"",
          _CLAIM12,
          "the paper does not say what an iteration is. In the companion's schedule an epoch is 50 cycles of 2 "
          "episodes and 40 updates, 2,000 updates, so Figure 3's 50 epochs are already 2,500 cycles and 100,000 "
          "updates: thousands of iterations if an iteration is a cycle or an update. The sentence is tested where a "
          "baseline has most room to catch up, Dy-Pushing (DHER still rising at epoch 50), at three times that "
          "budget (the long grid: 150 epochs, 300,000 updates): \"not able to catch up\" is DHER's final success "
          "above DDPG+HER's and above DDPG's at the end of the 150 epochs (DHER - baseline > 0); every method sees "
          "the live goal. \"Do the baselines catch up?\" scores the same runs at 50, 100 and 150 epochs."),
    Claim(13, "Abstract: DHER \"can be used to enhance an arbitrary off-policy RL algorithm\".",
          tuple(Test(f"{name}: DHER > {name}+HER", "greater", "final", (("learners", "dher", *variant),),
                     (("learners", "her", *variant),))
                for variant, name in (((), "DDPG"), (("td3",), "TD3"), (("sac",), "SAC"))),
          "the paper tests the sentence with DDPG and DQN only; here with three off-policy learners on Dy-Pushing "
          "(v = 0.011, the live goal), the one robotic task where DHER leads DDPG+HER like for like: DDPG (Figure "
          "3c's runs), TD3 and SAC (the learners grid, each learner's own standard settings where the companion has "
          "none). \"Enhance\": DHER's final success above that of the same learner with HER's replay (DHER - HER > 0; "
          "a tie enhances nothing), for each of the three learners (3 tests). \"Does DHER still matter with TD3 and "
          "SAC?\" gives AUC, P(improvement) and CPU time beside them."),
)

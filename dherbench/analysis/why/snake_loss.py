"""Why Dy-Snake's DQN fails: the TD-loss hypothesis.

The companion's DQN (Baselines deepq: Huber loss, gamma 1.0) lets Q drift below any return and does not learn;
the paper's DQN curve may fit a DQN trained with a squared loss. Every Dy-Snake cell runs in both readings (the
``squared`` variants); these tests say which the paper's curve fits, "neither" included.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ...baselines.methods import METHODS
from ...environments import get_task
from ..claims import AROUND_800, CLOSE, SQUARED, WORKS, Test
from ..figure_data import FigureData, MethodData
from ..markdown import HYPOTHESIS_HEADER, format_hypothesis_test, schedule_line
from ..scores import run_score
from ..verdicts import TestResult, evaluate_test
from .section import Section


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


# the question the finding answers, as README's summary asks it
QUESTION = "Does the TD loss explain the paper's DQN curve, DQN approaching DHER around 800 episodes?"
RETURN_BOUND = return_bounds("sparse")[0]  # -50: a step costs -1 and an episode lasts at most 50 steps
SNAKE_LOSSES = ((None, "Huber"), (SQUARED, "squared"))  # (figure 6/7's variant, the TD loss it runs)
_AROUND = f"{AROUND_800[0]:g}-{AROUND_800[1]:g} episodes"  # claim 7's "around 800 episodes"
SNAKE_TESTS: tuple[Test, ...] = (
    Test(f"Huber: DQN final < {WORKS}", "below", "final", (("6", "plain"),), threshold=WORKS),
    Test(f"squared: DQN final > {WORKS}", "above", "final", (("6", "plain", SQUARED),), threshold=WORKS),
    Test("DQN final: squared > Huber", "greater", "final", (("6", "plain", SQUARED),), (("6", "plain"),)),
    Test(f"Huber: success over {_AROUND}: DHER - DQN within {CLOSE}", "close", AROUND_800, (("6", "dher"),),
         (("6", "plain"),), threshold=CLOSE),
    Test(f"squared: success over {_AROUND}: DHER - DQN within {CLOSE}", "close", AROUND_800,
         (("6", "dher", SQUARED),),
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
            f"{_WORKS_[squared_works]}. Around 800 episodes ({_AROUND}) DQN is {_CLOSE_[approach_huber]} to DHER "
            f"with Huber and {_CLOSE_[approach_squared]} with the squared loss.")
    if huber_fails == "supported" and approach_squared == "supported" and approach_huber != "supported":
        return ("**Yes: the paper's DQN curve fits a squared-loss DQN, not the companion's.** " + said +
                " The loss is an unreported setting of the paper's Dy-Snake figures, as the goal view is of "
                "Figure 3's.")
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


def section(frame: pd.DataFrame, figures: dict[str, FigureData]) -> Section:
    results = [evaluate_test(t, figures) for t in SNAKE_TESTS]
    identity = dense_identity(figures)
    finding = snake_finding(results)
    return Section("Why Dy-Snake's DQN fails", finding, question=QUESTION, lines=(
        "The companion code trains every Dy-Snake method with OpenAI Baselines' deepq: a Huber TD loss (delta 1), "
        "gamma 1.0, double Q. A step costs -1 and an episode lasts at most 50 steps, its time-limit end stored as "
        f"terminal, so no return is below {RETURN_BOUND:.0f}. Under the Huber loss with gamma 1.0, plain DQN's "
        "mean Q falls without bound, about 1 - 2p per target update (p: a batch's terminal fraction), because Huber "
        "clips each terminal sample's pull at 1 however far Q has fallen; a squared loss lets it settle "
        "(`benchmarks/snake_q_drift.py`). HER's and DHER's relabelled terminal successes bound theirs. The paper "
        "does not say which loss its DQN curve was trained with, so both grids run every cell in both readings: "
        "`td_loss=huber` (the default, the companion's) and `td_loss=squared`.",
        "",
        f"{schedule_line(figures['6'])} Final success per run as above; mean Q is the last epoch's `q_mean` (the "
        "online network's greedy Q, max over actions, averaged over 256 sampled transitions). Every return lies in "
        f"[{RETURN_BOUND:.0f}, 0] under the sparse reward, and in [{return_bounds('dense')[0]:.0f}, 0] under the "
        f"dense one (-L1 distance a step, at most {return_bounds('dense')[0] / RETURN_BOUND:.0f} cells on the "
        "30 x 40 grid; dense-2 adds 1 at the catch), so a "
        "mean Q outside its range is an error of the critic, not a value.",
        "",
        *_snake_q_table(frame, figures),
        "",
        *([identity, ""] if identity else []),
        *HYPOTHESIS_HEADER,
        *[format_hypothesis_test(r) for r in results],
        "",
        f"What the data say about the paper's DQN curve (\"DQN approaches DHER around 800 episodes\"): "
        f"{finding}",
        "",
        "These runs use the paper's 30 x 40 grid. Figure 6's section gives what the companion code's 20 x 20 grid "
        "changes (a benchmark, 1,000 episodes): there a squared-loss DQN learns.",
        "",
    ))

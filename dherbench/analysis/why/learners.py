"""Does DHER still matter with TD3 and SAC? DHER's lead over HER's replay under three off-policy learners.

The paper's abstract says DHER "can be used to enhance an arbitrary off-policy RL algorithm" and tests it with
DDPG and DQN only. The ``learners`` grid runs Dy-Pushing (v = 0.011, live goal), the one robotic task where DHER
leads DDPG+HER like for like, with both replay buffers under DDPG (Figure 3c's runs), TD3 and SAC, every setting
but the buffer shared within a learner. Per learner this section scores both buffers, takes DHER - HER with its
CI and P(improvement), and answers in the claims' rule (``verdicts.decide``) on final success: DHER *leads* when
the difference's CI lies above 0, *trails* when it lies below 0, *ties* otherwise (the CI holds 0: the two are
not told apart at these seeds).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ...baselines.methods import ALGOS
from .. import stats
from ..claims import MIN_SEEDS, Test
from ..figure_data import FigureData, MethodData
from ..markdown import schedule_line
from ..scores import cell_scores
from ..verdicts import TestResult, decide, evaluate_test
from .section import Section

FIGURE = "learners"  # the figure (and grid) whose panels are the learners
TITLE = "Does DHER still matter with TD3 and SAC?"
LEADS, TIES, TRAILS, NO_DATA = "DHER leads", "DHER ties", "DHER trails", "no data"
METRICS = (("final", "final success"), ("auc", "AUC"))


def learners(data: FigureData) -> list[tuple[str, str | None]]:
    """(algorithm, the variant its cells carry: None for the grid's own) per learner, in the figure's panel order."""
    order = list(data.spec.line_by[1]) if data.spec.line_by and data.spec.line_by[0] == "algo" else []
    found: dict[str, str | None] = {}
    for m in data.methods:
        found.setdefault(m.algo or data.spec.algo_label, m.variant)
    return sorted(found.items(), key=lambda kv: order.index(kv[0]) if kv[0] in order else len(order))


def learner_test(algo: str, variant: str | None, metric: str) -> Test:
    """DHER - HER under one learner: the claims' "greater" test on the figure's two cells of that learner."""
    label = ALGOS[algo].label
    def cell(method: str) -> tuple:
        return (FIGURE, method) if variant is None else (FIGURE, method, variant)

    return Test(f"{label}: DHER > {label}+HER", "greater", metric, (cell("dher"),), (cell("her"),))


def answer(result: TestResult) -> str:
    """Leads / ties / trails from a "greater" test's CI, in the claims' rule (both ways round)."""
    if result.estimate is None or not result.estimate.has_ci:
        return NO_DATA
    low, high = result.estimate.low, result.estimate.high
    if decide("greater", low, high) == "supported":
        return LEADS
    if decide("greater", -high, -low) == "supported":
        return TRAILS
    return TIES


def cpu_minutes(frame: pd.DataFrame, m: MethodData) -> np.ndarray:
    """CPU minutes of each complete run of a cell: its epochs' ``cpu_s`` summed (NaN where a run lacks them)."""
    out = []
    for run_id, complete in zip(m.run_ids, m.complete):
        if not complete:
            continue
        rows = frame[frame["run_id"] == run_id]
        seconds = rows["cpu_s"] if "cpu_s" in rows else pd.Series(dtype=float)
        out.append(float(seconds.sum()) / 60 if len(rows) and seconds.notna().all() else math.nan)
    return np.array(out)


def _minutes(values: np.ndarray) -> str:
    values = values[~np.isnan(values)]
    if not len(values):
        return "-"
    low, high = f"{values.min():.0f}", f"{values.max():.0f}"
    spread = f" ({low}-{high})" if low != high else ""
    return f"{values.mean():.0f}{spread}"


def _headline(answers: dict[str, str]) -> str:
    labels = {algo: ALGOS[algo].label for algo in answers}
    if not answers or NO_DATA in answers.values():
        return "**Not decided yet.**"
    leading = [labels[a] for a, v in answers.items() if v == LEADS]
    if len(leading) == len(answers):
        return "**Yes, with every learner.**"
    if not leading:
        return "**No: with none of the learners.**"
    others = [labels[a] for a, v in answers.items() if v != LEADS]
    return f"**With {' and '.join(leading)}, not with {' and '.join(others)}.**"


def section(frame: pd.DataFrame, figures: dict[str, FigureData]) -> Section | None:
    """Scores per learner and buffer, DHER - HER per learner with P(improvement), the answers, CPU time per run,
    and what is still missing with the command that trains it."""
    data = figures.get(FIGURE)
    if data is None:
        return None
    scores = ["| learner | replay | seeds (complete / expected) | final success | AUC | CPU minutes per run |",
              "|---|---|---|---|---|---|"]
    diffs = ["| learner | DHER - HER, final success | P(improvement) | DHER - HER, AUC | P(improvement) | "
             "CPU minutes per run, both buffers | answer |", "|---|---|---|---|---|---|---|"]
    answers: dict[str, str] = {}
    for algo, variant in learners(data):
        label = ALGOS[algo].label
        cells = [data.cell(method, variant) for method in ("her", "dher")]
        minutes = []
        for m in cells:
            if m is None:
                continue
            spent = cpu_minutes(frame, m)
            minutes.append(spent)
            final, auc = (stats.mean(cell_scores(data, m.method, metric, variant)).format() for metric, _ in METRICS)
            scores.append(f"| {label} | {'DHER' if m.method == 'dher' else 'HER'} | {sum(m.complete)} / "
                          f"{len(m.expected) or '-'} | {final} | {auc} | {_minutes(spent)} |")
        results = {metric: evaluate_test(learner_test(algo, variant, metric), figures) for metric, _ in METRICS}
        answers[algo] = answer(results["final"])
        columns = []
        for metric, _ in METRICS:
            r = results[metric]
            columns += [r.estimate.format(3) if r.estimate is not None else "-",
                        r.poi.format(2) if r.poi is not None else "-"]
        both = np.concatenate(minutes) if minutes else np.zeros(0)
        diffs.append(f"| {label} | " + " | ".join(columns) + f" | {_minutes(both)} | {answers[algo]} |")
    missing = data.missing_lines()
    said = "; ".join(f"{ALGOS[a].label}: {v}" for a, v in answers.items())
    todo = (" Missing: " + "; ".join(missing) + ". `dherbench run learners` trains them (`dherbench run learners "
            "--dry-run` lists them with their CPU estimate).") if missing else ""
    finding = f"{_headline(answers)} Per learner, final success of DHER against HER's replay: {said}.{todo}"
    return Section(TITLE, finding, (
        "The paper's abstract says DHER \"can be used to enhance an arbitrary off-policy RL algorithm\"; the paper "
        "tests it with DDPG (and DQN on Dy-Snake) only. Here Dy-Pushing at v = 0.011 with the live goal, the one "
        "robotic task where DHER leads DDPG+HER like for like, runs with both replay buffers under three learners: "
        "DDPG (Figure 3c's runs, the same run ids), TD3 and SAC (`dherbench/sweeps/learners.toml`). Every learner "
        "keeps the companion's schedule and shared settings (3 x 256 networks, batch 256, 40 updates per 2 "
        "episodes, learning rate 1e-3, gamma 0.98, polyak 0.05, Baselines HER's observation normaliser) and its "
        "own standard settings where the companion has none (TD3: policy delay 2, target noise 0.2 clipped at 0.5, "
        "Gaussian exploration noise 0.2; SAC: entropy coefficient learned towards -dim(A)); DDPG's random actions, "
        "action penalty and return clipping are DDPG's own and stay with it (the grid's comments say which setting "
        "comes from where). Within a learner both buffers share every setting but the buffer.",
        "",
        f"{schedule_line(data)} Cells: mean [95% CI] over complete seeds; CPU minutes: each complete run's summed "
        "per-epoch process CPU time (`cpu_s`), the mean over runs (their range).",
        "",
        *scores,
        "",
        f"DHER - HER resamples each buffer's seeds on its own; P(improvement): the probability that a DHER run "
        f"scores above a HER run (ties count half). The answer is the claims' rule on final success: DHER leads "
        f"when the difference's CI lies above 0, trails when it lies below 0, ties when it holds 0 (a cell with "
        f"fewer than {MIN_SEEDS} complete seeds: no data).",
        "",
        *diffs,
        "",
        f"What the data show: {finding}",
        "",
    ))

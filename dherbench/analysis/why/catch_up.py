"""Do the baselines catch up? Dy-Pushing at three times the companion's budget.

The paper says of Figure 3: "The two baselines are not able to catch up even after we train them for thousands of
iterations." Every Figure 3 run stops at the companion's 50 epochs, where DHER on Dy-Pushing is still rising, so
the sentence cannot be tested there. The ``long`` grid trains the same cells for 150 epochs; its first 50 epochs
are Figure 3c's runs again, bit for bit on the CPU type that made them (the planned length does not enter
training). This section scores every run at 50, 100 and 150 epochs (each budget a prefix of the same run), and
answers in the claims' rule: a baseline does not catch up when DHER - baseline > 0 at 150 epochs (the whole CI
above 0), catches up when the difference's CI lies wholly at or below 0, and closes part of the gap when neither
holds but it gains more than DHER from epoch 50 to 150 (the difference of the two methods' per-run gains > 0).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ...experiment.provenance import recorded_cpu_model
from .. import stats
from ..claims import MIN_SEEDS, ddpg_name
from ..figure_data import FigureData, MethodData
from ..markdown import schedule_line
from ..scores import FINAL_FRACTION, run_score
from .section import Section

LONG, FIG3C = "long", "3c"  # the 150-epoch runs (long.toml) and Figure 3c's 50-epoch runs of the same cells
BUDGETS = (50, 100, 150)  # epochs: the companion's budget, twice it, three times it
BASELINES = ("her", "plain")  # DDPG+HER first: the like-for-like rival on Dy-Pushing
TITLE = "Do the baselines catch up?"
DO_NOT, CATCH_UP, CLOSE_PART = "they do not, at this budget", "they catch up", "they close part of the gap"


def prefix_scores(m: MethodData, epochs: int, metric: str) -> np.ndarray:
    """Each complete run's score over its first ``epochs`` epochs (final success: their last 10%)."""
    k = int(epochs)
    return np.array([run_score(m.x[:k], m.matrix[i, :k], metric) for i, c in enumerate(m.complete)
                     if c and m.matrix.shape[1] >= k])


def _decide(lo: float, hi: float) -> str:
    """The claims' rule for "difference > 0": supported when the CI lies above 0, contradicted when it lies at or
    below 0 (a tie at a bound, [0, 0], included), inconclusive otherwise."""
    return "supported" if lo > 0 else "contradicted" if hi <= 0 else "inconclusive"


def first_epoch_reaching(m: MethodData, target: float, window: int) -> float:
    """The first epoch at which the mean over complete seeds, averaged over the trailing ``window`` epochs (the
    final-success window at 50 epochs), reaches ``target``; NaN when it never does."""
    curves = np.array([m.matrix[i] for i, c in enumerate(m.complete) if c])
    if not len(curves):
        return math.nan
    mean = np.nanmean(curves, axis=0)
    trailing = pd.Series(mean).rolling(window, min_periods=window).mean().to_numpy()
    hits = np.flatnonzero(trailing >= target - 1e-12)
    return float(m.x[hits[0]]) if len(hits) else math.nan


def catch_up_answer(verdict_150: str, gain_verdict: str) -> str:
    """In plain words, from the test at 150 epochs and the test of the gains from 50 to 150."""
    if verdict_150 == "supported":
        return DO_NOT
    if verdict_150 == "contradicted":
        return CATCH_UP
    if gain_verdict == "supported":
        return CLOSE_PART
    return "not decided: neither the gap at 150 epochs nor its change from 50 has an interval that decides it"


def _headline(answers: list[str]) -> str:
    """The finding's bold headline from the baselines' answers: No (none catches up), Yes, or neither yet."""
    if answers and all(a == DO_NOT for a in answers):
        return "**No.**"
    if CATCH_UP in answers:
        return "**Yes, some.**"
    if answers and not any(a.startswith("no data") for a in answers):
        return "**Partly, or not decided.**"
    return "**Not decided yet.**"


def identity_lines(figures: dict[str, FigureData]) -> list[str]:
    """Whether each long run's first 50 epochs equal Figure 3c's run of the same cell and seed (test success)."""
    if FIG3C not in figures:
        return []
    rows = []
    for m in figures[LONG].methods:
        short = figures[FIG3C].cell(m.method)
        if short is None:
            continue
        for i, seed in enumerate(m.seeds):
            if seed not in short.seeds or m.matrix.shape[1] < BUDGETS[0]:
                continue
            j = short.seeds.index(seed)
            a, b = m.matrix[i, :BUDGETS[0]], short.matrix[j, :BUDGETS[0]]
            same = bool(np.array_equal(a, b, equal_nan=True)) and not np.isnan(a).any()
            why = _unmatched_machine(figures, m.run_ids[i], short.run_ids[j])
            rows.append(f"{m.legend} seed {seed}: {'identical' if same else 'different'}"
                        + (f" ({why})" if why else ""))
    if not rows:
        return []
    return ["", "First 50 epochs against Figure 3c's run of the same cell and seed (test success, every epoch): "
            + "; ".join(rows) + ". `python benchmarks/prefix_check.py SHORT_ID LONG_ID [--retrain]` compares "
            "every stored column, and with `--retrain` trains the short run's recipe again here to tell a leak of "
            "the planned length from a run this machine does not reproduce."]


def _made_by(figures: dict[str, FigureData], run_id: str) -> tuple:
    """(CPU type, dherbench version) a run of the long figure or of Figure 3c records (None where it records
    none)."""
    for data in (figures[LONG], figures[FIG3C]):
        if data.selection is None or data.selection.frame.empty:
            continue
        rows = data.selection.frame[data.selection.frame["run_id"] == run_id]
        if len(rows):
            saved = rows["config"].iloc[0] or {}
            return recorded_cpu_model(saved), (saved.get("provenance") or {}).get("dherbench_version")
    return None, None


def _unmatched_machine(figures: dict[str, FigureData], long_id: str, short_id: str) -> str:
    """Why two runs' bits are not expected to match ("" where both record the same CPU type)."""
    (cpu, _), (short_cpu, version) = _made_by(figures, long_id), _made_by(figures, short_id)
    if short_cpu is None:
        return f"Figure 3c's run was made by dherbench {version or 'of no recorded version'} and records no CPU " \
               "type: its bits are not expected to match"
    return "" if short_cpu == cpu else f"made on {short_cpu} and {cpu}: not expected to match"


def _gains(m: MethodData) -> np.ndarray:
    return prefix_scores(m, BUDGETS[-1], "final") - prefix_scores(m, BUDGETS[0], "final")


def section(frame: pd.DataFrame, figures: dict[str, FigureData]) -> Section | None:
    """The catch-up section: scores at 50, 100 and 150 epochs, DHER - baseline at each, when each method first
    reaches DHER's epoch-50 success, and the answer per baseline."""
    if LONG not in figures:
        return None
    data = figures[LONG]
    dher = data.cell("dher")
    cells = [m for m in data.methods if m.method in ("dher", *BASELINES)]
    table = ["| method | seeds | " + " | ".join(f"final at {b}" for b in BUDGETS) + " | "
             + " | ".join(f"AUC at {b}" for b in BUDGETS) + " |", "|---|---|" + "---|" * (2 * len(BUDGETS))]
    for m in cells:
        finals = [stats.mean(prefix_scores(m, b, "final")).format() for b in BUDGETS]
        aucs = [stats.mean(prefix_scores(m, b, "auc")).format() for b in BUDGETS]
        table.append(f"| {m.legend} | {sum(m.complete)} / {len(m.expected) or '-'} | "
                     + " | ".join(finals + aucs) + " |")
    ready = dher is not None and len(prefix_scores(dher, BUDGETS[-1], "final")) >= MIN_SEEDS
    window = max(1, math.ceil(FINAL_FRACTION * BUDGETS[0]))
    diffs = ["| DHER - | " + " | ".join(f"final at {b}" for b in BUDGETS)
             + " | gain 50 to 150, baseline - DHER | answer |", "|---|" + "---|" * (len(BUDGETS) + 2)]
    answers, reach = [], []
    target = float(np.mean(prefix_scores(dher, BUDGETS[0], "final"))) if ready else math.nan
    for m in cells:
        if ready:
            epoch = first_epoch_reaching(m, target, window)
            reach.append(f"{m.legend}: {'not within ' + str(BUDGETS[-1]) if math.isnan(epoch) else f'epoch {epoch:g}'}")
        if m.method == "dher":
            continue
        name = ddpg_name(m.method)
        if not ready or len(prefix_scores(m, BUDGETS[-1], "final")) < MIN_SEEDS:
            diffs.append(f"| {name} | " + " | ".join("-" for _ in BUDGETS) + " | - | no data |")
            answers.append((name, f"no data (fewer than {MIN_SEEDS} complete 150-epoch runs of it or of DHER)"))
            continue
        estimates = [stats.pooled_difference([(prefix_scores(dher, b, "final"), prefix_scores(m, b, "final"))])
                     for b in BUDGETS]
        gain = stats.pooled_difference([(_gains(m), _gains(dher))])
        answer = catch_up_answer(_decide(estimates[-1].low, estimates[-1].high), _decide(gain.low, gain.high))
        diffs.append(f"| {name} | " + " | ".join(e.format() for e in estimates) + f" | {gain.format()} | {answer} |")
        answers.append((name, answer))
    missing = "" if all(sum(m.complete) >= len(m.expected) for m in cells) else (
        " `dherbench run long --dry-run` lists the runs still to train.")
    finding = f"{_headline([a for _, a in answers])} Per baseline after {BUDGETS[-1]} epochs: " + (
        "; ".join(f"{name}: {a}" for name, a in answers) if answers else "no baseline has runs yet") + "." + missing
    lines = [
        "The paper: \"The two baselines are not able to catch up even after we train them for thousands of "
        "iterations.\" In the companion's schedule an epoch is 50 cycles of 40 updates, 2,000 updates, so its 50 "
        "epochs are already 100,000 updates. The long grid trains Dy-Pushing's DDPG+HER, DHER and DDPG (live goal, "
        "v = 0.011) for 150 epochs; each run is scored on its first 50, 100 and 150 epochs (final success: the "
        "last 10% of those epochs; AUC: the area under the success curve over them, divided by their span).",
        "",
        f"{schedule_line(data)} Cells show the mean [95% CI] over complete seeds.",
        "",
        *table,
        "",
        *diffs,
        "",
        "A baseline does not catch up when DHER - baseline > 0 at 150 epochs (CI above 0); it catches up when that "
        "CI lies at or below 0; it closes part of the gap when neither holds and it gains more than DHER from "
        "epoch 50 to 150 (CI of the difference of gains above 0).",
    ]
    if ready:
        lines += ["", f"First epoch at which each method's mean success (trailing {window}-epoch mean) reaches DHER's "
                  f"final success at epoch 50 ({target:.2f}): " + "; ".join(reach) + "."]
    lines += identity_lines(figures)
    lines += ["", f"The answer: {finding}", ""]
    return Section(TITLE, finding, tuple(lines))

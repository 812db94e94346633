"""Where the paper's text and its code disagree: three settings, each default kept, the other choice measured once.

- DHER's match search (``replay.search``): the paper's Algorithm 1 finds every pair of failed episodes whose
  goals meet within eps (``exact``, the default); the companion's DDPG buffer keeps one match per 1 cm cell, the
  last one written (``companion``). The ``search`` grid trains DHER with the companion's search on Dy-Pushing
  beside Figure 3c's stored DHER and DDPG+HER runs.
- The critic's target goal (``next_goal``): the paper's transitions read s_{t+1} with g_{t+1} (``next``, the
  default); the companion's DDPG reads it with g_t (``current``). The ``nextgoal`` grid trains DDPG+HER and DHER
  with ``current`` on Dy-Pushing beside Figure 3c's stored runs.
- Goals that never stop (``freeze``): the paper's goals change at every step whatever the agent does (``off``);
  the companion's Fetch tasks hold a caught goal still (``recheck``, the default). The ``freeze`` grid is a
  10-epoch pilot of ``off`` on Dy-Reaching and Dy-Pushing; its default-freeze cells are the first 10 epochs of
  Figure 3a's and 3c's stored runs (a DDPG run's first epochs do not depend on how many it plans).

Every answer is decided by the claims' rule (``verdicts.decide``) on the other choice minus the default: within
``CLOSE`` when the difference's CI lies inside (-CLOSE, CLOSE), moved by more than ``CLOSE`` when it lies wholly
outside, moved when it excludes 0 but is neither, not told apart otherwise. A grid without complete runs says
so and names the command that makes them.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd

from ...environments import get_task
from .. import stats
from ..claims import CLOSE, MIN_SEEDS, ZERO, Test, ddpg_name
from ..figure_data import FigureData, figure_data
from ..figures import FIGURES, FigureSpec, figure_grid
from ..markdown import (
    DIGITS,
    HYPOTHESIS_HEADER,
    estimate_columns,
    figure_table,
    format_hypothesis_test,
    metric_name,
    schedule_line,
    table_cell,
)
from ..scores import cell_scores
from ..verdicts import TestResult, decide, evaluate_test
from .section import Section

TITLE = "Where the paper's text and its code disagree"
QUESTION = "Where the paper's text and the companion code disagree, does the code's choice change the results?"
METHODS = ("her", "dher")
SEARCH = FigureSpec("search", "DHER's match search: Dy-Pushing, v = 0.011", "search", "dy-pushing", 0.011, METHODS,
                    kind="curves")
NEXT_GOAL = FigureSpec("nextgoal", "The critic's target goal: Dy-Pushing, v = 0.011", "nextgoal", "dy-pushing",
                       0.011, METHODS, kind="curves")
# the pilot's tasks, each with the Figure 3 panel whose stored runs hold the default freeze
FREEZE_TASKS = (("dy-reaching", "3a"), ("dy-pushing", "3c"))
FREEZE = {task: FigureSpec(f"freeze-{task}", f"Goals that never stop: {task}, v = 0.011", "freeze", task, 0.011,
                           METHODS, kind="curves") for task, _ in FREEZE_TASKS}
DEFAULT_FREEZE = "recheck"
# (stored column, how the tables name it): the pilot's three scores, each its runs' final value
FREEZE_COLUMNS = (("test_success_rate", "any-step success"), ("test_final_success_rate", "last-step success"),
                  ("test_final_distance", "final distance (m)"))
# what the other choice minus the default shows (``movement``), as the tables say it
WITHIN, MORE, MOVED, APART, NO_DATA = (f"within ±{CLOSE}", f"beyond ±{CLOSE}", "excludes 0", "not told apart",
                                       "no data")


# -- what the stored runs hold ------------------------------------------------------------------------------------
def column_data(data: FigureData, frame: pd.DataFrame, column: str) -> FigureData:
    """``data`` with every curve read from another stored column (NaN where a run lacks it)."""
    methods = []
    for m in data.methods:
        matrix = np.full(m.matrix.shape, np.nan)
        for i, run_id in enumerate(m.run_ids):
            run = frame[(frame["run_id"] == run_id) & (frame["epoch"] < matrix.shape[1])]
            if column in run and len(run):
                matrix[i, run["epoch"].to_numpy()] = run[column].to_numpy(dtype=float)
        methods.append(replace(m, matrix=matrix))
    return replace(data, methods=methods)


def prefix(data: FigureData, epochs: int) -> FigureData:
    """``data`` cut to its runs' first ``epochs`` epochs, a run complete when it has them all: what a run of that
    many epochs computes (its planned length does not enter DDPG's training). No selection: one schedule."""
    methods = []
    for m in data.methods:
        matrix = m.matrix[:, :epochs]
        complete = [bool(matrix.shape[1] == epochs and not np.isnan(row).any()) for row in matrix]
        methods.append(replace(m, x=m.x[:epochs], matrix=matrix, complete=complete))
    return replace(data, methods=methods, selection=None)


def movement(estimate: stats.Estimate | None) -> str:
    """What a difference's CI says (module docstring): WITHIN, MORE, MOVED, APART or NO_DATA."""
    if estimate is None or not estimate.has_ci:
        return NO_DATA
    low, high = estimate.low, estimate.high
    close = decide("close", low, high, CLOSE)
    if close == "supported":
        return WITHIN
    if close == "contradicted":
        return MORE
    return MOVED if "supported" in (decide("greater", low, high), decide("greater", -high, -low)) else APART


def movement_words(kind: str, what: str) -> str:
    """What the other choice does to ``what``, in words (a movement other than NO_DATA)."""
    return {WITHIN: f"moves {what} by less than {CLOSE} (CI inside ±{CLOSE})",
            MORE: f"moves {what} by more than {CLOSE} (CI wholly beyond ±{CLOSE})",
            MOVED: f"moves {what} (CI excludes 0), by an amount these seeds cannot place against {CLOSE}",
            APART: f"leaves {what} not told apart from the default's (CI holds 0 and reaches past ±{CLOSE})"}[kind]


def strongest(kinds: list[str]) -> str:
    """The strongest movement among ``kinds``; NO_DATA while any is missing."""
    if not kinds:
        return NO_DATA
    for kind in (NO_DATA, MORE, MOVED, APART):
        if kind in kinds:
            return kind
    return WITHIN


# the short answer to "does the code's choice change the results?" per strongest movement
ANSWERS = {NO_DATA: "no runs yet", MORE: "yes", MOVED: "yes, a little", APART: "not decided", WITHIN: "no"}


def opening(kind: str) -> str:
    answer = ANSWERS[kind]
    return f"**{answer[0].upper() + answer[1:]}.**"


def change_test(figure: str, method: str, variant: str, metric: str) -> Test:
    """The other choice (the figure's ``variant``) minus the default (its own cell) for one method."""
    return Test(f"{ddpg_name(method)}: {variant} - default, {metric_name(metric)}", "close", metric,
                ((figure, method, variant),), ((figure, method),), threshold=CLOSE)


def gap_change(figures: dict[str, FigureData], other: tuple, default: tuple, metric: str = "final") -> stats.Estimate:
    """(DHER - DDPG+HER) under the other choice minus the same under the default, each cell resampled on its own.
    ``other``/``default``: (figure id, variant) of each choice's cells."""
    def scores(where, method):
        figure, variant = where
        values = cell_scores(figures[figure], method, metric, variant) if figure in figures else np.zeros(0)
        return values[~np.isnan(values)]

    samples = [scores(other, "dher"), scores(other, "her"), scores(default, "dher"), scores(default, "her")]
    if min(len(s) for s in samples) < MIN_SEEDS:
        return stats.Estimate(np.nan, np.nan, np.nan, tuple(len(s) for s in samples))
    return stats.bootstrap(samples, lambda a, b, c, d, axis=-1: (np.mean(a, axis=axis) - np.mean(b, axis=axis))
                           - (np.mean(c, axis=axis) - np.mean(d, axis=axis)))


def change_row(result: TestResult) -> str:
    """A table row for the other choice minus the default: its result is the movement its CI shows."""
    estimate, poi, seeds = estimate_columns(result)
    return f"| {table_cell(result.test.label)} | {estimate} | {poi} | {seeds} | **{movement(result.estimate)}** |"


def gap_row(label: str, estimate: stats.Estimate) -> str:
    """A table row for a change in the gap DHER - DDPG+HER (no P(improvement): four cells, not two)."""
    seeds = ", ".join(map(str, estimate.n)) if estimate.has_ci else "-"
    return f"| {label} | {estimate.format(DIGITS)} | - | {seeds} | **{movement(estimate)}** |"


def missing_line(grid: str, *data: FigureData) -> str:
    """'' when every expected seed of every cell is complete, else what is missing and the command that makes it
    (``data``: the grid's figures, one per task)."""
    lines = [(f"{get_task(d.spec.task).paper_name}: " if len(data) > 1 else "") + line
             for d in data for line in d.missing_lines()]
    if not lines:
        return ""
    return (f"Runs missing ({'; '.join(lines)}): `dherbench run {grid}` trains them, `dherbench run {grid} "
            "--dry-run` lists what is left.")


# -- the three settings ---------------------------------------------------------------------------------------------
SEARCH_SOURCES = (
    "The paper (Algorithm 1, line 15): \"Search another E_j (i != j) in E where g^ac_{i,p} = g^de_{j,q}\", E the "
    "failed episodes, two positions being equal when \"close within the tolerance\" (section 4.1); \"we use two hash "
    "tables to store the trajectories of achieved goals and desired goals\" (section 3.2). `exact`, the default, finds "
    "every such pair. The companion code (mengf1/DHER, `dher/dher/ddpg_dher/dher_replay_buffer.py`, `store_episode`; "
    "`dher_sample.py`, `search_memory`) keys every next-step goal by `\"%.2f,%.2f,%.2f\"`, keeps one achieved, one "
    "desired and one match entry per key, the last writer winning, and draws the matches whose desired side failed: "
    "`companion`. The sampling after the search (the batch share, the window draw) is the same for both.")
NEXT_GOAL_SOURCES = (
    "The paper (Algorithm 1, lines 10-11): \"r_t := r(s_t, a_t, g_{t+1})\", \"Store the transitions "
    "(s_t||g_t, a_t, r_t, s_{t+1}||g_{t+1}) in R\": the critic's target reads s_{t+1} with g_{t+1} (`next`, the "
    "default). The companion's DDPG (mengf1/DHER, `dher/dher/ddpg_dher/dher_ddpg.py`, `sample_batch`: "
    "`transitions['g_2']` from `_preprocess_og(o_2, ag_2, g)`) reads it with g_t (`current`).")
FREEZE_SOURCES = (
    "The paper: \"Dynamic goals are not static and change at every timestep\" (section 3.1); \"No matter what actions "
    "are taken by the agent, the underlying rule of changing the goals' positions remain the same\" (section 4.1): "
    "`off`. The companion's Fetch tasks (mengf1/DHER, `dygym/dygym/envs/robotics/fetch_env.py`, `_step_callback`: "
    "`if not self.success: self._move_goal()`) hold a caught goal still: `recheck`, the default, kept because the "
    "paper's curves were made by that code and every stored Fetch run uses it.")


def _answer_line(words: str, missing: list[str]) -> list[str]:
    return [f"The answer: {' '.join([words, *missing])}", ""]


def search_part(frame: pd.DataFrame, data: FigureData) -> tuple[str, list[str]]:
    """DHER's match search: both sources, the scores, companion - exact, DHER against DDPG+HER under each search,
    the matches per epoch, the answer."""
    figures = {SEARCH.id: data}
    results = [evaluate_test(change_test(SEARCH.id, "dher", "companion", m), figures) for m in ("final", "auc")]
    leads = [evaluate_test(Test(f"DHER ({v or 'exact'} search) > DDPG+HER, final success", "greater", "final",
                                ((SEARCH.id, "dher", v) if v else (SEARCH.id, "dher"),), ((SEARCH.id, "her"),)),
                           figures) for v in (None, "companion")]
    kind = strongest([movement(r.estimate) for r in results])
    words = opening(kind)
    if kind != NO_DATA:
        final, auc = (movement(r.estimate) for r in results)
        words += (" The companion's search " + movement_words(final, "DHER's final success") + " and "
                  + movement_words(auc, "its AUC") + ".")
        lead = {"supported": "leads", "contradicted": "does not lead", "inconclusive": "is not told apart from"}
        if all(r.estimate is not None for r in leads):
            words += (f" DHER with the exact search {lead[leads[0].verdict]} DDPG+HER (final success), with the "
                      f"companion's it {lead[leads[1].verdict]} it: " + (
                          "the default does not decide the paper's claim on Dy-Pushing." if leads[0].verdict ==
                          leads[1].verdict else "the paper's claim on Dy-Pushing depends on which search DHER runs."))
        exact = stats.mean(cell_scores(data, "dher", "final"))
        other = stats.mean(cell_scores(data, "dher", "final", "companion"))
        if exact.has_ci and not exact.low <= other.value <= exact.high:
            words += (f" The companion's search puts DHER's final success ({other.value:.2f}) outside the exact "
                      f"search's 95% interval [{exact.low:.2f}, {exact.high:.2f}]: every stored DHER cell was "
                      "trained under a default that this measurement puts in question.")
    missing = missing_line("search", data)
    lines = ["### DHER's match search (`replay.search`)", "", SEARCH_SOURCES, "",
             f"{schedule_line(data)} Cells show the mean [95% CI] over complete seeds.", "", *figure_table(data), "",
             *HYPOTHESIS_HEADER, *map(change_row, results), *map(format_hypothesis_test, leads), "",
             *match_table(frame, data)]
    return ANSWERS[kind], lines + [""] + _answer_line(words, [missing] if missing else [])


def match_table(frame: pd.DataFrame, data: FigureData) -> list[str]:
    """Stored matches (``dher_matches``) and matches found so far (``dher_matches_found``) at every 5th epoch, the
    mean over complete seeds, per search."""
    searches = [name for name, variant in (("exact", None), ("companion", "companion"))
                if data.cell("dher", variant) is not None and data.cell("dher", variant).run_ids]
    if not searches:
        return []
    columns = {(name, col): column_data(data, frame, col).cell("dher", None if name == "exact" else name)
               for name in searches for col in ("dher_matches", "dher_matches_found")}
    epochs = max(m.matrix.shape[1] for m in columns.values())
    rows = ["| epoch | " + " | ".join(f"{name}: {'held' if col == 'dher_matches' else 'found'}"
                                      for name, col in columns) + " |", "|---|" + "---|" * len(columns)]
    for e in sorted({1, *range(5, epochs + 1, 5), epochs}):
        values = []
        for m in columns.values():
            done = m.matrix[[i for i, c in enumerate(m.complete) if c], e - 1] if e <= m.matrix.shape[1] else []
            values.append(f"{np.nanmean(done):,.0f}" if len(done) and not np.isnan(done).all() else "-")
        rows.append(f"| {e} | " + " | ".join(values) + " |")
    return ["DHER's matches per epoch, the mean over complete seeds: *held* is what sampling draws from "
            "(`dher_matches`: the exact search's stored rows, at most 1e6; the companion's match entries whose "
            "desired side failed), *found* every match found so far (`dher_matches_found`; the companion's counts "
            "every write into its match dict, overwritten ones included).", "", *rows]


def next_goal_part(data: FigureData) -> tuple[str, list[str]]:
    """The critic's target goal: both sources, the scores, current - next per method and for the gap, the answer."""
    figures = {NEXT_GOAL.id: data}
    results = [evaluate_test(change_test(NEXT_GOAL.id, m, "current", metric), figures)
               for m in METHODS for metric in ("final", "auc")]
    gap = gap_change(figures, (NEXT_GOAL.id, "current"), (NEXT_GOAL.id, None))
    kinds = [movement(r.estimate) for r in results[::2]] + [movement(gap)]  # final success: each method, the gap
    kind = strongest(kinds)
    words = opening(kind)
    if kind != NO_DATA:
        words += (" Reading s_{t+1} with g_t " + movement_words(kinds[0], "DDPG+HER's final success") + ", "
                  + movement_words(kinds[1], "DHER's") + " and " + movement_words(kinds[2], "the gap DHER - DDPG+HER")
                  + ".")
    missing = missing_line("nextgoal", data)
    lines = ["### The critic's target goal (`next_goal`)", "", NEXT_GOAL_SOURCES, "",
             f"{schedule_line(data)} Cells show the mean [95% CI] over complete seeds.", "", *figure_table(data), "",
             *HYPOTHESIS_HEADER, *map(change_row, results),
             gap_row("DHER - DDPG+HER: current - default, final success", gap), ""]
    return ANSWERS[kind], lines + _answer_line(words, [missing] if missing else [])


def travel_line() -> str:
    """How far a goal that never stops travels in an episode, against the span of the region it can be reached in
    along its path (the tasks' own law, horizon and measured region)."""
    parts = []
    for task, _ in FREEZE_TASKS:
        spec = get_task(task)
        parameters = spec.parameters()
        axis = np.asarray(spec.env_class.DIRECTIONS[parameters["goal_start"]], dtype=float)
        low, high = (np.asarray(b, dtype=float) for b in spec.env_class.REGION)
        span = float(np.abs((high - low) @ axis))
        steps = int(parameters["horizon"])
        travel = float(parameters["velocity"]) * steps
        name = ("+" if axis[np.argmax(np.abs(axis))] > 0 else "-") + "xyz"[int(np.argmax(np.abs(axis)))]
        reach = ("more than the whole span, so it is out of reach before the episode ends, every episode"
                 if travel > span else f"{travel / span:.0%} of it")
        parts.append(f"{spec.paper_name}'s goal covers {travel:.2f} m along {name} in its {steps} steps, where the "
                     f"region it can be reached in spans {span:.2f} m: {reach}")
    return ("With `freeze=off` the goal moves at every step, caught or not. " + "; ".join(parts)
            + " (`environments/fetch_base.py`'s measured regions). So under `off` a success at the last step needs "
            "a catch late in the episode, while under `recheck` a caught goal waits: last-step success and final "
            "distance show that; any-step success, the report's score, counts the catch itself.")


def freeze_part(frame: pd.DataFrame, figures: dict[str, FigureData]) -> tuple[str, list[str]]:
    """Goals that never stop: both sources, the travel, the pilot against the first epochs of Figure 3's runs."""
    grid = figure_grid("freeze")
    epochs = int(grid.schedule.get("epochs", 10)) if grid is not None else 10
    rows = ["| task | method | freeze | seeds | " + " | ".join(name for _, name in FREEZE_COLUMNS) + " | AUC |",
            "|---|---|---|---|" + "---|" * (len(FREEZE_COLUMNS) + 1)]
    tested, per_task, pilots = [], [], []
    for task, panel in FREEZE_TASKS:
        pilot = figure_data(frame, FREEZE[task])
        pilots.append(pilot)
        default = prefix(figures[panel] if panel in figures else figure_data(frame, FIGURES[panel]), epochs)
        sets = {column: {"off": column_data(pilot, frame, column), DEFAULT_FREEZE: column_data(default, frame, column)}
                for column, _ in FREEZE_COLUMNS}
        for method in METHODS:
            for freeze in (DEFAULT_FREEZE, "off"):
                cells = [stats.mean(cell_scores(sets[c][freeze], method, "final")).format(DIGITS)
                         for c, _ in FREEZE_COLUMNS]
                any_step = sets["test_success_rate"][freeze]
                auc = stats.mean(cell_scores(any_step, method, "auc")).format(DIGITS)
                m = any_step.cell(method)
                rows.append(f"| {task} | {ddpg_name(method)} | {freeze} | {sum(m.complete) if m else 0} | "
                            + " | ".join(cells) + f" | {auc} |")
        kinds, signal = [], False
        for column, name in FREEZE_COLUMNS[:2]:  # any-step and last-step success
            for method in METHODS:
                test = Test(f"{task}: {ddpg_name(method)}: off - {DEFAULT_FREEZE}, {name}", "close", "final",
                            (("off", method),), ((DEFAULT_FREEZE, method),), threshold=CLOSE)
                result = evaluate_test(test, sets[column])
                tested.append(change_row(result))
                if column == "test_success_rate":  # the report's score decides; last-step success is shown
                    kinds.append(movement(result.estimate))
                    finals = [cell_scores(sets[column][f], method, "final") for f in ("off", DEFAULT_FREEZE)]
                    signal |= any(len(f) and np.nanmean(f) >= ZERO for f in finals)
        gap = gap_change(sets["test_success_rate"], ("off", None), (DEFAULT_FREEZE, None))
        tested.append(gap_row(f"{task}: DHER - DDPG+HER: off - {DEFAULT_FREEZE}, any-step success", gap))
        per_task.append((task, [*kinds, movement(gap)], signal))  # DDPG+HER's, DHER's, the gap's
    kind = strongest([k for _, kinds, _ in per_task for k in kinds])
    words = opening(kind)
    if kind != NO_DATA:
        for task, (her, dher, gap_kind), signal in per_task:
            words += f" {get_task(task).paper_name}: " + (
                f"no signal yet, every cell's any-step success below {ZERO} at {epochs} epochs under both settings."
                if not signal else "goals that never stop " + movement_words(her, "DDPG+HER's any-step success")
                + ", " + movement_words(dher, "DHER's") + " and " + movement_words(gap_kind, "the gap") + ".")
        worth = [get_task(t).paper_name for t, kinds, signal in per_task
                 if signal and strongest(kinds) in (MORE, MOVED)]
        if worth:
            words += (f" A grid of `freeze=off` at the companion's 50 epochs is worth running: the pilot moves "
                      f"{' and '.join(worth)} at {epochs} epochs already.")
        elif all(signal and strongest(kinds) == WITHIN for _, kinds, signal in per_task):
            words += (" A grid of `freeze=off` at the companion's 50 epochs is not worth running on this evidence: "
                      f"nothing moves by {CLOSE}.")
        else:
            words += (" The pilot cannot say whether a grid of `freeze=off` at the companion's 50 epochs is worth "
                      "running.")
    else:
        words += " Whether a grid of `freeze=off` at the companion's 50 epochs is worth running waits for the pilot."
    lines = ["### Goals that never stop (`freeze`)", "", FREEZE_SOURCES, "", travel_line(), "",
             f"A pilot of {epochs} epochs (the `freeze` grid: DDPG+HER and DHER live, v = 0.011); the "
             f"`{DEFAULT_FREEZE}` rows are the first {epochs} epochs of Figure 3's stored runs of the same cells "
             f"(every stored seed). Final values: the last 10% of those {epochs} epochs.", "", *rows, "",
             *HYPOTHESIS_HEADER, *tested, ""]
    missing = missing_line("freeze", *pilots)
    return ANSWERS[kind], lines + _answer_line(words, [missing] if missing else [])


def section(frame: pd.DataFrame, figures: dict[str, FigureData]) -> Section:
    """The three settings, each with both sources, what the stored runs say and a plain answer."""
    search_answer, search_lines = search_part(frame, figure_data(frame, SEARCH))
    goal_answer, goal_lines = next_goal_part(figure_data(frame, NEXT_GOAL))
    freeze_answer, freeze_lines = freeze_part(frame, figures)
    answers = (("the companion's search", search_answer), ("the critic's target g_t", goal_answer),
               ("goals that never stop", freeze_answer))
    if all(a == ANSWERS[NO_DATA] for _, a in answers):
        finding = ("**No runs yet.** No setting has complete runs of its other choice yet: `dherbench run search`, "
                   "`dherbench run nextgoal` and `dherbench run freeze` make them (with `--dry-run`, each lists what "
                   "it has left).")
    else:
        headline = "; ".join(f"{name}: {a}" for name, a in answers)
        finding = f"**{headline[0].upper() + headline[1:]}.** Each answer, with both sources and its numbers, is below."
    intro = ("Where the paper's text speaks plainly and the companion code, which made the paper's curves, does "
             "otherwise, the default follows the paper (`search`, `next_goal`), except for the freeze, which stays "
             "the companion's because every stored Fetch run was made with it; each other choice is one setting "
             "away and measured once here (docs/settings.md quotes both sources). Each answer compares the other "
             "choice with the default by the claims' rule on the difference's 95% CI: "
             f"{WITHIN}, the choice moves the result by less than {CLOSE} (no); wholly beyond it, by more (yes); "
             "otherwise a CI that excludes 0 moves it a little, one that holds 0 does not tell them apart (not "
             "decided). Tests of the other choice minus the default show which; a test \"X > DDPG+HER\" is the "
             "claims' own (supported: its CI lies above 0).")
    return Section(TITLE, finding, question=QUESTION, lines=(
        intro, "", "| setting | the paper | the companion code | default | does the code's choice change it? |",
        "|---|---|---|---|---|",
        f"| `replay.search` | every failed pair within eps | one match per 1 cm cell, last writer | `exact` | "
        f"{search_answer} |",
        f"| `next_goal` | s_{{t+1}} with g_{{t+1}} | s_{{t+1}} with g_t | `next` | {goal_answer} |",
        f"| `freeze` | goals change at every step | a caught goal waits | `recheck` | {freeze_answer} |", "",
        *search_lines, *goal_lines, *freeze_lines, f"In short: {finding}", ""))

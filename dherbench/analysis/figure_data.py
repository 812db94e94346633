"""A figure's data: its cells' curves from the stored runs, with what its grid expects and what is missing.

A curve figure's cells (``MethodData``) are each method of its spec and its grid's variants of it, every cell the
runs of its seeds as a (seeds x points) matrix. What the grid asks for and the runs lack makes the figure "partial"
(the missing seeds are listed); drawn from ``--smoke`` runs it expects the seeds of the grid's smoke form and is
"smoke": a check that everything runs, not a result. Runs still training are part of a figure as far as they go
(and make it partial); scores use complete runs only. A final-success or sweep figure is made of several curve
figures' data (``FigureParts``); the overview is a table of final success per method, task and velocity.

Drawing them is ``curve_plots``, ``final_plots`` and ``sweep_figure``; the report's tables read the same data.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from ..baselines.methods import ALGOS, METHODS
from ..environments import TASKS, get_task
from . import stats
from .figures import (
    FigureSpec,
    cell_legend,
    cell_reading,
    expected_seeds,
    figure_cells,
    figure_grid,
    grid_request,
    legend_name,
    row_label,
)
from .load import Selection, curves, default_velocity, same_velocity, select
from .scores import FINAL_FRACTION


@dataclass
class MethodData:
    """One curve: a method, or one variant of it (``variant`` names it; None: the grid's own cell)."""

    method: str
    legend: str
    x: np.ndarray
    matrix: np.ndarray  # seeds x points, NaN where a run has not got that far
    run_ids: list[str]
    seeds: list[int]
    complete: list[bool]
    expected: set[int]
    variant: str | None = None
    variant_index: int = -1  # which of the method's variants (its line style); -1: the method's own
    settings: dict = field(default_factory=dict)  # the variant's hyperparameters ({}: the grid's own cell)
    reading: str = ""  # the legend's name for which of the method's cells it is (``cell_reading``)
    algo: str | None = None  # the learner a cell of ``Grid.learners`` trains with (legends name it); None: the figure's

    @property
    def missing(self) -> list[int]:
        return sorted(self.expected - set(self.seeds))

    @property
    def in_progress(self) -> int:
        return sum(not c for c in self.complete)

    def complete_curves(self) -> list[np.ndarray]:
        return [self.matrix[i] for i, c in enumerate(self.complete) if c]


@dataclass
class FigureData:
    spec: FigureSpec
    velocity: float | None
    methods: list[MethodData]
    selection: Selection | None
    notes: list[str] = field(default_factory=list)

    def cell(self, method: str, variant: str | None = None) -> MethodData | None:
        return next((m for m in self.methods if m.method == method and m.variant == variant), None)

    @property
    def smoke(self) -> bool:
        return self.selection is not None and self.selection.smoke

    @property
    def partial(self) -> bool:
        return any(m.missing or m.in_progress for m in self.methods)

    @property
    def empty(self) -> bool:
        return all(len(m.run_ids) == 0 for m in self.methods)

    def missing_lines(self) -> list[str]:
        """One line per method that lacks seeds or has runs still training."""
        lines = []
        for m in self.methods:
            parts = []
            if m.missing:
                which = f" (seed{'s' * (len(m.missing) > 1)} {_ranges(m.missing)})"
                seeds = "" if len(m.missing) == len(m.expected) else which
                parts.append(f"{len(m.missing)} of {len(m.expected)} seeds missing{seeds}")
            if m.in_progress:
                parts.append(f"{m.in_progress} run(s) in progress")
            if parts:
                lines.append(f"{m.legend}: {', '.join(parts)}")
        return lines

    def common_count(self) -> tuple[int, int]:
        """(seeds drawn, seeds expected) of most drawn curves (a tie: the more seeds); the caption's n."""
        counts: dict[tuple[int, int], int] = {}
        for m in self.methods:
            if m.run_ids:
                key = (len(m.run_ids), len(m.expected))
                counts[key] = counts.get(key, 0) + 1
        return max(counts, key=lambda c: (counts[c], c)) if counts else (0, 0)

    def seeds_label(self, m: MethodData) -> str:
        """A curve's own count for its legend ("n=2", "n=3 of 4"), "" where it has the caption's."""
        n, expected = self.common_count()
        if (len(m.run_ids), len(m.expected)) == (n, expected):
            return ""
        return f"n={len(m.run_ids)}" + (f" of {len(m.expected)}" if m.expected and len(m.expected) != expected else "")

    def summary(self) -> str:
        """The footnote's line on seeds and bands, said once for every curve, and what is not drawn yet."""
        drawn = [m for m in self.methods if m.run_ids]
        if not drawn:
            return ""
        n, expected = self.common_count()
        of = f" of {expected}" if expected and expected != n else ""
        text = f"curves: the mean of n={n}{of} seeds each"
        if any(self.seeds_label(m) for m in drawn):
            text += " (the legend gives n where a curve has another count)"
        text += f"; {stats.band_label(n)}"
        others = {k: stats.band_label(k) for k in sorted({len(m.run_ids) for m in drawn}, reverse=True)}
        others = [f"n={k}: {v.removeprefix('band: ')}" for k, v in others.items() if v != stats.band_label(n)]
        if others:
            text += f" ({'; '.join(others)})"
        parts = [text]
        absent = [m.legend for m in self.methods if not m.run_ids]
        if absent:
            parts.append("no runs yet: " + ", ".join(absent))
        running = [f"{m.legend} {m.in_progress}" for m in self.methods if m.in_progress]
        if running:
            parts.append("runs in progress (drawn as far as they go): " + ", ".join(running))
        return "; ".join(parts)


def _ranges(values: list[int]) -> str:
    """[0, 1, 2, 4] -> '0-2, 4'."""
    out, start = [], None
    for i, v in enumerate(values):
        if start is None:
            start = v
        if i + 1 == len(values) or values[i + 1] != v + 1:
            out.append(str(start) if start == v else f"{start}-{v}")
            start = None
    return ", ".join(out)


def figure_data(frame: pd.DataFrame, spec: FigureSpec, task: str | None = None,
                smoke: bool | None = None) -> FigureData:
    """The runs and curves of one curve figure (or of one task of a final-success figure), with what is
    missing against its grid (``smoke``: against its ``--smoke`` form; None: where the runs are smoke ones)."""
    task = task or spec.task
    if task is None:
        raise ValueError(f"figure {spec.id} has no curves of its own; use overview_data or final_data")
    velocity = default_velocity(task) if spec.velocity is None else spec.velocity
    grid = figure_grid(spec.grid)
    if grid is not None and grid.learners:  # cells of several algorithms: each learner's runs selected apart
        return learners_data(frame, spec, grid, task, smoke)
    cells = figure_cells(spec, grid)
    variants = {m: grid.variants_of(m) for m in spec.methods} if grid is not None else {}
    selection = select(frame, task, velocity, spec.methods, variants, grid_request(grid, task))
    expected = expected_seeds(grid, smoke=selection.smoke if smoke is None else smoke)
    methods = []
    for method, variant in cells:
        name = variant.name if variant is not None else None
        x, matrix, run_ids = curves(selection, method, spec.x, name)
        runs = selection.runs.set_index("run_id") if run_ids else None
        seeds = [int(runs.loc[r, "seed"]) for r in run_ids] if run_ids else []
        complete = [bool(runs.loc[r, "complete"]) for r in run_ids] if run_ids else []
        index = _variant_index(grid, method, variant, spec.line_by) if variant is not None else -1
        methods.append(MethodData(method, cell_legend(method, spec.algo_label, variant, grid), x, matrix, run_ids,
                                  seeds, complete, _expected_for(expected, task, velocity, method, name), name,
                                  index, dict(variant.hyperparameters) if variant is not None else {},
                                  cell_reading(method, variant, grid)))
    notes = list(selection.ignored)
    if selection.schedule is not None:
        failed = selection.runs[selection.runs["failed"] & ~selection.runs["complete"]]
        notes += [f"run {r.run_id} ({r.method}, seed {r.seed}) failed at epoch {r.epochs_done} of {r.epochs_planned}"
                  for r in failed.itertuples()]
    return FigureData(spec, velocity, methods, selection, notes)


def _expected_for(cells: dict, task: str, velocity: float, method: str, variant: str | None = None) -> set[int]:
    for (t, m, v, var), seeds in cells.items():
        if t == task and m == method and same_velocity(v, velocity) and var == variant:
            return seeds
    return set()


def _variant_index(grid, method: str, variant, line_by) -> int:
    """A variant's line style (-1: the method's own). In a ``line_by`` figure a variant that sets only that
    setting is its method's own cell in another panel, and variants that differ only in it share a style."""
    drop = line_by[0] if line_by is not None else None
    kinds = []
    for v in grid.variants_of(method):
        kind = {k: x for k, x in v.hyperparameters.items() if k != drop}, dict(v.env_kwargs)
        if kind not in kinds and any(kind):
            kinds.append(kind)
    kind = {k: x for k, x in variant.hyperparameters.items() if k != drop}, dict(variant.env_kwargs)
    return kinds.index(kind) if kind in kinds else -1


def learners_data(frame: pd.DataFrame, spec: FigureSpec, grid, task: str | None = None,
                  smoke: bool | None = None) -> FigureData:
    """A figure of a grid whose variants train other algorithms (``Grid.learners``, learners.toml). Runs of two
    algorithms are two experiments, so each learner's cells are ``figure_data`` of ``Grid.of_learner`` (its runs
    selected on their own), then joined: a learner variant's cells carry its name as their variant, every cell
    its algorithm in ``settings`` (``line_by = ("algo", ...)`` draws a panel per learner) and in its legend."""
    parts, methods, notes = [], [], []
    for learner in (None, *grid.learners):
        sub = grid.of_learner(learner)
        algo = sub.algo_for(task or spec.task)
        kept = tuple(m for m in spec.methods if m in sub.methods)
        mine = frame[frame["algo"] == algo] if not frame.empty else frame  # another learner's runs are not left out
        part = figure_data(mine, replace(spec, grid=sub, methods=kept), task, smoke)
        label = learner.label if learner is not None else grid.base_label or ALGOS[algo].label
        for m in part.methods:
            name = legend_name(m.method, algo)
            shown = m.reading if label in name else f"{m.reading}, {label}" if m.reading else label
            methods.append(replace(m, legend=f"{name} ({shown})" if shown else name,
                                   variant=learner.name if learner is not None else m.variant,
                                   settings={**m.settings, "algo": algo},
                                   reading=f"{m.reading}, {label}" if m.reading else label, algo=algo))
        notes += [f"{label}: {note}" for note in part.notes]
        if part.selection is not None and part.selection.schedule is not None:
            tag = learner.name if learner is not None else ""
            parts.append(replace(part.selection, frame=part.selection.frame.assign(
                variant=part.selection.frame["variant"].replace("", tag) if tag else part.selection.frame["variant"])))
    velocity = default_velocity(task or spec.task) if spec.velocity is None else spec.velocity
    return FigureData(spec, velocity, methods, joint_selection(parts), notes)


def joint_selection(parts: list[Selection]) -> Selection | None:
    """Several learners' selections as one: their rows, and a schedule key holding what they share, with the
    algorithms listed ("ddpg, td3, sac": what a figure's schedule line names); None when no part has runs."""
    if not parts:
        return None
    keys = [json.loads(p.schedule) for p in parts]
    shared = {k: v for k, v in keys[0].items() if all(key.get(k) == v for key in keys[1:])}
    shared["algo"] = ", ".join(str(key.get("algo")) for key in keys)
    return Selection(pd.concat([p.frame for p in parts], ignore_index=True),
                     json.dumps(shared, sort_keys=True, default=str), [line for p in parts for line in p.ignored])


class FigureParts:
    """A figure made of several curve figures' data (per task, per velocity): partial, empty, what is missing."""

    def parts(self) -> list[tuple[str, FigureData]]:
        """(the label its lines carry, its data), in the figure's order."""
        raise NotImplementedError

    @property
    def partial(self) -> bool:
        return any(d.partial for _, d in self.parts())

    @property
    def empty(self) -> bool:
        return all(d.empty for _, d in self.parts())

    @property
    def smoke(self) -> bool:
        return any(d.smoke for _, d in self.parts())

    def missing_lines(self) -> list[str]:
        return [f"{label}: {line}" for label, d in self.parts() for line in d.missing_lines()]

    def notes(self) -> list[str]:
        return [f"{label}: {line}" for label, d in self.parts() for line in d.notes]


@dataclass
class FinalData(FigureParts):
    """A final-success figure: per task, the figure data of its cells (scored over complete runs)."""

    spec: FigureSpec
    tasks: dict[str, FigureData]

    def parts(self) -> list[tuple[str, FigureData]]:
        return [(get_task(t).paper_name, d) for t, d in self.tasks.items()]


def final_data(frame: pd.DataFrame, spec: FigureSpec) -> FinalData:
    parts = {task: figure_data(frame, spec, task) for task in spec.tasks}
    return FinalData(spec, smoke_alike(parts, lambda task: figure_data(frame, spec, task, smoke=True)))


def smoke_alike(parts: dict, smoke_part) -> dict:
    """A figure's parts, those with no runs against the grid's ``--smoke`` form (``smoke_part(key)``) where
    another is drawn from smoke runs: a smoke run of one speed is not five seeds missing at the others."""
    if not any(d.smoke for d in parts.values()):
        return parts
    return {key: smoke_part(key) if d.empty else d for key, d in parts.items()}


def final_scores(m: MethodData) -> np.ndarray:
    """Final success of each complete run of a curve."""
    return run_final_scores(m.complete_curves())


def run_final_scores(curves_: list[np.ndarray]) -> np.ndarray:
    return np.array([stats.final_score(c[~np.isnan(c)], FINAL_FRACTION) for c in curves_])


@dataclass
class OverviewData:
    columns: list[tuple[str, float]]  # (task, velocity)
    methods: list[str]
    values: np.ndarray  # methods x columns: mean final success over complete runs (NaN: none)
    counts: np.ndarray  # complete runs per cell
    running: np.ndarray  # incomplete runs per cell
    expected: np.ndarray  # seeds the full grid asks for per cell (its smoke form's where the runs are smoke)
    notes: list[str] = field(default_factory=list)
    smoke: bool = False  # some column drawn from --smoke runs

    @property
    def partial(self) -> bool:
        return bool(np.any(self.counts < self.expected))

    @property
    def empty(self) -> bool:
        return not np.any(self.counts)

    def missing_lines(self) -> list[str]:
        """One line per method with cells short of complete seeds."""
        lines = []
        for i, method in enumerate(self.methods):
            short = self.counts[i] < self.expected[i]
            if short.any():
                lines.append(f"{row_label(method)}: {int(short.sum())} of {int((self.expected[i] > 0).sum())} "
                             f"cells short of complete seeds ({int((self.expected[i] - self.counts[i])[short].sum())}"
                             f" of {int(self.expected[i].sum())} runs not complete)")
        return lines


def overview_data(frame: pd.DataFrame, grid: str = "full") -> OverviewData:
    grid_spec = figure_grid(grid)
    cells = expected_seeds(grid_spec)
    methods = list(METHODS)
    columns = sorted({(t, v) for (t, _, v, _) in cells}, key=lambda c: (list(TASKS).index(c[0]), c[1]))
    if not frame.empty:
        for task, velocity in frame[["task", "velocity"]].drop_duplicates().itertuples(index=False):
            if task in TASKS and not any(t == task and same_velocity(v, velocity) for t, v in columns):
                columns.append((task, float(velocity)))
    values = np.full((len(methods), len(columns)), np.nan)
    counts = np.zeros_like(values, dtype=int)
    running = np.zeros_like(counts)
    expected = np.zeros_like(counts)
    notes = []
    selections = [select(frame, task, velocity, methods, request=grid_request(grid_spec, task))
                  for task, velocity in columns]
    smoke = any(s.smoke for s in selections)
    smoke_cells = expected_seeds(grid_spec, smoke=True) if smoke else {}
    for j, ((task, velocity), selection) in enumerate(zip(columns, selections)):
        notes += [f"{get_task(task).paper_name} v={velocity:g}: {line}" for line in selection.ignored]
        alike = selection.smoke or (smoke and selection.frame.empty)  # an empty column beside smoke ones: smoke
        for i, method in enumerate(methods):
            expected[i, j] = len(_expected_for(smoke_cells if alike else cells, task, velocity, method))
            _, matrix, run_ids = curves(selection, method)
            if not run_ids:
                continue
            runs = selection.runs.set_index("run_id")
            done = [matrix[k] for k, r in enumerate(run_ids) if bool(runs.loc[r, "complete"])]
            counts[i, j] = len(done)
            running[i, j] = len(run_ids) - len(done)
            if done:
                values[i, j] = float(np.mean(run_final_scores(done)))
    return OverviewData(columns, methods, values, counts, running, expected, notes, smoke)


def figure_state(data) -> str:
    """What a figure's title, `dherbench plot` and REPORT.md say of its data (anything with ``empty``,
    ``partial`` and ``smoke``): "no data", "smoke" (``--smoke`` runs), "partial" (seeds missing or still
    training), both, or "" (complete)."""
    if data.empty:
        return "no data"
    return ", ".join(tag for tag, on in (("smoke", data.smoke), ("partial", data.partial)) if on)


def state_title(title: str, data) -> str:
    """``title`` with its data's state, e.g. "Figure 3a: ... (smoke, partial)"."""
    state = figure_state(data)
    return f"{title} ({state})" if state else title

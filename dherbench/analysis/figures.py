"""The paper's figures as data, and each one drawn from the stored metrics.

A figure is a task at one velocity with a list of methods (or the overview:
final success for every task, velocity and method; or a final-success figure
of some cells on several tasks; or a sweep figure, ``sweep_figure``: final
success and AUC of a task's cells against the goal's speed). Its curves are test success against epochs
(episodes on Dy-Snake), the mean over seeds with a band whose meaning depends
on n (a 95% bootstrap CI from 3 seeds, the range of 2, none for 1). The
caption says once how many seeds a curve has and what its band is; the legend
gives n only for a curve whose count differs. Each method has its own colour,
line style and markers, so identical curves stay visible; a method's variants
in its grid (``[variants.NAME]``) are drawn in the method's colour with a line
style of their own, and the legend names them. A figure may instead draw one
panel per value of a setting (``FigureSpec.line_by``: Dy-Snake's TD loss, Huber
| squared; the learner, DDPG | TD3 | SAC, where a grid's variants train other
algorithms, each learner's runs selected on their own), side by side on a shared
y axis, each method in the same colour and style in every panel. A curve may be smoothed over a window of
points (a figure's default, or ``--smooth``); the caption names the window, and
scores are always computed unsmoothed. The grid a figure comes from says which cells and seeds it
should have; missing ones are listed and the figure's title says "partial".
Drawn from ``--smoke`` runs, a figure expects the seeds of the grid's smoke
form and its title says "smoke": a check that everything runs, not a result.
Runs still training are drawn as far as they go (and make a figure partial);
the numbers in the report use complete runs only.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..baselines.methods import ALGOS, METHODS
from ..checks import check_integer
from ..environments import get_task
from ..experiment.config import stored_env_kwargs
from . import stats
from .load import Selection, curves, default_velocity, same_velocity, select
from .scores import FINAL_FRACTION

FORMATS = ("png", "pdf", "svg")
# One colour per method in every figure (matplotlib's tab10 entries).
METHOD_COLORS = {
    "plain": "#1f77b4",
    "her": "#ff7f0e",
    "dense": "#2ca02c",
    "dense2": "#9467bd",
    "herplus": "#8c564b",
    "dher": "#d62728",
}
# Line style and marker per method: identical curves (DDPG+HER under DHER at 1.0) stay distinguishable.
METHOD_STYLES = {
    "plain": ("-", "o"),
    "her": ("--", "s"),
    "dense": ("-.", "^"),
    "dense2": (":", "v"),
    "herplus": ((0, (5, 1, 1, 1)), "D"),
    "dher": ((0, (1, 1.5)), "*"),
}
# A variant's curve: its method's colour and marker (hollow), with one of these line styles.
VARIANT_LINESTYLES = ((0, (6, 2)), (0, (2, 2)), (0, (8, 2, 2, 2)))
MARKERS_PER_CURVE = 8
LEGEND_INSIDE_MAX = 8  # a curve figure with more cells than this draws its legend beside the axes
MIN_SEEDS_FOR_CI = 3  # below this a bootstrap "95% CI" is only the seeds' range, and is labelled so


@dataclass(frozen=True)
class FigureSpec:
    id: str
    title: str
    grid: str | object  # the sweeps/*.toml the figure's runs come from (or a Grid: a sweep built on the fly)
    task: str | None = None  # None: the overview (every task) or a final-success figure (``tasks``)
    velocity: float | None = None  # None: the task's default
    methods: tuple[str, ...] = ()
    x: str = "epochs"  # or "episodes" (Dy-Snake)
    algo_label: str = "ddpg"  # legend names: METHODS[m].legend(algo_label)
    smooth: int = 1  # default smoothing window, in points (1: none)
    tasks: tuple[str, ...] = ()  # a final-success figure's tasks (each at ``velocity``)
    # (hyperparameter, its values): one panel per value, in this order, each holding the cells at that value
    # (the first is the default, for cells that do not set it); ("algo", ...): one per learner (``learners_data``)
    line_by: tuple[str, tuple[str, ...]] | None = None
    velocities: tuple[float, ...] = ()  # a sweep figure's (``sweep_figure``): results of ``task`` against these
    marks: tuple[tuple[float, str], ...] = ()  # (x, label): vertical lines a curve figure draws (a budget's end)
    caption: str = ""  # said under the figure and in its report section (what in it is not the paper's)

    @property
    def kind(self) -> str:
        if self.velocities:
            return "sweep"
        return "curves" if self.task is not None else "final" if self.tasks else "overview"


_FIG3 = ("plain", "her", "dense", "dense2", "dher")
_ARC = ("plain", "her", "dher")  # Figure 3b read as a speed: the paper's sparse baselines beside DHER
_TD_LOSS = ("td_loss", ("huber", "squared"))  # Dy-Snake's DQN in both readings (snake.toml, herplus.toml)
_HERPLUS_ADDED = ("HER+ here is this project's addition: the paper runs HER+ on Dy-Snake only (Figure 7); on "
                  "Dy-Reaching it runs the goal's known straight-line law backwards.")
FIGURES: dict[str, FigureSpec] = {
    f.id: f
    for f in (
        FigureSpec("3a", "Figure 3a: Dy-Reaching, v = 0.011", "fig3", "dy-reaching", 0.011, _FIG3),
        FigureSpec("3b", "Figure 3b: Dy-Circling, v = 0.011", "fig3", "dy-circling", 0.011, _FIG3),
        # Figure 3b with the goal at 0.011 m of arc per step (arc.toml: speed_unit = "arc"), as on Dy-Reaching
        FigureSpec("3b-arc", "Figure 3b read as a speed: Dy-Circling, 0.011 m of arc per step", "arc", "dy-circling",
                   0.011, _ARC),
        FigureSpec("3c", "Figure 3c: Dy-Pushing, v = 0.011", "fig3", "dy-pushing", 0.011, _FIG3),
        # Figure 3c's baselines and DHER at three times the companion's 50 epochs (long.toml): do they catch up?
        FigureSpec("long", "Dy-Pushing, v = 0.011, 150 epochs: do the baselines catch up?", "long",
                   "dy-pushing", 0.011, ("plain", "her", "dher"), marks=((50, "the companion's 50 epochs"),)),
        # Figure 3c's DDPG+HER and DHER (the same runs) beside TD3 and SAC with both buffers (learners.toml)
        FigureSpec("learners", "Does DHER still matter with TD3 and SAC? Dy-Pushing, v = 0.011", "learners",
                   "dy-pushing", 0.011, ("her", "dher"), line_by=("algo", ("ddpg", "td3", "sac"))),
        FigureSpec("4", "Figure 4: Dy-Reaching, low velocity v = 0.001", "velocity", "dy-reaching", 0.001,
                   ("plain", "her", "herplus", "dher"), caption=_HERPLUS_ADDED),
        FigureSpec("5", "Figure 5: Dy-Reaching, high velocity v = 0.016", "velocity", "dy-reaching", 0.016,
                   ("plain", "her", "herplus", "dher"), caption=_HERPLUS_ADDED),
        # Dy-Snake: 10 test episodes per point, so a point moves in steps of 0.1: drawn smoothed over 5 points
        FigureSpec("6", "Figure 6: Dy-Snake", "snake", "dy-snake", None, _FIG3, x="episodes", algo_label="dqn",
                   smooth=5, line_by=_TD_LOSS),
        FigureSpec("7", "Figure 7: Dy-Snake, HER+ knows how the food moves", "herplus", "dy-snake", None,
                   ("plain", "herplus", "dher"), x="episodes", algo_label="dqn", smooth=5, line_by=_TD_LOSS),
        FigureSpec("velocity", "Velocity sweep: Dy-Reaching, final success and AUC against the goal's speed",
                   "velocity", "dy-reaching", None, ("plain", "her", "herplus", "dher"),
                   velocities=(0.001, 0.011, 0.016), caption=_HERPLUS_ADDED),
        FigureSpec("goalview", "Goal-view hypothesis: final success, baselines live and as published",
                   "goalview", None, 0.011, ("plain", "her", "dense", "dense2", "dher"), tasks=("dy-reaching", "dy-circling",
                                                                            "dy-pushing")),
        FigureSpec("goalview-arc", "Goal-view hypothesis, Figure 3b read as a speed: final success, baselines live "
                   "and as published", "arc", None, 0.011, _ARC, tasks=("dy-circling",)),
        FigureSpec("overview", "Overview: final test success per method, task and velocity", "full",
                   caption="Its grid, `full`, is this project's cross product of every task, method and velocity: "
                   "the paper's own grid is Figures 3 to 7."),
    )
}


def get_figure(figure_id: str) -> FigureSpec:
    if figure_id not in FIGURES:
        raise ValueError(f"unknown figure {figure_id!r}; choose one of {', '.join(FIGURES)}")
    return FIGURES[figure_id]


def check_format(fmt: str) -> str:
    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}")
    return fmt


def legend_name(method: str, algo: str) -> str:
    return METHODS[method].legend(algo)


def figure_grid(name: str):
    """The grid a figure's runs come from (None when its file is gone or broken: nothing is expected)."""
    from ..experiment.grid import Grid, load_grid

    if isinstance(name, Grid):
        return name
    try:
        return load_grid(name)
    except ValueError:
        return None


def expected_seeds(grid, smoke: bool = False) -> dict[tuple[str, str, float, str | None], set[int]]:
    """(task, method, velocity, variant) -> the seeds ``grid`` asks for (any schedule: cells, not run ids),
    ``smoke``: those of its ``--smoke`` form; nothing for no grid."""
    from ..experiment.grid import expand_cells

    if grid is None:
        return {}
    try:
        runs, _ = expand_cells(grid, smoke=smoke, resolve=False)
    except ValueError:  # a grid that names what no longer exists: nothing is expected
        return {}
    cells: dict[tuple[str, str, float, str | None], set[int]] = {}
    for cell, config in runs:
        cells.setdefault((config.task, config.method, float(config.velocity), cell.variant), set()).add(config.seed)
    return cells


def _expected_for(cells: dict, task: str, velocity: float, method: str, variant: str | None = None) -> set[int]:
    for (t, m, v, var), seeds in cells.items():
        if t == task and m == method and same_velocity(v, velocity) and var == variant:
            return seeds
    return set()


def grid_request(grid, task: str) -> dict | None:
    """The overrides and schedule a grid's own cells of ``task`` carry (what ``select`` prefers): Figure 3c's
    50-epoch runs and long.toml's 150-epoch runs of the same cells each go to their own figure."""
    if grid is None:
        return None
    applies = get_task(task).grid_env_kwargs
    # the algorithm is a field of the request like the schedule's: TD3's runs of a cell are not DDPG's
    return {"hyperparameters": dict(grid.hyperparameters),
            "env_kwargs": stored_env_kwargs(task, grid.env_kwargs) if applies else {},
            "schedule": {**dict(grid.schedule), "algo": grid.algo_for(task)}}


def figure_cells(spec: FigureSpec, grid) -> list[tuple[str, object]]:
    """(method, variant or None) for every curve of a figure: each method, then its grid's variants of it."""
    return [(m, v) for m in spec.methods for v in (None, *(grid.variants_of(m) if grid is not None else ()))]


def cell_reading(method: str, variant, grid) -> str:
    """Which of a method's cells a curve is, as its legend says it ("" where the grid runs the method once)."""
    return variant.label if variant is not None else grid.reading(method, None) if grid is not None else ""


def cell_legend(method: str, algo: str, variant, grid) -> str:
    """A curve's legend name: the method's, and which variant where its grid runs the method in several."""
    name = legend_name(method, algo)
    reading = cell_reading(method, variant, grid)
    return f"{name} ({reading})" if reading else name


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
        text += f"; {band_label(n)}"
        others = {k: band_label(k) for k in sorted({len(m.run_ids) for m in drawn}, reverse=True)}
        others = [f"n={k}: {v.removeprefix('band: ')}" for k, v in others.items() if v != band_label(n)]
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


def _footnote(parts: list[str], width: int = 120, limit: int = 4) -> str:
    import textwrap

    lines = [line for part in parts if part for line in textwrap.wrap(part, width)]
    if len(lines) > limit:
        lines = lines[: limit - 1] + ["... (the full list: `dherbench plot` output and REPORT.md)"]
    return "\n".join(lines)


def _x_label(data: FigureData) -> str:
    if data.spec.x == "episodes":
        return "training episodes"
    frame = data.selection.frame if data.selection is not None else None
    if frame is not None and not frame.empty and frame["episodes_per_epoch"].notna().any():
        return f"epoch ({int(frame['episodes_per_epoch'].dropna().iloc[0])} training episodes each)"
    return "epoch"


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def band(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(mean, low, high, seeds) per point: a 95% bootstrap CI where >= 3 seeds, their range at 2, no band at 1."""
    mean, low, high, count = stats.mean_band(matrix)
    two = count == 2
    if two.any():
        with np.errstate(all="ignore"):
            low[two] = np.nanmin(matrix[:, two], axis=0)
            high[two] = np.nanmax(matrix[:, two], axis=0)
    low[count < 2] = np.nan
    high[count < 2] = np.nan
    return mean, low, high, count


def band_label(n: int) -> str:
    """What the band around a curve of ``n`` seeds is."""
    if n >= MIN_SEEDS_FOR_CI:
        return "band: 95% bootstrap CI"
    if n == 2:
        return "band: range of the 2 seeds"
    return "no band"


def _save(fig, path: Path) -> None:
    """Atomically (a full disk leaves the old figure, never half a new one)."""
    from ..experiment import store

    fmt = path.suffix.lstrip(".")
    # no creation date in the file: the same runs draw the same bytes
    metadata = {"pdf": {"CreationDate": None}, "svg": {"Date": None}}.get(fmt)
    store.atomic_write(path, lambda tmp: fig.savefig(tmp, format=fmt, metadata=metadata))


def smoothed(matrix: np.ndarray, window: int) -> np.ndarray:
    """Each run's curve as the mean of its last ``window`` points (fewer at the start; NaN stays NaN)."""
    if window <= 1 or matrix.size == 0:
        return matrix
    frame = pd.DataFrame(np.asarray(matrix, dtype=float).T)
    out = frame.rolling(window, min_periods=1).mean().to_numpy().T.copy()
    out[np.isnan(matrix)] = np.nan
    return out


def check_smooth(window) -> int:
    """The number of points a curve is averaged over (1: no smoothing)."""
    return check_integer("smooth", window)


def _smoothing_note(data: FigureData, window: int) -> str:
    if window <= 1:
        return ""
    unit = "training episodes" if data.spec.x == "episodes" else "epochs"
    methods = [m for m in data.methods if len(m.x) > 1]
    span = f" ({window * (methods[0].x[1] - methods[0].x[0]):g} {unit})" if methods else ""
    return f"curves smoothed: each point is the mean of the last {window} evaluations{span} of each run"


def _style(m: MethodData, spec: FigureSpec) -> tuple:
    """(linestyle, marker, marker face) of a curve: the method's own, or its variant's (hollow markers); in a
    ``line_by`` figure a variant that sets only that setting is drawn as its method (its panel tells it)."""
    linestyle, marker = METHOD_STYLES.get(m.method, ("-", "o"))
    if m.variant is None or m.variant_index < 0:
        return linestyle, marker, None
    return VARIANT_LINESTYLES[m.variant_index % len(VARIANT_LINESTYLES)], marker, "white"


def curve_panels(data: FigureData) -> list[tuple[str, list[MethodData]]]:
    """(title, its curves) per panel: one untitled panel, or (``line_by``) one per value of the setting that
    has cells, titled as the grid's legends name it ("Huber loss", "squared loss"; else "td_loss=squared")."""
    if data.spec.line_by is None:
        return [("", list(data.methods))]
    name, values = data.spec.line_by
    by_value: dict = {v: [] for v in values}
    for m in data.methods:
        by_value.setdefault(m.settings.get(name, values[0]), []).append(m)
    grid = figure_grid(data.spec.grid)
    titles = {values[0]: grid.base_label} if grid is not None and grid.base_label else {}
    for v in grid.variants if grid is not None else ():
        if set(v.hyperparameters) == {name} and not v.env_kwargs:  # a variant that sets only the panels' setting
            titles.setdefault(v.hyperparameters[name], v.label)
        if v.algo and name == "algo":  # a learner's panel (``learners_data``)
            titles.setdefault(v.algo, v.label)
    return [(titles.get(v, f"{name}={v}"), cells) for v, cells in by_value.items() if cells]


def panel_legend(m: MethodData, algo: str, panel: str) -> str:
    """A curve's legend name in a panel, less the panel's own reading ("DHER (Algorithm 1 assembly)" under
    "squared loss", not "DHER (Algorithm 1 assembly, squared loss)")."""
    if not panel:
        return m.legend
    reading = "" if m.reading == panel else m.reading.removesuffix(f", {panel}")
    name = legend_name(m.method, m.algo or algo)
    return f"{name} ({reading})" if reading else name


def plot_curves(data: FigureData, path: Path, smooth: int | None = None) -> None:
    window = check_smooth(data.spec.smooth if smooth is None else smooth)
    plt = _figure()
    panels = curve_panels(data)
    # many curves on one axes (Figure 3's nine): the legend goes beside the axes, not over the curves
    outside = len(panels) == 1 and len(data.methods) > LEGEND_INSIDE_MAX
    width = 5.6 * len(panels) if len(panels) > 1 else 9.5 if outside else 6.4
    fig, axes = plt.subplots(1, len(panels), figsize=(width, 5.2 if len(panels) > 1 else 4.6), dpi=100,
                             sharey=True, squeeze=False)
    axes = list(axes[0])
    title = state_title(data.spec.title, data)
    if len(panels) > 1:
        fig.suptitle(title, fontsize=11)
    for ax, (panel, cells) in zip(axes, panels):
        ax.set_title(panel or title, fontsize=10 if panel else 11)
        _draw_curves(ax, data, cells, window, panel if len(panels) > 1 else "")
    axes[0].set_ylabel("test success rate")
    note = _footnote([data.spec.caption, _smoothing_note(data, window), data.summary()] + data.notes)
    lines = note.count("\n") + 1 if note else 0
    if note:
        fig.text(0.01, 0.01, note, fontsize=6.5, color="0.3", va="bottom", ha="left")
    if len(panels) > 1:
        # one legend under the panels: a method's colour and style are the same in each
        entries = {}
        for ax in axes:
            entries.update({label: handle for handle, label in zip(*ax.get_legend_handles_labels())
                            if label not in entries})
        ncol = min(len(entries), 3) or 1
        foot = 0.015 + 0.022 * lines
        if entries:
            fig.legend(list(entries.values()), list(entries), loc="lower center", bbox_to_anchor=(0.5, foot),
                       ncol=ncol, fontsize=8, frameon=False)
        rows = -(-len(entries) // ncol)
        fig.subplots_adjust(left=0.06, right=0.98, top=0.87, bottom=foot + 0.04 * rows + 0.1, wspace=0.05)
    else:
        if not data.empty and outside:
            axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, framealpha=0.85,
                           borderaxespad=0.0)
        elif not data.empty:
            axes[0].legend(loc="best", fontsize=8, framealpha=0.85)
        # outside: the legend's 0.36 of 9.5 inches holds Figure 3's longest label (a dense baseline as published)
        fig.subplots_adjust(left=0.075 if outside else 0.11, right=0.64 if outside else 0.97, top=0.92,
                            bottom=0.12 + 0.03 * lines)
    try:
        _save(fig, path)
    finally:
        plt.close(fig)


def _draw_curves(ax, data: FigureData, cells: list[MethodData], window: int, panel: str) -> None:
    """One axes' curves: each cell's mean over seeds with its band, in its method's colour and style."""
    ax.set_xlabel(_x_label(data))
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    if data.empty:
        ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", va="center", fontsize=22, color="0.45")
        ax.set_xticks([])
    drawn = [m for m in cells if m.run_ids]
    if not drawn and not data.empty:  # a panel whose cells have no runs yet, beside panels that have some
        ax.text(0.5, 0.5, "no runs yet", transform=ax.transAxes, ha="center", va="center", fontsize=16, color="0.45")
        ax.set_xlim(0, max(float(m.x[-1]) for m in data.methods if len(m.x)) + 1)  # the drawn panels' span
    for k, m in enumerate(drawn):
        mean, low, high, _ = band(smoothed(m.matrix, window))
        seeds = data.seeds_label(m)  # the caption gives the common count and the band
        # in a legend shared by the panels, a count of one panel's curve says which panel
        seeds = f"{seeds}, {panel}" if seeds and panel else seeds
        label = panel_legend(m, data.spec.algo_label, panel) + (f" ({seeds})" if seeds else "")
        color = METHOD_COLORS.get(m.method)
        linestyle, marker, face = _style(m, data.spec)
        # markers at staggered points (each method its own offset), so curves on top of each other all show
        step = max(len(drawn), len(m.x) // MARKERS_PER_CURVE) if len(m.x) >= len(drawn) else 1
        ax.plot(m.x, mean, color=color, label=label, lw=1.8, linestyle=linestyle, marker=marker, markersize=5,
                markerfacecolor=face or color, markevery=(k % step, step), zorder=3 + k)
        if np.isfinite(low).any():
            ax.fill_between(m.x, low, high, color=color, alpha=0.2, lw=0)
    for x, label in data.spec.marks:  # drawn over the whole planned length, so the mark sits where it belongs
        planned = data.selection.runs["epochs_planned"].max() if data.selection is not None and not data.empty else x
        ax.set_xlim(0, max(float(planned), float(x)) * 1.02)
        ax.axvline(x, color="0.35", lw=1.0, linestyle=(0, (4, 3)), zorder=2)
        ax.annotate(label, (x, 0.5), xytext=(-3, 0), textcoords="offset points", fontsize=7, color="0.3",
                    va="center", ha="right", rotation=90)
    if data.spec.x == "epochs" or data.empty:
        from matplotlib.ticker import MaxNLocator

        ax.xaxis.set_major_locator(MaxNLocator(integer=True))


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


def run_final_scores(curves_: list[np.ndarray]) -> np.ndarray:
    return np.array([stats.final_score(c[~np.isnan(c)], FINAL_FRACTION) for c in curves_])


def overview_data(frame: pd.DataFrame, grid: str = "full") -> OverviewData:
    grid_spec = figure_grid(grid)
    cells = expected_seeds(grid_spec)
    methods = list(METHODS)
    columns = sorted({(t, v) for (t, _, v, _) in cells}, key=lambda c: (list(_task_order()).index(c[0]), c[1]))
    if not frame.empty:
        for task, velocity in frame[["task", "velocity"]].drop_duplicates().itertuples(index=False):
            if task in _task_order() and not any(t == task and same_velocity(v, velocity) for t, v in columns):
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


def _task_order():
    from ..environments import TASKS

    return TASKS


def plot_overview(data: OverviewData, path: Path) -> None:
    plt = _figure()
    n_rows, n_cols = len(data.methods), max(len(data.columns), 1)
    fig, ax = plt.subplots(figsize=(max(6.4, 1.0 * n_cols + 2.4), 4.8), dpi=100)
    title = state_title(FIGURES["overview"].title, data)
    ax.set_title(title, fontsize=10)
    shown = np.ma.masked_invalid(data.values) if data.values.size else np.ma.masked_all((n_rows, n_cols))
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.88")
    image = ax.imshow(shown, cmap=cmap, vmin=0.0, vmax=1.0, aspect="auto")
    fig.colorbar(image, ax=ax, fraction=0.04, pad=0.02, label="final test success")
    for i in range(n_rows):
        for j in range(len(data.columns)):
            value = data.values[i, j]
            text = "-" if math.isnan(value) else f"{value:.2f}"
            text += f"\nn={data.counts[i, j]}/{data.expected[i, j]}" if data.expected[i, j] else \
                f"\nn={data.counts[i, j]}"
            if data.running[i, j]:
                text += f"\n+{data.running[i, j]} running"
            dark = not math.isnan(value) and value < 0.6
            ax.text(j, i, text, ha="center", va="center", fontsize=6.5, color="white" if dark else "0.15")
    ax.set_yticks(range(n_rows))
    ax.set_yticklabels([_row_label(m) for m in data.methods], fontsize=8)
    ax.set_xticks(range(len(data.columns)))
    ax.set_xticklabels([f"{get_task(t).paper_name}\nv={v:g}" for t, v in data.columns], fontsize=7)
    if data.empty:
        ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", va="center", fontsize=22, color="0.35")
    footer = (f"final success: mean over the last {FINAL_FRACTION:.0%} of epochs of complete runs; n = complete / "
              "expected seeds; grey: no complete run. DDPG on the robotic tasks, DQN on Dy-Snake. "
              + FIGURES["overview"].caption.replace("`", ""))
    fig.text(0.01, 0.01, footer, fontsize=6.5, color="0.3", va="bottom", ha="left", wrap=True)
    fig.subplots_adjust(left=0.2, right=0.95, top=0.92, bottom=0.16)
    try:
        _save(fig, path)
    finally:
        plt.close(fig)


def _row_label(method: str) -> str:
    a, b = legend_name(method, "ddpg"), legend_name(method, "dqn")
    return a if a == b else f"{a} / {b}"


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


def mean_interval(values: np.ndarray) -> tuple[float, float, float] | None:
    """(mean, low, high) of per-run scores: a 95% bootstrap CI from MIN_SEEDS_FOR_CI seeds on, the seeds' range
    below; None: no run."""
    if len(values) == 0:
        return None
    if len(values) >= MIN_SEEDS_FOR_CI:
        estimate = stats.mean(values)
        return estimate.value, estimate.low, estimate.high
    return float(np.mean(values)), float(values.min()), float(values.max())


def plot_final(data: FinalData, path: Path) -> None:
    """Per task a group of cells: each complete run's final success (dots) and their mean with its interval."""
    plt = _figure()
    fig, ax = plt.subplots(figsize=(9.0, 4.8), dpi=100)
    title = state_title(data.spec.title, data)
    fig.suptitle(title, fontsize=10, x=0.01, ha="left")
    ax.set_ylabel("final test success")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3, axis="y")
    tasks = list(data.tasks)
    labelled: set[str] = set()
    n_cells = max((len(d.methods) for d in data.tasks.values()), default=1)
    width = 0.8 / n_cells
    for j, task in enumerate(tasks):
        for k, m in enumerate(data.tasks[task].methods):
            x = j - 0.4 + width * (k + 0.5)
            scores = final_scores(m)
            color = METHOD_COLORS.get(m.method)
            _, marker, face = _style(m, data.spec)
            label = None if m.legend in labelled else m.legend
            labelled.add(m.legend)
            if len(scores) == 0:  # in the legend all the same, so that a partial figure names every cell
                ax.plot([x], [0.0], marker="x", color=color, markersize=4, linestyle="none", label=label)
                continue
            center, low, high = mean_interval(scores)
            ax.errorbar([x], [center], yerr=[[center - low], [high - center]], color=color, marker=marker,
                        markerfacecolor=face or color, markersize=7, capsize=3, lw=1.5, label=label, zorder=3)
            ax.scatter(np.full(len(scores), x) + 0.02, scores, s=8, color=color, alpha=0.5, zorder=2)
    ax.set_xticks(range(len(tasks)))
    ax.set_xticklabels([get_task(t).paper_name for t in tasks])
    if not data.empty:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, framealpha=0.85)
    footer = (f"final success: mean over the last {FINAL_FRACTION:.0%} of epochs of each complete run (dots); bars: "
              f"mean with a 95% bootstrap CI from {MIN_SEEDS_FOR_CI} seeds on, the seeds' range below; x: no complete "
              "run")
    missing = data.missing_lines()
    note = _footnote([footer] + ([f"missing: {'; '.join(missing)}"] if missing else []), width=150)
    fig.text(0.01, 0.01, note, fontsize=6.5, color="0.3", va="bottom", ha="left")
    fig.subplots_adjust(left=0.07, right=0.68, top=0.92, bottom=0.1 + 0.03 * (note.count("\n") + 1))
    try:
        _save(fig, path)
    finally:
        plt.close(fig)

"""The figures' registry: which figures there are, what kind each is, and the grid cells and seeds it expects.

A figure (``FigureSpec``) says its kind: "curves", a task at one velocity with a list of methods (test success
against epochs, or episodes on Dy-Snake); "final", final success of some cells on several tasks; "sweep", final
success and AUC of a task's cells against the goal's speed (``sweep_figure``); "overview", final success for every
task, velocity and method. The grid a figure comes from (``FigureSpec.grid``) says which cells and seeds it should
have: a method's variants in its grid (``[variants.NAME]``) are cells of their own, named in the legend.

This module is plain data and imports neither the runs nor matplotlib, so reading figure ids stays light (the
command line's help lists them); ``figure_data`` assembles a figure's runs, ``drawing`` draws it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

from ..baselines.methods import METHODS
from ..environments import get_task
from ..experiment.config import stored_env_kwargs

FigureKind = Literal["curves", "final", "sweep", "overview"]
FIGURE_KINDS: tuple[str, ...] = get_args(FigureKind)


@dataclass(frozen=True)
class FigureSpec:
    id: str
    title: str
    grid: str | object  # the sweeps/*.toml the figure's runs come from (or a Grid: a sweep built on the fly)
    kind: FigureKind = field(kw_only=True)  # what the figure shows, so how its data is assembled and drawn
    task: str | None = None  # None: every task ("overview") or those of ``tasks`` ("final")
    velocity: float | None = None  # None: the task's default
    methods: tuple[str, ...] = ()
    x: str = "epochs"  # or "episodes" (Dy-Snake)
    algo_label: str = "ddpg"  # legend names: METHODS[m].legend(algo_label)
    smooth: int = 1  # default smoothing window, in points (1: none)
    tasks: tuple[str, ...] = ()  # a final-success figure's tasks (each at ``velocity``)
    # (hyperparameter, its values): one panel per value, in this order, each holding the cells at that value
    # (the first is the default, for cells that do not set it); ("algo", ...): one per learner (``learners_data``)
    line_by: tuple[str, tuple[str, ...]] | None = None
    velocities: tuple[float, ...] = ()  # a sweep figure's: results of ``task`` against these
    marks: tuple[tuple[float, str], ...] = ()  # (x, label): vertical lines a curve figure draws (a budget's end)
    caption: str = ""  # said under the figure and in its report section (what in it is not the paper's)

    def __post_init__(self) -> None:
        if self.kind not in FIGURE_KINDS:
            raise ValueError(f"figure {self.id}: unknown kind {self.kind!r}; choose one of {', '.join(FIGURE_KINDS)}")


_FIG3 = ("plain", "her", "dense", "dense2", "dher")
_ARC = ("plain", "her", "dher")  # Figure 3b read as a speed: the paper's sparse baselines beside DHER
_TD_LOSS = ("td_loss", ("huber", "squared"))  # Dy-Snake's DQN in both readings (snake.toml, herplus.toml)
_HERPLUS_ADDED = ("HER+ here is this project's addition: the paper runs HER+ on Dy-Snake only (Figure 7); on "
                  "Dy-Reaching it runs the goal's known straight-line law backwards.")
FIGURES: dict[str, FigureSpec] = {
    f.id: f
    for f in (
        FigureSpec("3a", "Figure 3a: Dy-Reaching, v = 0.011", "fig3", "dy-reaching", 0.011, _FIG3, kind="curves"),
        FigureSpec("3b", "Figure 3b: Dy-Circling, v = 0.011", "fig3", "dy-circling", 0.011, _FIG3, kind="curves"),
        # Figure 3b with the goal at 0.011 m of arc per step (arc.toml: speed_unit = "arc"), as on Dy-Reaching
        FigureSpec("3b-arc", "Figure 3b read as a speed: Dy-Circling, 0.011 m of arc per step", "arc", "dy-circling",
                   0.011, _ARC, kind="curves"),
        FigureSpec("3c", "Figure 3c: Dy-Pushing, v = 0.011", "fig3", "dy-pushing", 0.011, _FIG3, kind="curves"),
        # Figure 3c's baselines and DHER at three times the companion's 50 epochs (long.toml): do they catch up?
        FigureSpec("long", "Dy-Pushing, v = 0.011, 150 epochs: do the baselines catch up?", "long",
                   "dy-pushing", 0.011, ("plain", "her", "dher"), kind="curves",
                   marks=((50, "the companion's 50 epochs"),)),
        # Figure 3c's DDPG+HER and DHER (the same runs) beside TD3 and SAC with both buffers (learners.toml)
        FigureSpec("learners", "Does DHER still matter with TD3 and SAC? Dy-Pushing, v = 0.011", "learners",
                   "dy-pushing", 0.011, ("her", "dher"), kind="curves", line_by=("algo", ("ddpg", "td3", "sac"))),
        FigureSpec("4", "Figure 4: Dy-Reaching, low velocity v = 0.001", "velocity", "dy-reaching", 0.001,
                   ("plain", "her", "herplus", "dher"), kind="curves", caption=_HERPLUS_ADDED),
        FigureSpec("5", "Figure 5: Dy-Reaching, high velocity v = 0.016", "velocity", "dy-reaching", 0.016,
                   ("plain", "her", "herplus", "dher"), kind="curves", caption=_HERPLUS_ADDED),
        # Dy-Snake: 10 test episodes per point, so a point moves in steps of 0.1: drawn smoothed over 5 points
        FigureSpec("6", "Figure 6: Dy-Snake", "snake", "dy-snake", None, _FIG3, kind="curves", x="episodes",
                   algo_label="dqn", smooth=5, line_by=_TD_LOSS),
        FigureSpec("7", "Figure 7: Dy-Snake, HER+ knows how the food moves", "herplus", "dy-snake", None,
                   ("plain", "herplus", "dher"), kind="curves", x="episodes", algo_label="dqn", smooth=5,
                   line_by=_TD_LOSS),
        FigureSpec("velocity", "Velocity sweep: Dy-Reaching, final success and AUC against the goal's speed",
                   "velocity", "dy-reaching", None, ("plain", "her", "herplus", "dher"), kind="sweep",
                   velocities=(0.001, 0.011, 0.016), caption=_HERPLUS_ADDED),
        FigureSpec("goalview", "Goal-view hypothesis: final success, baselines live and as published",
                   "goalview", None, 0.011, ("plain", "her", "dense", "dense2", "dher"), kind="final",
                   tasks=("dy-reaching", "dy-circling", "dy-pushing")),
        FigureSpec("goalview-arc", "Goal-view hypothesis, Figure 3b read as a speed: final success, baselines live "
                   "and as published", "arc", None, 0.011, _ARC, kind="final", tasks=("dy-circling",)),
        FigureSpec("overview", "Overview: final test success per method, task and velocity", "full",
                   kind="overview",
                   caption="Its grid, `full`, is this project's cross product of every task, method and velocity: "
                   "the paper's own grid is Figures 3 to 7."),
    )
}


def get_figure(figure_id: str) -> FigureSpec:
    if figure_id not in FIGURES:
        raise ValueError(f"unknown figure {figure_id!r}; choose one of {', '.join(FIGURES)}")
    return FIGURES[figure_id]


def legend_name(method: str, algo: str) -> str:
    return METHODS[method].legend(algo)


def row_label(method: str) -> str:
    """A method's name over every task, as the overview's rows give it: "DDPG+HER / DQN+HER"."""
    a, b = legend_name(method, "ddpg"), legend_name(method, "dqn")
    return a if a == b else f"{a} / {b}"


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

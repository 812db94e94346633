"""Experiment grids: TOML files in ``dherbench/sweeps/`` expanded into RunConfigs.

A grid names tasks, methods, velocities and a seed count; expansion crosses
them, drops the cells a task cannot run (with the reason), and de-duplicates
by run_id, so a run that two grids share is computed once.

A grid's ``[variants.NAME]`` tables name cells whose settings differ from the
rest: some of its methods run again with overrides of their own (Figure 3's
baselines under ``goal_view = "initial"``, "as published"), or with another
learning algorithm (``algo = "td3"``: learners.toml). A variant is a
cell like any other: same tasks, velocities and seeds, its own runs, drawn as
a curve of its own.

Runs come out seed-major: seed 0 of every cell, then seed 1, and so on;
within a seed, cells in the grid's order (each method followed by its
variants, or with ``cell_order = "variants_last"`` every method's own cell
first, then each variant's) and tasks inside each cell. Whatever has finished when a grid is
stopped is then a figure of every task, with the grid's first-listed cells
first. Methods named in ``run_last`` come after every seed of the others (long.toml's
DDPG, wanted only once DDPG+HER and DHER are in).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field, replace
from importlib.resources import files
from pathlib import Path

from ..baselines.methods import get_algo, get_method
from ..checks import check_integer, is_integer, is_number
from ..environments import get_task
from ..environments.rewards import check_positive
from .config import RunConfig, stored_env_kwargs

# the paper's grids ship as package data, so an installed dherbench finds them from any directory
SWEEPS_DIR = files("dherbench") / "sweeps"
_KEYS = {"description", "figures", "tasks", "methods", "velocities", "seeds", "schedule", "hyperparameters",
         "env_kwargs", "algo", "variants", "base_label", "cell_order", "run_last"}
# within a seed: each method followed by its variants, or every method's own cell before any variant's
CELL_ORDERS = ("by_method", "variants_last")
_SCHEDULE_KEYS = {"epochs", "episodes_per_epoch", "test_episodes"}
_VARIANT_KEYS = {"label", "description", "methods", "hyperparameters", "env_kwargs", "algo"}


@dataclass(frozen=True)
class Variant:
    """Cells of some methods run again with settings of their own (a grid's ``[variants.NAME]``)."""

    name: str
    label: str  # how a legend names it, e.g. "as published"
    methods: tuple[str, ...]
    hyperparameters: dict = field(default_factory=dict)
    env_kwargs: dict = field(default_factory=dict)
    description: str = ""
    # another learner (learners.toml's TD3 and SAC): its cells train with this algorithm; None: the grid's
    algo: str | None = None

    @property
    def settings(self) -> dict:
        """What tells its runs apart: {"hyperparameters": {...}, "env_kwargs": {...}}."""
        return {"hyperparameters": dict(self.hyperparameters), "env_kwargs": dict(self.env_kwargs)}


@dataclass(frozen=True)
class Cell:
    """One curve of a grid: a task, a method, a velocity, and the variant it runs under (None: the grid's own)."""

    task: str
    method: str
    velocity: float | None
    variant: str | None = None


@dataclass(frozen=True)
class Grid:
    name: str
    tasks: tuple[str, ...]
    methods: tuple[str, ...]
    velocities: tuple[float, ...] = ()  # empty: each task's default
    seeds: int = 5
    schedule: dict = field(default_factory=dict)
    hyperparameters: dict = field(default_factory=dict)
    env_kwargs: dict = field(default_factory=dict)
    algo: str | None = None
    description: str = ""
    figures: tuple[str, ...] = ()
    variants: tuple[Variant, ...] = ()
    base_label: str = ""  # how a legend names the cells without a variant where a method has variants
    cell_order: str = "by_method"  # one of CELL_ORDERS: the order of a seed's cells (module docstring)
    run_last: tuple[str, ...] = ()  # methods whose runs follow every run of the others (all seeds)
    source: str = ""  # the file it was read from (for error messages); "" when built on the fly

    def variants_of(self, method: str) -> tuple[Variant, ...]:
        return tuple(v for v in self.variants if method in v.methods)

    @property
    def learners(self) -> tuple[Variant, ...]:
        """The variants that train with another algorithm (``algo``): learners.toml's TD3 and SAC."""
        return tuple(v for v in self.variants if v.algo)

    def algo_for(self, task: str) -> str:
        """The algorithm the grid's own cells of ``task`` train with: its ``algo``, else the task's default, which
        also stands in where the grid's cannot act in the task (a DDPG grid's Dy-Snake cells train DQN)."""
        default = get_task(task).default_algo
        algo = get_algo(self.algo or default)
        return algo.name if algo.discrete == get_algo(default).discrete else get_algo(default).name

    def of_learner(self, learner: Variant | None) -> Grid:
        """One learner's cells as a grid of their own (the same runs): the grid's own algorithm with the variants
        that keep it (None), or a variant of ``learners`` with its settings on top of the grid's. Runs of two
        algorithms are two experiments, so analysis selects each learner's runs apart."""
        if learner is None:
            return replace(self, variants=tuple(v for v in self.variants if not v.algo))
        acts = get_algo(learner.algo).discrete  # the tasks it can act in: _expand skips the others
        tasks = tuple(t for t in self.tasks if get_algo(get_task(t).default_algo).discrete == acts)
        return replace(self, name=f"{self.name}-{learner.name}", tasks=tasks, methods=learner.methods,
                       algo=learner.algo,
                       hyperparameters={**self.hyperparameters, **learner.hyperparameters},
                       env_kwargs={**self.env_kwargs, **learner.env_kwargs}, variants=(), base_label="", source="")

    def reading(self, method: str, variant: str | None) -> str:
        """Which of a method's cells this is, as a legend says it: the variant's label, the grid's
        ``base_label`` for its own cell where the method also runs in variants, else ""."""
        if variant is not None:
            return next(v.label for v in self.variants if v.name == variant)
        return self.base_label if self.variants_of(method) else ""

    def shared_overrides(self, task: str) -> tuple[dict, dict]:
        """(hyperparameters, env_kwargs) that every cell of ``task`` runs with on top of its variant's own: the
        grid's, its task parameters only where they apply to the task, as its runs store them (defaults dropped)."""
        applies = get_task(task).grid_env_kwargs
        return dict(self.hyperparameters), stored_env_kwargs(task, self.env_kwargs) if applies else {}


def available_grids() -> list[str]:
    """The names of the shipped grids (``dherbench/sweeps/*.toml``)."""
    if not SWEEPS_DIR.is_dir():
        return []
    return sorted(p.name.removesuffix(".toml") for p in SWEEPS_DIR.iterdir() if p.name.endswith(".toml"))


def load_grid(name_or_path: str | Path) -> Grid:
    """A grid by name (one shipped in dherbench/sweeps/) or by path; one-line errors name the file, the key
    and the choices."""
    path = Path(name_or_path)
    if not path.suffix and len(path.parts) == 1:  # a bare name: a grid of sweeps/
        path = SWEEPS_DIR / f"{name_or_path}.toml"
    if path.is_dir():
        raise ValueError(f"grid {path} is a directory; give a grid name ({', '.join(available_grids())}) "
                         "or the path of a .toml file")
    if not path.is_file():
        names = available_grids()
        choices = f"choose one of {', '.join(names)} or give" if names else "no grids are installed; give"
        raise ValueError(f"unknown grid {str(name_or_path)!r}; {choices} a path to a .toml file")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"grid {path} is not valid TOML: {error}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"grid {path}: cannot read it ({getattr(error, 'strerror', None) or error})") from None
    unknown = set(data) - _KEYS
    if unknown:
        raise ValueError(f"grid {path}: unknown keys {sorted(unknown)}; valid keys: {', '.join(sorted(_KEYS))}")
    _check_types(path, data)
    bad_schedule = set(data.get("schedule", {})) - _SCHEDULE_KEYS
    if bad_schedule:
        raise ValueError(f"grid {path}: unknown schedule keys {sorted(bad_schedule)}; "
                         f"valid: {', '.join(sorted(_SCHEDULE_KEYS))}")
    try:
        methods = tuple(get_method(m).name for m in data["methods"])
        grid = Grid(
            name=Path(name_or_path).stem,
            tasks=tuple(get_task(t).name for t in data["tasks"]),
            methods=methods,
            velocities=tuple(check_positive("velocity", v) for v in data.get("velocities", ())),
            seeds=data.get("seeds", 5),
            schedule=dict(data.get("schedule", {})),
            hyperparameters=dict(data.get("hyperparameters", {})),
            env_kwargs=dict(data.get("env_kwargs", {})),
            algo=get_algo(data["algo"]).name if "algo" in data else None,
            description=data.get("description", ""),
            figures=tuple(data.get("figures", ())),
            variants=tuple(_variant(name, table, methods) for name, table in data.get("variants", {}).items()),
            base_label=data.get("base_label", ""),
            cell_order=data.get("cell_order", "by_method"),
            run_last=_run_last(data.get("run_last", []), methods),
            source=str(path),
        )
    except ValueError as error:
        raise ValueError(f"grid {path}: {error}") from None
    return grid


def _variant(name: str, table: dict, methods: tuple[str, ...]) -> Variant:
    """One ``[variants.NAME]`` table, checked key by key; its methods must be the grid's."""
    where = f"variants.{name}"
    if not isinstance(table, dict):
        raise ValueError(f"'{where}' must be a table with {', '.join(sorted(_VARIANT_KEYS))}, got {table!r}")
    unknown = set(table) - _VARIANT_KEYS
    if unknown:
        raise ValueError(f"unknown keys {sorted(unknown)} in '{where}'; valid keys: {', '.join(sorted(_VARIANT_KEYS))}")
    for key in ("label", "description"):
        if not isinstance(table.get(key, ""), str):
            raise ValueError(f"'{where}.{key}' must be a string, got {table[key]!r}")
    names = table.get("methods")
    if not _is_list_of(lambda v: isinstance(v, str))(names) or not names:
        raise ValueError(f"'{where}.methods' must be a non-empty list of the grid's methods "
                         f"({', '.join(methods)}), got {names!r}")
    variant_methods = tuple(get_method(m).name for m in names)
    foreign = [m for m in variant_methods if m not in methods]
    if foreign:
        raise ValueError(f"'{where}.methods' names {', '.join(foreign)}, not among the grid's methods "
                         f"({', '.join(methods)})")
    settings = {}
    for key in ("hyperparameters", "env_kwargs"):
        value = table.get(key, {})
        if not isinstance(value, dict):
            raise ValueError(f"'{where}.{key}' must be a table of NAME = VALUE, got {value!r}")
        settings[key] = dict(value)
    algo = table.get("algo")
    if algo is not None and not isinstance(algo, str):
        raise ValueError(f"'{where}.algo' must be an algorithm name, e.g. \"td3\", got {algo!r}")
    if not any(settings.values()) and algo is None:
        raise ValueError(f"'{where}' sets nothing: give it hyperparameters, env_kwargs or an algo of its own")
    return Variant(name, table.get("label") or name, variant_methods, settings["hyperparameters"],
                   settings["env_kwargs"], table.get("description", ""), get_algo(algo).name if algo else None)


def _is_list_of(check):
    return lambda value: isinstance(value, list) and all(check(v) for v in value)


# key -> (test of the TOML value, what is allowed, for the error message)
_TYPES = {
    "description": (lambda v: isinstance(v, str), "a string"),
    "figures": (_is_list_of(lambda v: isinstance(v, str)), 'a list of figure ids, e.g. ["3a", "3b"]'),
    "tasks": (_is_list_of(lambda v: isinstance(v, str)), 'a non-empty list of task names, e.g. ["dy-reaching"]'),
    "methods": (_is_list_of(lambda v: isinstance(v, str)), 'a non-empty list of method names, e.g. ["her", "dher"]'),
    "velocities": (_is_list_of(is_number), "a list of numbers > 0, e.g. [0.011]"),
    "seeds": (is_integer, "an integer >= 1 (the number of seeds per cell, 0 .. seeds-1)"),
    "schedule": (lambda v: isinstance(v, dict), "a table with epochs, episodes_per_epoch, test_episodes"),
    "hyperparameters": (lambda v: isinstance(v, dict), "a table of NAME = VALUE overrides"),
    "env_kwargs": (lambda v: isinstance(v, dict), "a table of task parameters NAME = VALUE"),
    "algo": (lambda v: isinstance(v, str), "an algorithm name, e.g. \"ddpg\""),
    "variants": (lambda v: isinstance(v, dict), "a table of [variants.NAME] tables"),
    "base_label": (lambda v: isinstance(v, str), "a string"),
    "cell_order": (lambda v: v in CELL_ORDERS, f"one of {', '.join(repr(o) for o in CELL_ORDERS)}"),
    "run_last": (_is_list_of(lambda v: isinstance(v, str)), 'a list of method names, e.g. ["plain"]'),
}


def _check_types(path: Path, data: dict) -> None:
    """Each key's TOML type, before anything is built from it (no silent coercion, no traceback)."""
    for key, value in data.items():
        check, allowed = _TYPES[key]
        if not check(value) or (key in ("tasks", "methods") and not value):
            raise ValueError(f"grid {path}: '{key}' must be {allowed}, got {value!r}")
    for key, value in data.get("schedule", {}).items():
        if key in _SCHEDULE_KEYS and not is_integer(value):
            raise ValueError(f"grid {path}: 'schedule.{key}' must be an integer >= 1, got {value!r}")
    for key in ("tasks", "methods"):
        if key not in data:
            raise ValueError(f"grid {path}: '{key}' must list at least one entry")


# factor -> the shipped grid whose cells a one-factor sweep of it runs by default (the paper's)
SWEEPS = {"velocity": "velocity"}


def sweep_grid(factor: str, task: str | None = None, values: str | None = None, methods: str | None = None,
               seeds: int | None = None) -> Grid:
    """A one-factor sweep: the factor's shipped grid (``SWEEPS``: its schedule and variants, the baselines as
    published among them), with the task, the values (comma-separated) and the methods (comma-separated; a
    variant keeps those of its methods still swept) it is given instead of the grid's."""
    if factor not in SWEEPS:
        raise ValueError(f"unknown factor {factor!r}; choose one of {', '.join(SWEEPS)}")
    base = load_grid(SWEEPS[factor])
    parsed = base.velocities
    if values is not None:
        try:
            parsed = tuple(float(v) for v in values.split(","))
        except ValueError:
            raise ValueError(f"values must be comma-separated numbers, got {values!r}") from None
    names = base.methods if methods is None else tuple(get_method(m.strip()).name for m in methods.split(","))
    variants = tuple(replace(v, methods=kept) for v in base.variants
                     if (kept := tuple(m for m in v.methods if m in names)))
    return replace(base, name=f"sweep-{factor}", tasks=(get_task(task).name,) if task else base.tasks,
                   methods=names, velocities=tuple(check_positive("velocity", v) for v in parsed),
                   seeds=base.seeds if seeds is None else seeds, variants=variants, source="")


def expand(grid: Grid, seeds: int | None = None, epochs: int | None = None, smoke: bool = False,
           resolve: bool = True) -> tuple[list[RunConfig], list[str]]:
    """(runs, skipped cells with reasons). Runs are resolved, unique by run_id, seed-major (module docstring).

    ``resolve=False`` gives the runs as requested (velocity filled in, nothing else): the
    grid's cells without importing the training stack, for analysis.
    """
    cells, skipped = expand_cells(grid, seeds, epochs, smoke, resolve)
    return [config for _, config in cells], skipped


def expand_cells(grid: Grid, seeds: int | None = None, epochs: int | None = None, smoke: bool = False,
                 resolve: bool = True) -> tuple[list[tuple[Cell, RunConfig]], list[str]]:
    """``expand``, with the cell each run belongs to."""
    n_seeds = (1 if smoke else grid.seeds) if seeds is None else seeds
    n_seeds = check_integer("seeds", n_seeds)
    epochs = None if epochs is None else check_integer("epochs", epochs)
    try:
        return _expand(grid, n_seeds, epochs, smoke, resolve)
    except ValueError as error:
        if grid.source:
            raise ValueError(f"grid {grid.source}: {error}") from None
        raise


def _cell_settings(grid: Grid) -> list[tuple[str, Variant | None]]:
    """(method, variant) in the grid's order: each method, then its variants; or, ``variants_last``, every
    method's own cell, then each variant's cells (the variant's table order, the grid's method order)."""
    if grid.cell_order == "variants_last":
        return [(m, None) for m in grid.methods] + [(m, v) for v in grid.variants for m in grid.methods
                                                     if m in v.methods]
    return [(method, variant) for method in grid.methods for variant in (None, *grid.variants_of(method))]


def _expand(grid: Grid, n_seeds: int, epochs: int | None, smoke: bool, resolve: bool
            ) -> tuple[list[tuple[Cell, RunConfig]], list[str]]:
    templates: list[tuple[Cell, dict]] = []  # every cell with the RunConfig fields of its runs but the seed
    skipped: list[str] = []
    for task_name in grid.tasks:
        task = get_task(task_name)
        algo = get_algo(grid.algo_for(task.name))  # e.g. a DDPG grid's Dy-Snake cells: DQN
        velocities: tuple = (None,)
        if task.velocity_applies and grid.velocities:
            limit = task.velocity_limit(dict(grid.env_kwargs) if task.grid_env_kwargs else {})
            velocities = tuple(v for v in grid.velocities if limit is None or v <= limit)
            skipped += [f"{task.name} at velocity {v}: its goal path leaves the workspace "
                        f"(valid up to {limit:.4f})" for v in grid.velocities if v not in velocities]
        for method, variant in _cell_settings(grid):
            cell_algo = get_algo(variant.algo) if variant is not None and variant.algo else algo
            if cell_algo.discrete != get_algo(task.default_algo).discrete:  # a variant's learner: said, not swapped
                skipped.append(f"{task.name}, {method} with {cell_algo.name} (variant {variant.name}): "
                               f"{cell_algo.name} needs {'discrete' if cell_algo.discrete else 'continuous'} actions")
                continue
            schedule = dict(grid.schedule)
            if smoke:
                schedule.update({k: v for k, v in cell_algo.smoke.items() if k in _SCHEDULE_KEYS})
            if epochs is not None:
                schedule["epochs"] = epochs
            hyper = {**grid.hyperparameters, **(variant.hyperparameters if variant else {})}
            if smoke:
                hyper.update(cell_algo.smoke.get("hyperparameters", {}))
            # the grid's shared task parameters where they apply; a variant's own always (it names them)
            env_kwargs = {**(grid.env_kwargs if task.grid_env_kwargs else {}),
                          **(variant.env_kwargs if variant else {})}
            for velocity in velocities:
                velocity = task.parameters()["velocity"] if velocity is None else velocity
                cell = Cell(task.name, method, velocity, variant.name if variant else None)
                templates.append((cell, dict(task=task.name, method=method, algo=cell_algo.name,
                                             velocity=velocity, hyperparameters=tuple(sorted(hyper.items())),
                                             env_kwargs=tuple(sorted(env_kwargs.items())), **schedule)))
    # seed-major, then the grid's cell order, tasks inside a cell: an early stop leaves a figure of every task
    order = {settings: k for k, settings in enumerate((m, v.name if v else None) for m, v in _cell_settings(grid))}
    templates.sort(key=lambda t: order[(t[0].method, t[0].variant)])  # stable: task order kept inside a cell
    runs: dict = {}
    for seed in range(int(n_seeds)):
        for cell, fields in templates:
            config = RunConfig(seed=seed, **fields)
            if resolve:
                config = config.resolved()
            runs.setdefault(config.run_id if resolve else config, (cell, config))
    # stable: run_last's methods after every other run, each part still seed-major
    return sorted(runs.values(), key=lambda run: run[0].method in grid.run_last), skipped


def _run_last(names: list[str], methods: tuple[str, ...]) -> tuple[str, ...]:
    """``run_last``'s methods, each one the grid runs."""
    names = tuple(get_method(m).name for m in names)
    stray = [m for m in names if m not in methods]
    if stray:
        raise ValueError(f"'run_last' names {', '.join(stray)}, which 'methods' does not list; "
                         f"choose from {', '.join(methods)}")
    return names

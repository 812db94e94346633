"""Experiment grids: TOML files in ``sweeps/`` expanded into RunConfigs.

A grid names tasks, methods, velocities and a seed count; expansion crosses
them, drops the cells a task cannot run (with the reason), and de-duplicates
by run_id, so a run that two grids share is computed once.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..baselines.methods import get_algo, get_method
from ..environments import get_task
from ..environments.rewards import check_positive
from .config import RunConfig

SWEEPS_DIR = Path(__file__).resolve().parents[2] / "sweeps"
_KEYS = {"description", "figures", "tasks", "methods", "velocities", "seeds", "schedule", "hyperparameters",
         "env_kwargs", "algo"}
_SCHEDULE_KEYS = {"epochs", "episodes_per_epoch", "test_episodes"}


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


def available_grids() -> list[str]:
    return sorted(p.stem for p in SWEEPS_DIR.glob("*.toml"))


def load_grid(name_or_path: str | Path) -> Grid:
    """A grid by name (a file in sweeps/) or by path; one-line errors name the choices."""
    path = Path(name_or_path)
    if not path.suffix:
        path = SWEEPS_DIR / f"{name_or_path}.toml"
    if not path.exists():
        raise ValueError(f"unknown grid {str(name_or_path)!r}; choose one of {', '.join(available_grids())} "
                         "or give a path to a .toml file")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"grid {path} is not valid TOML: {error}") from None
    unknown = set(data) - _KEYS
    if unknown:
        raise ValueError(f"grid {path}: unknown keys {sorted(unknown)}; valid keys: {', '.join(sorted(_KEYS))}")
    bad_schedule = set(data.get("schedule", {})) - _SCHEDULE_KEYS
    if bad_schedule:
        raise ValueError(f"grid {path}: unknown schedule keys {sorted(bad_schedule)}; "
                         f"valid: {', '.join(sorted(_SCHEDULE_KEYS))}")
    for key in ("tasks", "methods"):
        if not data.get(key):
            raise ValueError(f"grid {path}: '{key}' must list at least one entry")
    grid = Grid(
        name=path.stem,
        tasks=tuple(get_task(t).name for t in data["tasks"]),
        methods=tuple(get_method(m).name for m in data["methods"]),
        velocities=tuple(check_positive("velocity", v) for v in data.get("velocities", ())),
        seeds=int(data.get("seeds", 5)),
        schedule=dict(data.get("schedule", {})),
        hyperparameters=dict(data.get("hyperparameters", {})),
        env_kwargs=dict(data.get("env_kwargs", {})),
        algo=data.get("algo"),
        description=data.get("description", ""),
        figures=tuple(data.get("figures", ())),
    )
    return grid


# factor -> the paper's defaults for a one-factor sweep (task, values, methods)
SWEEPS = {"velocity": ("dy-reaching", (0.001, 0.011, 0.016), ("plain", "her", "herplus", "dher"))}


def sweep_grid(factor: str, task: str | None = None, values: str | None = None, methods: str | None = None,
               seeds: int = 5) -> Grid:
    """A one-factor grid built on the fly; ``values`` and ``methods`` are comma-separated."""
    if factor not in SWEEPS:
        raise ValueError(f"unknown factor {factor!r}; choose one of {', '.join(SWEEPS)}")
    default_task, default_values, default_methods = SWEEPS[factor]
    parsed = default_values
    if values is not None:
        try:
            parsed = tuple(float(v) for v in values.split(","))
        except ValueError:
            raise ValueError(f"values must be comma-separated numbers, got {values!r}") from None
    names = default_methods if methods is None else tuple(m.strip() for m in methods.split(","))
    return Grid(
        name=f"sweep-{factor}",
        tasks=(get_task(task or default_task).name,),
        methods=tuple(get_method(m).name for m in names),
        velocities=tuple(check_positive("velocity", v) for v in parsed),
        seeds=seeds,
    )


def expand(grid: Grid, seeds: int | None = None, epochs: int | None = None, smoke: bool = False,
           resolve: bool = True) -> tuple[list[RunConfig], list[str]]:
    """(runs, skipped cells with reasons). Runs are resolved, unique by run_id, in grid order.

    ``resolve=False`` gives the runs as requested (velocity filled in, nothing else): the
    grid's cells without importing the training stack, for analysis.
    """
    n_seeds = (1 if smoke else grid.seeds) if seeds is None else seeds
    if isinstance(n_seeds, bool) or int(n_seeds) != n_seeds or n_seeds < 1:
        raise ValueError(f"seeds must be an integer >= 1, got {n_seeds!r}")
    runs: dict[str, RunConfig] = {}
    skipped: list[str] = []
    for task_name in grid.tasks:
        task = get_task(task_name)
        algo = get_algo(grid.algo or task.default_algo)
        if algo.discrete != get_algo(task.default_algo).discrete:  # e.g. a DDPG grid with Dy-Snake in it
            algo = get_algo(task.default_algo)
        velocities: tuple = (None,)
        if task.velocity_applies and grid.velocities:
            limit = task.velocity_limit(dict(grid.env_kwargs) if task.grid_env_kwargs else {})
            velocities = tuple(v for v in grid.velocities if limit is None or v <= limit)
            skipped += [f"{task.name} at velocity {v}: its goal path leaves the workspace "
                        f"(valid up to {limit:.4f})" for v in grid.velocities if v not in velocities]
        schedule = dict(grid.schedule)
        hyper = dict(grid.hyperparameters)
        if smoke:
            schedule.update({k: v for k, v in algo.smoke.items() if k in _SCHEDULE_KEYS})
            hyper.update(algo.smoke.get("hyperparameters", {}))
        if epochs is not None:
            schedule["epochs"] = epochs
        for method in grid.methods:
            for velocity in velocities:
                for seed in range(int(n_seeds)):
                    config = RunConfig(
                        task=task.name, method=method, seed=seed, algo=algo.name,
                        velocity=task.parameters()["velocity"] if velocity is None else velocity,
                        hyperparameters=tuple(sorted(hyper.items())),
                        env_kwargs=tuple(sorted(grid.env_kwargs.items())) if task.grid_env_kwargs else (),
                        **schedule,
                    )
                    if resolve:
                        config = config.resolved()
                    runs.setdefault(config.run_id if resolve else config, config)
    return list(runs.values()), skipped

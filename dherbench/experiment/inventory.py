"""Where every run stands, as ``status`` reports it: a grid's runs, or every run stored under a results folder.

``stored_status`` lists what is stored, each run with the overrides it was
made with (its variant); ``grid_status`` a grid's runs, each with the grid's
variant it belongs to. Both return a ``Status`` of ``StatusRow`` values, which
the command line prints as a table or as JSON. A folder whose config.json is
missing, empty, not JSON, of the wrong shape, or describing another run is
named with its reason and skipped; the other runs are read as usual. Nothing
is written (``status`` works on read-only storage).
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from ..baselines.methods import METHODS
from ..environments import TASKS
from ..textout import cpu_hours
from . import store
from .config import RunConfig, StoredRun, config_hash
from .plan import plan
from .runner import RunState

STATUS_COLUMNS = ("run_id", "task", "method", "variant", "velocity", "seed", "state", "epochs", "CPU time")


@dataclass(frozen=True)
class StatusRow:
    """One run as ``status`` lists it: the run, where it stands, and what tells it apart from the runs that share
    its task, method, velocity and seed."""

    run: RunConfig | StoredRun
    state: RunState
    variant: str | None = None  # the grid's [variants.NAME] the run belongs to; None: its method's own cell
    reading: str = ""  # which of its method's cells, as the figures' legends say it ("": the method has one)
    settings: str = ""  # the overrides it was made with (no grid), or those its grid gives every cell of its task

    @property
    def shown(self) -> str:
        """The variant column: the grid's variant, then the settings (goal_view=initial, speed_unit=arc)."""
        return ", ".join(part for part in (self.variant, self.settings) if part)

    def cells(self, with_variant: bool) -> tuple[str, ...]:
        """The row's table cells (``STATUS_COLUMNS``, the variant only ``with_variant``)."""
        run, s = self.run, self.state
        return (s.run_id, run.task, run.method, *((self.shown,) if with_variant else ()), f"{run.velocity:g}",
                str(run.seed), s.state, f"{s.epochs_done}/{s.epochs}", f"{s.cpu_s / 60:.1f} min")

    def json(self) -> dict:
        run, s = self.run, self.state
        return {"run_id": s.run_id, "task": run.task, "method": run.method, "variant": self.variant,
                "reading": self.reading, "settings": self.settings, "algo": run.algo, "velocity": run.velocity,
                "seed": run.seed, "state": s.state, "epochs_done": s.epochs_done, "epochs": s.epochs,
                "cpu_s": s.cpu_s, "detail": s.detail}


@dataclass(frozen=True)
class Status:
    """A grid's runs or a results folder's, where each stands, and the CPU time spent and left."""

    name: str  # the grid's ("fig3 (smoke)") or, without a grid, the results folder's
    results: Path
    rows: tuple[StatusRow, ...]
    counts: Counter
    cpu_s_left: float
    unreadable: tuple[str, ...] = ()  # "folder: reason" for each run folder that could not be read
    grid: str | None = None  # the grid's name, as ``name``; None: every stored run

    @property
    def cpu_s_spent(self) -> float:
        return sum(row.state.cpu_s for row in self.rows)

    @property
    def has_variants(self) -> bool:
        """Whether any run has a variant (a grid's [variants.NAME] or any override): the column is then shown."""
        return any(row.shown for row in self.rows)

    def columns(self) -> tuple[str, ...]:
        return tuple(c for c in STATUS_COLUMNS if c != "variant" or self.has_variants)

    def notes(self) -> list[str]:
        """What follows the table: each run's detail (a failure's error), then each unreadable folder."""
        return ([f"{row.state.run_id} {row.state.state}: {row.state.detail}" for row in self.rows if row.state.detail]
                + [f"unreadable {line}" for line in self.unreadable])

    def tally(self) -> str:
        """The last line: runs per state, then the CPU time spent and left."""
        tally = [f"{n} {k}" for k, n in sorted(self.counts.items())]
        tally += [f"{len(self.unreadable)} unreadable"] if self.unreadable else []
        return ((", ".join(tally) or "no runs") +
                f"; {cpu_hours(self.cpu_s_spent)} spent, about {cpu_hours(self.cpu_s_left)} left")

    def json(self) -> dict:
        return {"results": str(self.results), "grid": self.grid, "runs": [row.json() for row in self.rows],
                "unreadable": list(self.unreadable), "counts": dict(sorted(self.counts.items())),
                "cpu_s_spent": self.cpu_s_spent, "cpu_s_left": self.cpu_s_left}


def stored_status(out: str | Path) -> Status:
    """Every run stored under ``out``, by task, method, velocity, variant and seed (``listing_order``)."""
    runs, problems = stored_runs(out)
    # a run's variant: the overrides it was made with (goal_view=initial, td_loss=squared, speed_unit=arc)
    settings = {r.run_id: settings_text(dict(r.hyperparameters), dict(r.env_kwargs)) for r in runs}
    runs.sort(key=lambda r: listing_order(r, settings[r.run_id]))
    states, counts, left = plan(runs, out)
    rows = tuple(StatusRow(run, state, settings=settings[run.run_id]) for run, state in zip(runs, states))
    return Status(str(out), Path(out), rows, counts, left, tuple(problems))


def grid_status(grid, cells, out: str | Path, name: str) -> Status:
    """A grid's runs (``cells``: its (cell, run) pairs, in launch order) as they stand under ``out``: each with
    the grid's variant it belongs to and what the grid sets for every cell of its task (arc.toml's
    speed_unit=arc), so that it reads apart from another grid's run of the same task, method and seed."""
    runs = [run for _, run in cells]
    shared = {task: settings_text(*grid.shared_overrides(task)) for task in grid.tasks}
    states, counts, left = plan(runs, out)
    rows = tuple(StatusRow(run, state, cell.variant, grid.reading(cell.method, cell.variant), shared[run.task])
                 for (cell, run), state in zip(cells, states))
    return Status(name, Path(out), rows, counts, left, grid=name)


def stored_runs(out: str | Path) -> tuple[list[StoredRun], list[str]]:
    """(every readable run folder as its config.json describes it, "folder: reason" for each unreadable one).

    Nothing is resolved: the id is checked against the stored effective configuration, so
    listing needs neither torch nor the run's classes.
    """
    runs = Path(out) / store.RUNS
    configs, problems = [], []
    try:
        folders = sorted(p for p in runs.iterdir() if p.is_dir()) if runs.is_dir() else []
    except OSError as error:
        return [], [f"{runs}: cannot list ({error.strerror or error})"]
    for folder in folders:
        path = folder / store.CONFIG
        if not path.exists():
            continue  # a run whose first write has not happened yet
        try:
            configs.append(_read_config(folder, path))
        except Exception as error:  # foreign data: name it and go on
            problems.append(f"{folder}: {_reason(error)}")
    return configs, problems


def settings_text(hyperparameters: dict, env_kwargs: dict) -> str:
    """Overrides compactly, hyperparameters then task parameters, e.g. "goal_view=initial, speed_unit=arc" ("":
    none): how ``status`` tells apart runs that share task, method, velocity and seed."""
    return ", ".join(f"{k}={_value_text(v)}" for part in (hyperparameters, env_kwargs) for k, v in sorted(part.items()))


def _value_text(value) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value_text(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_value_text(v)}" for k, v in value.items()) + "}"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def listing_order(run: RunConfig | StoredRun, variant: str) -> tuple:
    """A stored run's place in ``status``: by task and method (the registries' order, unknown names last),
    velocity, variant (the method's own cell first) and seed; the id breaks ties."""
    def rank(names, name):
        return (list(names).index(name), "") if name in names else (len(names), name)

    return (rank(TASKS, run.task), rank(METHODS, run.method), float(run.velocity), variant, run.seed, run.run_id)


def _read_config(folder: Path, path: Path) -> StoredRun:
    text = path.read_text()
    if not text.strip():
        raise ValueError("config.json is empty")
    data = json.loads(text)
    if not isinstance(data, dict):
        raise ValueError(f"config.json holds a {type(data).__name__}, not an object")
    effective = data.get("effective")
    if not isinstance(effective, dict):
        raise ValueError("config.json has no effective configuration (stored under the old id rule: "
                         "`dherbench migrate` re-keys it)")
    if config_hash(effective) != folder.name:
        raise ValueError(f"config.json's effective configuration hashes to {config_hash(effective)}, "
                         f"not {folder.name}")
    return StoredRun.from_stored(data, folder.name)


def _reason(error: Exception) -> str:
    if isinstance(error, json.JSONDecodeError):
        return f"config.json is not valid JSON ({error.msg}, line {error.lineno})"
    if isinstance(error, OSError):
        return f"config.json unreadable ({error.strerror or error})"
    if isinstance(error, TypeError):
        return f"config.json has unexpected fields ({error})"
    return str(error) if isinstance(error, ValueError) else f"config.json unreadable ({type(error).__name__}: {error})"

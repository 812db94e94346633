"""Every run stored under a results folder, read so that no bad folder stops the rest.

``status`` without a grid lists what is stored, each run with the overrides it
was made with (its variant). A folder whose config.json is
missing, empty, not JSON, of the wrong shape, or describing another run is
named with its reason and skipped; the other runs are read as usual. Nothing
is written (``status`` works on read-only storage).
"""

from __future__ import annotations

import json
from pathlib import Path

from ..baselines.methods import METHODS
from ..environments import TASKS
from . import store
from .config import RunConfig, StoredRun, config_hash
from .runner import RunState, run_state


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


def safe_state(config: RunConfig | StoredRun, out: str | Path) -> RunState:
    """``run_state`` of a resolved or stored run, with any unreadable file in the folder reported as
    "corrupt" instead of raised."""
    try:
        return run_state(config, out)
    except Exception as error:
        return RunState(config.run_id, "corrupt", 0, config.epochs, 0.0,
                        f"unreadable run folder ({type(error).__name__}: {error})")

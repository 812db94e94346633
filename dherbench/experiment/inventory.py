"""Every run stored under a results folder, read so that no bad folder stops the rest.

``status`` without a grid lists what is stored. A folder whose config.json is
missing, empty, not JSON, of the wrong shape, or describing another run is
named with its reason and skipped; the other runs are read as usual. Nothing
is written (``status`` works on read-only storage).
"""

from __future__ import annotations

import json
from pathlib import Path

from .config import RunConfig
from .runner import RunState, run_state


def stored_runs(out: str | Path) -> tuple[list[RunConfig], list[str]]:
    """(the resolved config of every readable run folder, "folder: reason" for each unreadable one)."""
    runs = Path(out) / "runs"
    configs, problems = [], []
    try:
        folders = sorted(p for p in runs.iterdir() if p.is_dir()) if runs.is_dir() else []
    except OSError as error:
        return [], [f"{runs}: cannot list ({error.strerror or error})"]
    for folder in folders:
        path = folder / "config.json"
        if not path.exists():
            continue  # a run whose first write has not happened yet
        try:
            configs.append(_read_config(folder, path))
        except Exception as error:  # foreign data: name it and go on
            problems.append(f"{folder}: {_reason(error)}")
    return configs, problems


def _read_config(folder: Path, path: Path) -> RunConfig:
    text = path.read_text()
    if not text.strip():
        raise ValueError("config.json is empty")
    data = json.loads(text)
    if not isinstance(data, dict):
        raise ValueError(f"config.json holds a {type(data).__name__}, not an object")
    fields = {k: v for k, v in data.items() if k != "run_id"}
    for key in ("hyperparameters", "env_kwargs"):
        if not isinstance(fields.get(key, {}), dict):
            raise ValueError(f"config.json: {key} is not an object")
    config = RunConfig.from_dict(fields).resolved()
    if config.run_id != folder.name:
        raise ValueError(f"config.json describes run {config.run_id}, not {folder.name}")
    return config


def _reason(error: Exception) -> str:
    if isinstance(error, json.JSONDecodeError):
        return f"config.json is not valid JSON ({error.msg}, line {error.lineno})"
    if isinstance(error, OSError):
        return f"config.json unreadable ({error.strerror or error})"
    if isinstance(error, TypeError):
        return f"config.json has unexpected fields ({error})"
    return str(error) if isinstance(error, ValueError) else f"config.json unreadable ({type(error).__name__}: {error})"


def safe_state(config: RunConfig, out: str | Path) -> RunState:
    """``run_state``, with any unreadable file in the folder reported as "corrupt" instead of raised."""
    try:
        return run_state(config, out)
    except Exception as error:
        config = config.resolved()
        return RunState(config.run_id, "corrupt", 0, config.epochs, 0.0,
                        f"unreadable run folder ({type(error).__name__}: {error})")

"""Running one stored run safely, and reading where each run stands.

``run_one`` is what every launcher executes (a process pool, a Ray task, a
Slurm job): it takes the run's lock, skips a finished run, resumes a partial
one, and records a failure with its traceback instead of raising, so a grid
goes on past a broken run. Two processes on one results folder never train
the same run at once.
"""

from __future__ import annotations

import json
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

from filelock import FileLock, Timeout

from . import locks, store
from .config import RunConfig, StoredRun
from .store import CHECKPOINT, FAILED, LOCK, METRICS, POLICY_FILES


@dataclass(frozen=True)
class RunState:
    run_id: str
    state: str  # done, running, partial, failed, missing, corrupt
    epochs_done: int
    epochs: int
    cpu_s: float
    detail: str = ""
    # epochs a resume keeps: the stored ones where a checkpoint holds them, none without one (a run whose
    # checkpoint was lost, e.g. with the machine it trained on, trains again from epoch 0)
    resumable: int = 0


def _lock(folder: Path) -> FileLock:
    folder.mkdir(parents=True, exist_ok=True)
    return FileLock(str(folder / LOCK), timeout=0)


def _is_locked(folder: Path) -> bool:
    return locks.is_held(folder / LOCK)  # read-only: status works on read-only storage


def run_state(config: RunConfig | StoredRun, out: str | Path) -> RunState:
    """Where one (resolved or stored) run stands, read from its folder (never modifies it)."""
    folder = store.run_dir(out, config.run_id)
    rows, cpu, detail = 0, 0.0, ""
    metrics = folder / METRICS
    if metrics.exists():
        try:
            rows, cpu = store.metrics_summary(metrics)
        except Exception as error:  # a truncated or foreign file: report it, leave it in place
            return RunState(config.run_id, "corrupt", 0, config.epochs, 0.0,
                            f"{metrics}: unreadable ({type(error).__name__})")
    has_checkpoint = (folder / CHECKPOINT).exists()
    if rows >= config.epochs and not has_checkpoint:
        state = "done"
    elif _is_locked(folder):
        state = "running"
    elif (folder / FAILED).exists():
        state, detail = "failed", json.loads((folder / FAILED).read_text()).get("error", "")
    elif rows > 0 or has_checkpoint:
        state = "partial"
    else:
        state = "missing"
    resumable = rows if state == "done" or has_checkpoint else 0
    return RunState(config.run_id, state, rows, config.epochs, cpu, detail, resumable)


def safe_state(config: RunConfig | StoredRun, out: str | Path) -> RunState:
    """``run_state`` of a resolved or stored run, with any unreadable file in the folder reported as
    "corrupt" instead of raised."""
    try:
        return run_state(config, out)
    except Exception as error:
        return RunState(config.run_id, "corrupt", 0, config.epochs, 0.0,
                        f"unreadable run folder ({type(error).__name__}: {error})")


def run_one(config_dict: dict, out: str, force: bool = False, on_epoch=None, stop_after: int | None = None) -> dict:
    """Train one run to completion if it needs it. Returns {run_id, status, seconds, error}.

    Takes a plain dict (it crosses process, Ray and Slurm boundaries). A corrupt
    metrics file is reported and left in place unless ``force``. ``stop_after``:
    only its first N epochs, on the full run's schedule (``train.train``).
    """
    from .train import train  # imported here: a launcher process pays for torch only when it trains

    config = RunConfig.from_dict(config_dict).resolved()
    folder = store.run_dir(out, config.run_id)
    start = time.perf_counter()
    lock = _lock(folder)
    try:
        lock.acquire()
    except Timeout:
        return {"run_id": config.run_id, "status": "running elsewhere", "seconds": 0.0, "error": ""}
    try:
        state = run_state(config, out)
        if state.state == "done" and not force:
            return {"run_id": config.run_id, "status": "skipped", "seconds": 0.0, "error": ""}
        if state.state == "corrupt" and not force:
            return {"run_id": config.run_id, "status": "corrupt", "seconds": 0.0, "error": state.detail}
        if force:
            for name in (METRICS, CHECKPOINT, FAILED, *POLICY_FILES):
                (folder / name).unlink(missing_ok=True)
        (folder / FAILED).unlink(missing_ok=True)
        try:
            train(config, out=out, on_epoch=on_epoch, stop_after=stop_after)
        except Exception as error:  # recorded, not raised: the grid goes on
            store.write_json(folder / FAILED, {"run_id": config.run_id, "error": f"{type(error).__name__}: {error}",
                                               "traceback": traceback.format_exc()})
            return {"run_id": config.run_id, "status": "failed", "seconds": time.perf_counter() - start,
                    "error": f"{type(error).__name__}: {error}"}
        return {"run_id": config.run_id, "status": "done", "seconds": time.perf_counter() - start, "error": ""}
    finally:
        lock.release()

"""A grid's run ids, resolved once and recorded with how they were resolved, so `status GRID` loads no torch.

A run's id hashes its effective configuration, and resolving a request into
one reads the defaults of SB3's classes, which imports torch and SB3 (seconds
of CPU). What a request resolves to depends only on dherbench's own code and
on the libraries whose classes enter a configuration, so a record is keyed by
both: a hash of every module of the dherbench that runs, and those libraries'
installed versions. Another key (an edited module, a new SB3 release) finds no
record, and the requests are resolved with the training stack again.

Records are kept in the user's cache folder (``$XDG_CACHE_HOME/dherbench`` on
Linux); one that cannot be read or written only means resolving again.
"""

from __future__ import annotations

import hashlib
import json
import platform
from dataclasses import asdict
from functools import lru_cache
from pathlib import Path

from . import provenance, store
from .config import RunConfig, StoredRun, canonical
from .grid import Cell, Grid, expand, expand_cells

# the distributions whose classes or defaults a resolved configuration reads
LIBRARIES = ("stable-baselines3", "torch", "gymnasium", "gymnasium-robotics", "mujoco", "numpy")
KEEP_RECORDS = 20  # the most recent records kept (one per code and library version resolved with)


@lru_cache(maxsize=1)
def resolver() -> dict:
    """How requests are resolved here: the libraries' versions and a hash of dherbench's modules (``key``)."""
    package = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    libraries = {name: provenance.installed_version(name) for name in LIBRARIES}
    how = {"python": platform.python_version(), "libraries": libraries}
    digest.update(json.dumps(how, sort_keys=True).encode())
    return {"key": digest.hexdigest()[:16], **how}


def records_folder() -> Path:
    from platformdirs import user_cache_dir

    return Path(user_cache_dir("dherbench")) / "run-ids"


def expand_recorded_cells(grid: Grid, seeds: int | None = None, epochs: int | None = None, smoke: bool = False
                          ) -> tuple[list[tuple[Cell, StoredRun]], list[str]]:
    """``grid.expand_cells`` (the same runs, ids and order, the same one-line errors), each run a ``StoredRun``
    with its cell; from the record of an earlier resolution when it holds every request, else resolved now and
    recorded."""
    pairs, skipped = expand_cells(grid, seeds=seeds, epochs=epochs, smoke=smoke, resolve=False)
    requests = [request for _, request in pairs]
    how = resolver()
    path = records_folder() / f"{how['key']}.json"
    runs = _read(path)
    keys = [_request_key(r) for r in requests]
    if not all(k in runs for k in keys):
        expand(grid, seeds=seeds, epochs=epochs, smoke=smoke)  # its errors, exactly as `run` gives them
        runs.update({key: asdict(_stored(r.resolved())) for key, r in zip(keys, requests)})
        _write(path, {**how, "runs": runs})
    unique = {}
    for key, (cell, _) in zip(keys, pairs):
        run = StoredRun(**runs[key])
        unique.setdefault(run.run_id, (cell, run))  # as expand: runs unique by id, in grid order
    return list(unique.values()), skipped


def _request_key(request: RunConfig) -> str:
    return json.dumps(canonical(request.to_dict()), sort_keys=True, separators=(",", ":"))


def _stored(config: RunConfig) -> StoredRun:
    return StoredRun(run_id=config.run_id, task=config.task, method=config.method, seed=config.seed,
                     velocity=config.velocity, algo=config.algo, epochs=config.epochs,
                     episodes_per_epoch=config.episodes_per_epoch, test_episodes=config.test_episodes,
                     hyperparameters=config.hyperparameters, env_kwargs=config.env_kwargs)


def _read(path: Path) -> dict:
    """The record's runs (request key -> stored run fields); nothing if it is missing or unreadable."""
    try:
        runs = json.loads(path.read_text(encoding="utf-8"))["runs"]
        fields = set(StoredRun.__dataclass_fields__)
        return {k: v for k, v in runs.items() if isinstance(v, dict) and set(v) == fields}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return {}


def _write(path: Path, record: dict) -> None:
    """Write the record (atomically) and drop all but the newest ``KEEP_RECORDS``; a failure is only a lost cache."""
    try:
        store.atomic_write(path, lambda tmp: tmp.write_text(json.dumps(record, sort_keys=True), encoding="utf-8"))
        older = sorted(path.parent.glob("*.json"), key=lambda p: p.stat().st_mtime, reverse=True)[KEEP_RECORDS:]
        for stale in older:
            stale.unlink(missing_ok=True)
    except OSError:
        pass

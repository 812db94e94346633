"""Re-key stored runs under the current id rule (the hash of the effective configuration).

Runs stored before the rule existed were keyed by a hash of their request
alone; their config.json holds that request. A run is migrated only if its
configuration can be recovered with certainty:

- its config.json hashes, under the old rule, to the folder's name (so the
  file really describes the run that was computed), and
- the request still resolves under today's code (known task, method, options).

Today's defaults are then the ones the run was made with: this migration is
to run before any default changes (the old rule did not record them), which
is why a request that no longer resolves is refused by name, not guessed.

Per run: metrics (their run_id column), the checkpoint's rows if a partial run
has one, and config.json (request, effective configuration, provenance saying
where it came from) are rewritten in place, atomically each, then the folder
is renamed. A run killed half-way is completed by the next migration.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
from filelock import FileLock, Timeout

from . import store
from .config import RunConfig, canonical, config_hash
from .provenance import provenance

_LEGACY_FIELDS = ("task", "method", "seed", "velocity", "algo", "epochs", "episodes_per_epoch", "test_episodes",
                  "hyperparameters", "env_kwargs")


@dataclass(frozen=True)
class Migration:
    folder: Path
    old_id: str
    new_id: str | None
    action: str  # moved, current, refused, would move
    detail: str = ""

    def line(self) -> str:
        arrow = f"{self.old_id} -> {self.new_id}" if self.new_id and self.new_id != self.old_id else self.old_id
        return f"{self.folder.parent.parent}: {arrow}: {self.action}" + (f" ({self.detail})" if self.detail else "")


def legacy_run_id(config: dict) -> str:
    """The id the old rule gave: a hash of the resolved request's fields."""
    fields = {k: config.get(k) for k in _LEGACY_FIELDS}
    return hashlib.sha256(json.dumps(fields, sort_keys=True, default=str).encode()).hexdigest()[:12]


def migrate_folder(out: str | Path, dry_run: bool = False) -> list[Migration]:
    """Migrate every run under ``out``; one ``Migration`` per run folder, in id order."""
    return [migrate_run(folder, dry_run) for folder in store.run_folders(out)]


def migrate_run(folder: Path, dry_run: bool = False) -> Migration:
    name = folder.name
    try:
        config = store.read_json(folder / store.CONFIG)
    except ValueError as error:
        return Migration(folder, name, None, "refused", str(error))
    if "effective" in config:  # already keyed by the current rule (perhaps left half-moved)
        new_id = config_hash(config["effective"])
        if new_id != config.get("run_id"):
            return Migration(folder, name, new_id, "refused", "config.json's run_id is not its effective hash")
        if new_id == name:
            return Migration(folder, name, new_id, "current")
        return _move(folder, new_id, dry_run, "completed an interrupted move")
    legacy = legacy_run_id(config)
    if legacy != name or config.get("run_id", name) != name:
        return Migration(folder, name, None, "refused",
                         f"config.json hashes to {legacy} under the old rule, not to the folder's name")
    try:
        request = RunConfig.from_dict(config).resolved()
        effective = request.effective()
    except (ValueError, TypeError) as error:
        return Migration(folder, name, None, "refused", f"its configuration no longer resolves: {error}")
    new_id = config_hash(effective)
    target = folder.parent / new_id
    if target.exists() and target != folder:
        return Migration(folder, name, new_id, "refused", f"{target} exists: the same run is stored twice")
    if dry_run:
        return Migration(folder, name, new_id, "would move")
    lock = FileLock(str(folder / store.LOCK), timeout=0)
    try:
        lock.acquire()
    except Timeout:
        return Migration(folder, name, new_id, "refused", "a process is training it; migrate when it stops")
    try:
        _rekey_metrics(folder / store.METRICS, new_id)
        _rekey_checkpoint(folder / store.CHECKPOINT, new_id)
        store.write_json(folder / store.CONFIG, {
            "run_id": new_id, **request.to_dict(), "effective": canonical(effective),
            "provenance": {"migrated_from": name, "migrated_by": provenance(), "classes": request.classes(),
                           "note": "made before provenance was recorded; the code that made it is unknown"},
        })
    finally:
        lock.release()
    (folder / store.LOCK).unlink(missing_ok=True)
    return _move(folder, new_id, dry_run)


def _move(folder: Path, new_id: str, dry_run: bool, detail: str = "") -> Migration:
    target = folder.parent / new_id
    if dry_run:
        return Migration(folder, folder.name, new_id, "would move", detail)
    if target.exists():
        return Migration(folder, folder.name, new_id, "refused", f"{target} exists: the same run is stored twice")
    os.rename(folder, target)
    return Migration(target, folder.name, new_id, "moved", detail)


def _rekey_metrics(path: Path, run_id: str) -> None:
    if not path.exists():
        return
    table = pq.read_table(path)
    if "run_id" in table.column_names:
        column = pa.array([run_id] * table.num_rows, type=table.schema.field("run_id").type)
        table = table.set_column(table.column_names.index("run_id"), "run_id", column)
    store.atomic_write(path, lambda tmp: pq.write_table(table, tmp))


def _rekey_checkpoint(path: Path, run_id: str) -> None:
    if not path.exists():
        return
    state = pickle.loads(path.read_bytes())
    for row in state.get("rows", []):
        row["run_id"] = run_id
    store.atomic_write(path, lambda tmp: tmp.write_bytes(pickle.dumps(state, protocol=5)))

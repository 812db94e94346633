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

A run already keyed by the current rule whose configuration predates a setting
added since (``ADDED_SETTINGS``: e.g. 0.2.0's ``goal_start``) is translated:
the setting is added at the value that computes what the code computed before
it existed, and the run is re-keyed if today's code reproduces the result
exactly; otherwise it is left as it is and named (its own config still says what
it computed; today's code just cannot compute it again).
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

from ..environments import get_task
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
            return translate_run(folder, dry_run)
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


# Settings added to the code after runs were stored, and the value of each that computes what the code
# computed before the setting existed (each equivalence is held by a test of the change that added it:
# tests/test_companion_semantics.py, tests/test_snake_companion.py). A stored configuration without
# the setting is translated by adding that value; the run is then re-keyed only if today's code
# reproduces the translated configuration exactly (``RunConfig.reproducing``). Keys: (section, key).
FETCH = ("dy-reaching", "dy-circling", "dy-pushing")
ADDED_SETTINGS = (
    # (tasks, replay names or None for any, section, key, the value that gives the earlier computation)
    (FETCH, None, ("algorithm", "arguments"), "next_goal", "next"),  # the stored g_{t+1}, as in 0.1.0
    (FETCH, None, ("task", "parameters"), "goal_start", "ours"),  # the fitted paths of 0.1.0
    (FETCH, ("dher",), ("replay", "options"), "assembly", "algorithm1"),  # the only assembly in 0.1.0
    (FETCH, ("dher",), ("replay", "options"), "segment_length", 8),  # unused by algorithm1
    (FETCH, ("dher",), ("replay", "options"), "segments_per_batch", None),  # unused by algorithm1
    (("dy-snake",), ("plain",), ("task", "parameters"), "step_order", "food_first"),  # 0.1.0's order
    (("dy-snake",), ("plain",), ("algorithm", "arguments"), "double_q", False),  # SB3's own target
)
# A setting that replaced another: the old key's value -> the new key's value.
RENAMED_SETTINGS = (
    (FETCH, ("task", "parameters"), "freeze_on_success", "freeze", {True: "permanent", False: "off"}),
)
# The learner section (0.2.0) did not exist: runs made before it saw the live goal through VecNormalize.
EARLIER_LEARNER = {"goal_view": "live", "normalizer": "vecnormalize"}
# Changes made without a setting that restores the earlier computation: such runs cannot be re-keyed.
CHANGED_WITHOUT_A_SETTING = (
    (("dy-snake",), ("her", "herplus", "dher"), "0.2.0 changed Dy-Snake's relabelling (observation_for_goal, "
     "the done rule) with no setting that restores it"),
)

# Train-loop changes (a task's protocol, TaskSpec.protocol): a run made under an earlier protocol computed
# something today's loop does not, whatever its settings. (task, protocol) -> what that protocol changed.
PROTOCOL_CHANGES = {
    ("dy-snake", 2): "an epoch ends after its last episode's terminal step is stored and trained on "
                     "(protocol 1, before 0.3.0, dropped that step)",
}


def translate(effective: dict) -> dict:
    """A stored effective configuration in today's settings (a copy), per the tables above."""
    out = json.loads(json.dumps(effective))
    task, replay = out["task"]["name"], out["replay"]["name"]
    for tasks, replays, (section, key), name, value in ADDED_SETTINGS:
        if task in tasks and (replays is None or replay in replays):
            out[section][key].setdefault(name, value)
    for tasks, (section, key), old, new, mapping in RENAMED_SETTINGS:
        block = out[section][key]
        if task in tasks and old in block and new not in block and block[old] in mapping:
            block[new] = mapping[block.pop(old)]
    if task in FETCH and "learner" not in out:
        out["learner"] = dict(EARLIER_LEARNER)
    return out


def translate_run(folder: Path, dry_run: bool = False) -> Migration:
    """Re-key a run whose configuration predates settings today's code has, if today's code reproduces it."""
    name = folder.name
    saved = store.read_json(folder / store.CONFIG)
    try:
        RunConfig.reproducing(saved)
        return Migration(folder, name, name, "current")
    except ValueError:
        pass
    task, replay = saved["effective"]["task"]["name"], saved["effective"]["replay"]["name"]
    stored, today = saved["effective"].get("protocol"), get_task(task).protocol
    if stored != today:
        reason = PROTOCOL_CHANGES.get((task, today), "the train loop changed")
        return Migration(folder, name, None, "refused",
                         f"made under protocol {stored}, today's for {task} is {today}: {reason}")
    for tasks, replays, reason in CHANGED_WITHOUT_A_SETTING:
        if task in tasks and replay in replays:
            return Migration(folder, name, None, "refused", f"today's code cannot compute it again: {reason}")
    translated = {**saved, "effective": translate(saved["effective"])}
    new_id = config_hash(translated["effective"])
    translated["run_id"] = new_id
    try:
        request = RunConfig.reproducing(translated)
    except ValueError as error:
        return Migration(folder, name, None, "refused", str(error))
    if (folder.parent / new_id).exists():
        return Migration(folder, name, new_id, "refused",
                         f"{folder.parent / new_id} exists: the same run is stored twice")
    if dry_run:
        return Migration(folder, name, new_id, "would move", "settings added since, at their earlier values")
    _rekey_metrics(folder / store.METRICS, new_id)
    _rekey_checkpoint(folder / store.CHECKPOINT, new_id)
    provenance_ = dict(saved.get("provenance", {}))
    provenance_["translated_from"] = {"run_id": name, "effective": saved["effective"], "by": provenance()}
    store.write_json(folder / store.CONFIG, {"run_id": new_id, **request.to_dict(),
                                             "effective": translated["effective"], "provenance": provenance_})
    return _move(folder, new_id, dry_run, "settings added since, at their earlier values")

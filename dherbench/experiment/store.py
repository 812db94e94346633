"""The results store: one folder per run, its file names and its metrics schema, every file replaced atomically.

This module is the one place that knows a run folder's layout:

    <results>/runs/<run_id>/
        config.json        the request, the effective configuration (hashed into run_id) and provenance
        metrics.parquet    one row per epoch, columns as METRICS_SCHEMA (committed with config.json)
        checkpoint.pkl     exact-resume state after the last finished epoch (removed when the run ends)
        model.zip          the finished run's policy (SB3 format), normalizer.pkl its observation normaliser
        failed.json        the last failure's error and traceback
        run.lock           held while a process trains the run

A write goes to a temporary file in the same folder and is renamed over the
old one, so a run killed at any moment leaves either the old file or the new
one, never half of one.

Parquet is written and summarised with pyarrow alone: a training process
never imports pandas (33 MB of resident memory per worker, measured); reading
whole frames for analysis still returns pandas.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from . import permissions

RUNS = "runs"
CONFIG = "config.json"
METRICS = "metrics.parquet"
CHECKPOINT = "checkpoint.pkl"
MODEL = "model.zip"
NORMALIZER = "normalizer.pkl"
FAILED = "failed.json"
LOCK = "run.lock"
POLICY_FILES = (MODEL, NORMALIZER)  # what a finished run keeps besides its config and metrics

# One row per epoch. Names and types of the columns every run writes, in order; a replay buffer's
# ``epoch_metrics`` may add columns of its own (typed from their values). The DHER columns are
# here so that frames of every method share them (0 where a buffer reports none).
METRICS_SCHEMA = pa.schema([
    ("run_id", pa.string()),
    ("task", pa.string()),
    ("method", pa.string()),
    ("algo", pa.string()),
    ("velocity", pa.float64()),
    ("seed", pa.int64()),
    ("epoch", pa.int64()),
    ("episodes", pa.int64()),  # training episodes so far
    ("env_steps", pa.int64()),
    ("epoch_env_steps", pa.int64()),
    ("updates", pa.int64()),  # gradient steps so far
    ("train_success_rate", pa.float64()),  # any-step success of this epoch's training episodes
    ("test_success_rate", pa.float64()),  # any-step success of the deterministic test episodes
    ("test_final_success_rate", pa.float64()),  # last-step success
    ("test_final_distance", pa.float64()),
    ("critic_loss", pa.float64()),
    ("actor_loss", pa.float64()),
    ("q_mean", pa.float64()),
    ("dher_matches", pa.int64()),
    ("dher_matches_found", pa.int64()),
    ("dher_assembled_fraction", pa.float64()),
    ("train_s", pa.float64()),
    ("wall_s", pa.float64()),
    ("n_envs", pa.int64()),
    ("checkpoint_s", pa.float64()),
    ("cpu_s", pa.float64()),  # this process's CPU seconds for the epoch: training, test and checkpoint
])
METRIC_DEFAULTS = {"dher_matches": 0, "dher_matches_found": 0, "dher_assembled_fraction": 0.0}
TIMING_COLUMNS = ("train_s", "wall_s", "checkpoint_s", "cpu_s")  # what differs between two runs of one configuration


def run_dir(out: str | Path, run_id: str) -> Path:
    return Path(out) / RUNS / run_id


def run_folders(out: str | Path) -> list[Path]:
    """Every run folder under a results folder, sorted by id."""
    runs = Path(out) / RUNS
    return sorted(p for p in runs.iterdir() if p.is_dir()) if runs.is_dir() else []


def atomic_write(path: Path, write) -> None:
    """Call ``write(tmp_path)``, then rename the temporary file onto ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.fchmod(fd, permissions.file_mode())  # mkstemp's 0600 would survive the rename
    os.close(fd)
    try:
        write(Path(tmp))
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json(path: Path, data: dict) -> None:
    atomic_write(path, lambda tmp: tmp.write_text(json.dumps(data, indent=2, sort_keys=True, default=str) + "\n"))


def read_json(path: Path) -> dict:
    """A JSON object; ``ValueError`` naming the file if it is unreadable or not an object."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"{path}: unreadable ({type(error).__name__})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: not a JSON object")
    return data


def metrics_table(rows: list[dict]) -> pa.Table:
    """Rows as a table with ``METRICS_SCHEMA``'s columns first (missing values null, replay defaults
    filled in), then any extra columns in first-seen order."""
    columns = {}
    for f in METRICS_SCHEMA:
        default = METRIC_DEFAULTS.get(f.name)
        columns[f.name] = pa.array([row.get(f.name, default) for row in rows], type=f.type)
    extra = [k for k in dict.fromkeys(k for row in rows for k in row) if k not in columns]
    for key in extra:
        columns[key] = pa.array([row.get(key) for row in rows])
    return pa.table(columns)


def write_metrics(path: Path, rows: list[dict]) -> None:
    table = metrics_table(rows)
    atomic_write(path, lambda tmp: pq.write_table(table, tmp))


def metrics_summary(path: Path) -> tuple[int, float]:
    """(epochs stored, their CPU seconds) without pandas; raises if the file is unreadable.

    An epoch stored before ``cpu_s`` was recorded counts its ``wall_s`` instead (an upper bound).
    """
    table = pq.read_table(path)

    def column(name: str) -> list:
        return table.column(name).to_pylist() if name in table.column_names else [None] * table.num_rows

    seconds = [cpu if cpu is not None else wall for cpu, wall in zip(column("cpu_s"), column("wall_s"))]
    return table.num_rows, float(sum(v for v in seconds if v is not None))


def read_metrics(path: Path):
    """The metrics as a pandas DataFrame."""
    import pandas as pd

    return pd.read_parquet(path)

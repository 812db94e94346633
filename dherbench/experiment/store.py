"""The results store: one folder per run, every file replaced atomically.

``<out>/runs/<run_id>/`` holds ``config.json`` and ``metrics.parquet`` (one
row per epoch). A write goes to a temporary file in the same folder and is
renamed over the old one, so a run killed at any moment leaves either the
old file or the new one, never half of one.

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


def run_dir(out: str | Path, run_id: str) -> Path:
    return Path(out) / "runs" / run_id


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


def write_metrics(path: Path, rows: list[dict]) -> None:
    """One row per epoch; a key absent from some rows is null there."""
    keys = dict.fromkeys(key for row in rows for key in row)  # first-seen order
    table = pa.table({key: [row.get(key) for row in rows] for key in keys})
    atomic_write(path, lambda tmp: pq.write_table(table, tmp))


def metrics_summary(path: Path) -> tuple[int, float]:
    """(epochs stored, sum of their wall_s) without pandas; raises if the file is unreadable."""
    table = pq.read_table(path)
    wall = table.column("wall_s").to_pylist() if "wall_s" in table.column_names else []
    return table.num_rows, float(sum(v for v in wall if v is not None))


def read_metrics(path: Path):
    """The metrics as a pandas DataFrame."""
    import pandas as pd

    return pd.read_parquet(path)

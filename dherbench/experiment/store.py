"""The results store: one folder per run, every file replaced atomically.

``<out>/runs/<run_id>/`` holds ``config.json`` and ``metrics.parquet`` (one
row per epoch). A write goes to a temporary file in the same folder and is
renamed over the old one, so a run killed at any moment leaves either the
old file or the new one, never half of one.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import pandas as pd


def run_dir(out: str | Path, run_id: str) -> Path:
    return Path(out) / "runs" / run_id


def atomic_write(path: Path, write) -> None:
    """Call ``write(tmp_path)``, then rename the temporary file onto ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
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
    frame = pd.DataFrame(rows)
    atomic_write(path, lambda tmp: frame.to_parquet(tmp, index=False))


def read_metrics(path: Path) -> pd.DataFrame:
    return pd.read_parquet(path)

"""Read every stored run into one frame, and pick the runs one comparison uses.

``load`` reads ``<results>/runs/*/{config.json, metrics.parquet}`` (never
writes anything): one row per run and epoch, the metrics columns of
``experiment.train`` plus the run's planned schedule from its config. A run
whose files cannot be read is skipped and named in ``frame.attrs["skipped"]``;
a run folder without metrics yet is simply absent.

``select`` picks, for a set of cells (task, velocity, methods), the runs of
one schedule: runs that differ in epochs, episodes per epoch, test episodes,
algorithm, hyperparameters or task parameters are different experiments and
are never averaged together. The schedule that covers the most (method, seed)
cells wins (ties: the longer one), except that a smoke schedule (``--smoke``:
the algorithm's tiny one) never wins over a reference one; the others are
reported as ignored.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..environments import get_task
from ..experiment import store

REQUIRED = ("task", "method", "velocity", "seed", "epoch", "test_success_rate")
CONFIG_COLUMNS = ("run_id", "algo", "epochs_planned", "episodes_per_epoch", "test_episodes", "hyperparameters",
                  "env_kwargs", "schedule", "smoke", "epochs_done", "complete", "failed")
METRIC_COLUMNS = ("task", "method", "velocity", "seed", "epoch", "episodes", "env_steps", "test_success_rate",
                  "test_final_success_rate", "test_final_distance", "train_success_rate")


def _empty_frame() -> pd.DataFrame:
    return pd.DataFrame({c: pd.Series(dtype=object) for c in (*CONFIG_COLUMNS, *METRIC_COLUMNS)})


def _schedule_key(config: dict) -> str:
    """What must be equal for runs of different methods and seeds to be compared in one figure.

    From the effective configuration: everything but the seed, the cell's own values
    (velocity; the reward type and replay buffer, which the method decides), plus the
    replay options the run overrode. Runs stored before effective configurations were
    recorded fall back to their request.
    """
    effective = config.get("effective")
    if not isinstance(effective, dict):
        keys = ("algo", "epochs", "episodes_per_epoch", "test_episodes", "hyperparameters", "env_kwargs")
        return json.dumps({k: config.get(k) for k in keys}, sort_keys=True, default=str)
    shared = {k: v for k, v in effective.items() if k not in ("seed", "replay")}
    task = dict(shared.get("task", {}))
    task["parameters"] = {k: v for k, v in task.get("parameters", {}).items() if k not in ("velocity", "reward_type")}
    shared["task"] = task
    hyper = config.get("hyperparameters", {}) if isinstance(config.get("hyperparameters"), dict) else {}
    shared["replay_overrides"] = {k: v for k, v in hyper.items() if k.startswith("replay.")}
    # the request's own fields, for the report's schedule line (they add nothing to the comparison)
    shared.update({k: config.get(k) for k in ("algo", "epochs", "episodes_per_epoch", "test_episodes",
                                              "hyperparameters", "env_kwargs")})
    return json.dumps(shared, sort_keys=True, default=str)


def is_smoke(config: dict) -> bool:
    """A run of the algorithm's ``--smoke`` schedule (epochs may have been overridden; the rest tells)."""
    from ..baselines.methods import ALGOS

    algo = ALGOS.get(str(config.get("algo")))
    if algo is None:
        return False
    smoke = algo.smoke
    hyper = config.get("hyperparameters") or {}
    return (config.get("episodes_per_epoch") == smoke.get("episodes_per_epoch")
            and config.get("test_episodes") == smoke.get("test_episodes")
            and all(hyper.get(k) == v for k, v in smoke.get("hyperparameters", {}).items()))


def _read_run(folder: Path) -> pd.DataFrame:
    config = json.loads((folder / store.CONFIG).read_text())
    if not isinstance(config, dict):
        raise ValueError("config.json is not an object")
    metrics = pd.read_parquet(folder / store.METRICS)
    missing = [c for c in REQUIRED if c not in metrics.columns]
    if missing:
        raise ValueError(f"metrics.parquet lacks columns {missing}")
    metrics = metrics.sort_values("epoch").drop_duplicates("epoch", keep="last").reset_index(drop=True)
    epochs = config.get("epochs")
    epochs = int(epochs) if isinstance(epochs, (int, float)) and not isinstance(epochs, bool) else len(metrics)
    per_epoch = config.get("episodes_per_epoch")
    if "episodes" not in metrics.columns:
        metrics["episodes"] = (metrics["epoch"] + 1) * (per_epoch or np.nan)
    metrics["run_id"] = str(config.get("run_id", folder.name))
    metrics["algo"] = config.get("algo", metrics["algo"].iloc[0] if "algo" in metrics and len(metrics) else None)
    metrics["epochs_planned"] = epochs
    metrics["episodes_per_epoch"] = per_epoch
    metrics["test_episodes"] = config.get("test_episodes")
    metrics["hyperparameters"] = json.dumps(config.get("hyperparameters", {}), sort_keys=True, default=str)
    metrics["env_kwargs"] = json.dumps(config.get("env_kwargs", {}), sort_keys=True, default=str)
    metrics["schedule"] = _schedule_key(config)
    metrics["smoke"] = is_smoke(config)
    metrics["epochs_done"] = len(metrics)
    metrics["complete"] = len(metrics) >= epochs
    metrics["failed"] = (folder / store.FAILED).exists()
    metrics["velocity"] = metrics["velocity"].astype(float)
    metrics["seed"] = metrics["seed"].astype(int)
    metrics["epoch"] = metrics["epoch"].astype(int)
    return metrics


def load(results_dir: str | Path) -> pd.DataFrame:
    """All runs' metrics as one frame (one row per run and epoch) with their config columns.

    Extra columns: ``epochs_planned`` (config), ``epochs_done`` (rows stored),
    ``complete`` (all planned epochs stored), ``failed`` (a failed.json is
    there), ``schedule`` (a key for "same experiment"). Unreadable runs are
    listed as "path: reason" in ``frame.attrs["skipped"]``; nothing is modified.
    """
    runs = Path(results_dir) / store.RUNS
    frames, skipped = [], []
    for folder in sorted(p for p in runs.glob("*") if p.is_dir()) if runs.is_dir() else []:
        if not (folder / store.METRICS).exists():
            continue  # not started, or no epoch finished yet
        try:
            frame = _read_run(folder)
        except Exception as error:  # truncated parquet, foreign JSON, ...: report and go on
            skipped.append(f"{folder}: {type(error).__name__}: {str(error)[:200]}")
            continue
        if len(frame):
            frames.append(frame)
    frame = pd.concat(frames, ignore_index=True) if frames else _empty_frame()
    frame.attrs["skipped"] = skipped
    return frame


def default_velocity(task: str) -> float:
    return float(get_task(task).parameters()["velocity"])


def same_velocity(a, b) -> bool:
    return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)


@dataclass
class Selection:
    """The runs of one schedule for some cells, and what was left out."""

    frame: pd.DataFrame  # rows of the chosen runs
    schedule: str | None
    ignored: list[str] = field(default_factory=list)  # "N runs at schedule ..." lines

    @property
    def runs(self) -> pd.DataFrame:
        """One row per run: run_id, method, seed, epochs_done, epochs_planned, complete, failed."""
        cols = ["run_id", "task", "velocity", "method", "seed", "epochs_done", "epochs_planned", "complete", "failed"]
        if self.frame.empty:
            return pd.DataFrame(columns=cols)
        return self.frame.drop_duplicates("run_id")[cols].reset_index(drop=True)


def _describe_schedule(key: str) -> str:
    d = json.loads(key)
    text = f"{d.get('algo')}, {d.get('epochs')} epochs x {d.get('episodes_per_epoch')} episodes"
    for name in ("hyperparameters", "env_kwargs"):
        if d.get(name):
            text += f", {name} {d[name]}"
    return text


def select(frame: pd.DataFrame, task: str, velocity: float | None, methods) -> Selection:
    """The runs of ``task`` at ``velocity`` (None: the task's default) for ``methods``, one schedule only."""
    if frame.empty:
        return Selection(frame.iloc[0:0], None)
    velocity = default_velocity(task) if velocity is None else velocity
    mask = (frame["task"] == task) & frame["method"].isin(list(methods))
    mask &= frame["velocity"].map(lambda v: same_velocity(v, velocity))
    rows = frame[mask]
    if rows.empty:
        return Selection(rows, None)
    runs = rows.drop_duplicates("run_id")
    scores = []
    for key, group in runs.groupby("schedule"):
        cells = len(group.drop_duplicates(["method", "seed"]))
        planned = float(group["epochs_planned"].max()) * float(group["episodes_per_epoch"].fillna(1).max())
        reference = not bool(group["smoke"].any())
        scores.append((reference, cells, planned, key))
    scores.sort(reverse=True)
    chosen = scores[0][-1]
    ignored = [f"{int((runs['schedule'] == key).sum())} run(s) at another schedule ({_describe_schedule(key)}"
               f"{'' if reference else ', smoke'})" for reference, _, _, key in scores[1:]]
    return Selection(rows[rows["schedule"] == chosen], chosen, ignored)


def curves(selection: Selection, method: str, x: str = "epochs") -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(x values, seeds x points matrix of test success with NaN where a run has no such epoch, run_ids).

    ``x="epochs"``: epochs trained (1, 2, ...); ``x="episodes"``: training episodes so far.
    """
    rows = selection.frame[selection.frame["method"] == method]
    if rows.empty:
        return np.zeros(0), np.zeros((0, 0)), []
    run_ids = sorted(rows["run_id"].unique(), key=lambda r: (int(rows[rows["run_id"] == r]["seed"].iloc[0]), r))
    n_points = int(rows["epoch"].max()) + 1
    matrix = np.full((len(run_ids), n_points), np.nan)
    for i, run_id in enumerate(run_ids):
        run = rows[rows["run_id"] == run_id]
        matrix[i, run["epoch"].to_numpy()] = run["test_success_rate"].to_numpy(dtype=float)
    epochs = np.arange(1, n_points + 1, dtype=float)
    if x == "episodes":
        per_epoch = rows["episodes_per_epoch"].dropna()
        if len(per_epoch):
            xs = epochs * float(per_epoch.iloc[0])
        else:
            xs = rows.groupby("epoch")["episodes"].first().reindex(range(n_points)).to_numpy(dtype=float)
        return xs, matrix, run_ids
    return epochs, matrix, run_ids

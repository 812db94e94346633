"""Read every stored run into one frame, and pick the runs one comparison uses.

``load`` reads ``<results>/runs/*/{config.json, metrics.parquet}`` (never
writes anything): one row per run and epoch, the metrics columns of
``experiment.train`` plus the run's planned schedule from its config. A run
whose files cannot be read is skipped and named in ``frame.attrs["skipped"]``;
a run folder without metrics yet is simply absent.

``select`` picks, for a set of cells (task, velocity, methods and their
variants), the runs of one schedule: runs that differ in epochs, episodes per
epoch, test episodes, algorithm, hyperparameters or task parameters are
different experiments and are never averaged together. A grid's variant
(``[variants.NAME]``: some methods again with settings of their own) is a
cell of the same experiment: its runs are told apart by carrying the
variant's settings in their request, and those settings are left out of the
comparison. Given the grid's own overrides, only runs that carry exactly those
(and the variants' settings) are the grid's: a run made with other settings,
for instance under an earlier version's defaults, is reported as ignored and
never drawn in the grid's figures. Among the schedules left, the one that
covers the most (method, variant, seed) cells wins (ties: the longer one),
except that a smoke schedule (``--smoke``: the algorithm's tiny one) never
wins over a reference one; the others are reported as ignored.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..baselines.methods import split_replay
from ..checks import as_integer
from ..environments import get_task
from ..experiment import store
from ..experiment.config import hashed_form, stored_env_kwargs

REQUIRED = ("task", "method", "velocity", "seed", "epoch", "test_success_rate")
CONFIG_COLUMNS = ("run_id", "algo", "epochs_planned", "episodes_per_epoch", "test_episodes", "hyperparameters",
                  "env_kwargs", "schedule", "smoke", "epochs_done", "complete", "failed", "config")
METRIC_COLUMNS = ("task", "method", "velocity", "seed", "epoch", "episodes", "env_steps", "test_success_rate",
                  "test_final_success_rate", "test_final_distance", "train_success_rate")


def _empty_frame() -> pd.DataFrame:
    return pd.DataFrame({c: pd.Series(dtype=object) for c in (*CONFIG_COLUMNS, *METRIC_COLUMNS)})


REQUEST_KEYS = ("algo", "epochs", "episodes_per_epoch", "test_episodes", "hyperparameters", "env_kwargs")


def _schedule_key(config: dict, ignore: frozenset = frozenset()) -> str:
    """What must be equal for runs of different methods and seeds to be compared in one figure.

    From the effective configuration: everything but the seed, the cell's own values
    (velocity; the reward type and replay buffer, which the method decides), plus the
    replay options the run overrode. ``ignore`` names settings that tell a figure's
    variants apart, ("hyperparameters" or "env_kwargs", NAME): they are left out
    wherever they land. Runs stored before effective configurations were recorded fall
    back to their request.
    """
    hyper = dict(config.get("hyperparameters") or {}) if isinstance(config.get("hyperparameters"), dict) else {}
    env = dict(config.get("env_kwargs") or {}) if isinstance(config.get("env_kwargs"), dict) else {}
    ignored_hyper = {name for kind, name in ignore if kind == "hyperparameters"}
    ignored_env = {name for kind, name in ignore if kind == "env_kwargs"}
    request = {k: config.get(k) for k in REQUEST_KEYS}
    request["hyperparameters"] = {k: v for k, v in hyper.items() if k not in ignored_hyper}
    request["env_kwargs"] = {k: v for k, v in env.items() if k not in ignored_env}
    effective = config.get("effective")
    if not isinstance(effective, dict):
        return json.dumps(request, sort_keys=True, default=str)
    # settings at a default that computes what the code did before they existed count as absent
    shared = {k: v for k, v in hashed_form(effective).items() if k not in ("seed", "replay")}
    task = dict(shared.get("task", {}))
    task["parameters"] = {k: v for k, v in task.get("parameters", {}).items()
                          if k not in ("velocity", "reward_type") and k not in ignored_env}
    shared["task"] = task
    if ignored_hyper:  # where a hyperparameter lands: a learner setting or an argument of the algorithm class
        if isinstance(shared.get("learner"), dict):
            shared["learner"] = {k: v for k, v in shared["learner"].items() if k not in ignored_hyper}
        algorithm = dict(shared.get("algorithm", {}))
        if isinstance(algorithm.get("arguments"), dict):
            algorithm["arguments"] = {k: v for k, v in algorithm["arguments"].items() if k not in ignored_hyper}
        shared["algorithm"] = algorithm
    shared["replay_overrides"] = split_replay(request["hyperparameters"])[1]
    # the request's own fields, for the report's schedule line (they add nothing to the comparison)
    shared.update(request)
    return json.dumps(shared, sort_keys=True, default=str)


def variant_of(config: dict, variants) -> str | None:
    """Which of ``variants`` (the grid's, for this run's method) a stored run belongs to.

    The variant whose settings its request carries, all of them (the one with the most settings where
    several do: Dy-Snake's Algorithm 1 assembly with the squared loss carries the Algorithm 1 variant's
    too); "" (the grid's own cell) when it carries none of any variant's; None when it carries some but
    not all (no cell of the grid).
    """
    request = {"hyperparameters": config.get("hyperparameters") or {}, "env_kwargs": config.get("env_kwargs") or {}}
    touched, best, best_size = False, None, -1
    for variant in variants:
        settings = variant.settings
        pairs = [(kind, k, v) for kind, values in settings.items() for k, v in values.items()]
        if all(k in request[kind] and _same(request[kind][k], v) for kind, k, v in pairs):
            if len(pairs) > best_size:
                best, best_size = variant.name, len(pairs)
        touched |= any(k in request[kind] for kind, k, _ in pairs)
    if best is not None:
        return best
    return None if touched else ""


def _same(a, b) -> bool:
    return json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True, default=str)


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
    epochs = as_integer(config.get("epochs"))
    if epochs is None:
        epochs = len(metrics)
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
    metrics["config"] = [config] * len(metrics)  # one dict shared by the run's rows: variants are read from it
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
    def smoke(self) -> bool:
        """Whether the chosen schedule is a ``--smoke`` one (a check that everything runs, not a result)."""
        return not self.frame.empty and "smoke" in self.frame.columns and bool(self.frame["smoke"].any())

    @property
    def runs(self) -> pd.DataFrame:
        """One row per run: run_id, method, seed, epochs_done, epochs_planned, complete, failed."""
        cols = ["run_id", "task", "velocity", "method", "seed", "epochs_done", "epochs_planned", "complete", "failed"]
        if "variant" in self.frame.columns:
            cols.append("variant")
        if self.frame.empty:
            return pd.DataFrame(columns=cols)
        return self.frame.drop_duplicates("run_id")[cols].reset_index(drop=True)


def without_task(key: str) -> str:
    """A schedule key less its task (name, parameters, ``env_kwargs``): what must still be equal
    for cells of different tasks to be compared (claim 4's Dy-Reaching against Dy-Pushing)."""
    d = json.loads(key)
    for name in ("task", "env_kwargs"):
        d.pop(name, None)
    return json.dumps(d, sort_keys=True, default=str)


def _describe_settings(key: str) -> str:
    d = json.loads(key)
    text = f"{d.get('algo')}, {d.get('epochs')} epochs x {d.get('episodes_per_epoch')} episodes"
    overrides = [f"{name} {d[name]}" for name in ("hyperparameters", "env_kwargs") if d.get(name)]
    return ", ".join([text, *overrides]) if overrides else f"{text}, no overrides (every default)"


def select(frame: pd.DataFrame, task: str, velocity: float | None, methods, variants: dict | None = None,
           request: dict | None = None) -> Selection:
    """The runs of ``task`` at ``velocity`` (None: the task's default) for ``methods``, one schedule only.

    ``variants``: method -> the grid's variants of it (``grid.Variant``); the chosen rows get a
    ``variant`` column ("" for the grid's own cells). ``request``: the grid's own overrides
    ({"hyperparameters": ..., "env_kwargs": ...}); given, runs with other overrides are left out.
    """
    if frame.empty:
        return Selection(frame.iloc[0:0], None)
    variants = {method: _as_stored(task, vs) for method, vs in (variants or {}).items()}
    velocity = default_velocity(task) if velocity is None else velocity
    mask = (frame["task"] == task) & frame["method"].isin(list(methods))
    mask &= frame["velocity"].map(lambda v: same_velocity(v, velocity))
    rows = frame[mask]
    if rows.empty:
        return Selection(rows, None)
    ignore = frozenset((kind, name) for vs in variants.values() for v in vs for kind, values in v.settings.items()
                       for name in values)
    runs = rows.drop_duplicates("run_id")
    run_variant, run_key = {}, {}
    for run in runs.itertuples():
        config = run.config if isinstance(run.config, dict) else {}
        run_variant[run.run_id] = variant_of(config, variants.get(run.method, ()))
        run_key[run.run_id] = _schedule_key(config, ignore) if ignore else run.schedule
    rows = rows.assign(variant=rows["run_id"].map(run_variant), schedule=rows["run_id"].map(run_key))
    rows = rows[rows["variant"].notna()]
    runs = rows.drop_duplicates("run_id")
    if rows.empty:
        return Selection(rows, None)
    scores = []
    for key, group in runs.groupby("schedule"):
        cells = len(group.drop_duplicates(["method", "variant", "seed"]))
        planned = float(group["epochs_planned"].max()) * float(group["episodes_per_epoch"].fillna(1).max())
        reference = not bool(group["smoke"].any())
        scores.append((_requested(key, request), reference, cells, planned, key))
    scores.sort(reverse=True)
    chosen = scores[0][-1] if scores[0][0] else None
    ignored = [f"{int((runs['schedule'] == key).sum())} run(s) at other settings ({_describe_settings(key)}"
               f"{'' if reference else ', smoke'})" for _, reference, _, _, key in scores if key != chosen]
    return Selection(rows[rows["schedule"] == chosen], chosen, ignored)


def _as_stored(task: str, variants) -> tuple:
    """A grid's variants with their task parameters as ``task``'s runs store them (``stored_env_kwargs``); one
    left with no setting of its own is the grid's own cell (its runs have the cell's ids) and is dropped."""
    stored = (replace(v, env_kwargs=stored_env_kwargs(task, v.env_kwargs)) for v in variants)
    return tuple(v for v in stored if v.hyperparameters or v.env_kwargs)


def _requested(key: str, request: dict | None) -> bool:
    """Whether a schedule's request carries the grid's own overrides and schedule (with ``--smoke``'s added, for a
    smoke run); True for any schedule when there is no grid to match."""
    from ..baselines.methods import ALGOS

    if request is None:
        return True
    d = json.loads(key)
    algo = ALGOS.get(str(d.get("algo")))
    smoke = algo.smoke.get("hyperparameters", {}) if algo is not None else {}
    hyper = dict(request.get("hyperparameters") or {})
    # the grid's schedule (its smoke form's where that sets the value); a key it leaves out takes any value
    schedule = all(d.get(k) in (v, algo.smoke.get(k) if algo is not None else v)
                   for k, v in (request.get("schedule") or {}).items())
    return schedule and _same(d.get("env_kwargs") or {}, request.get("env_kwargs") or {}) and any(
        _same(d.get("hyperparameters") or {}, h) for h in (hyper, {**hyper, **smoke}))


def curves(selection: Selection, method: str, x: str = "epochs", variant: str | None = None
           ) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(x values, seeds x points matrix of test success with NaN where a run has no such epoch, run_ids).

    ``x="epochs"``: epochs trained (1, 2, ...); ``x="episodes"``: training episodes so far.
    ``variant``: the runs of that variant of the method (None: the grid's own cell).
    """
    rows = selection.frame[selection.frame["method"] == method]
    if "variant" in rows.columns:
        rows = rows[rows["variant"] == (variant or "")]
    elif variant:
        rows = rows.iloc[0:0]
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

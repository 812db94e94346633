"""A grid's plan: how many runs, how many done, and the CPU time left.

The estimate adds up measured CPU time (``cpu_s``, each epoch's process CPU
seconds) per training episode of the runs already stored under the same
results folder: per (task, algorithm, method) where such runs exist, else per
(task, algorithm), else the fallbacks below. Wall time is not used: two runs
that share a core each take twice the wall time for the same CPU time, so
wall-time plans overstate the work by whatever else was running (epochs
stored before ``cpu_s`` was recorded have only wall time and are left out).
"""

from __future__ import annotations

from collections import Counter, defaultdict
from pathlib import Path

import pyarrow.parquet as pq

from . import store
from .config import RunConfig
from .inventory import safe_state
from .runner import RunState

# CPU seconds per training episode (its share of the test episodes and checkpoints included) where no
# stored run has measured it. DDPG: 28-31 s per epoch of 100 training and 20 test episodes on an idle
# core of the development machine (2-core x86_64, one torch thread), on all three Fetch tasks and for
# HER and DHER alike. DQN on Dy-Snake: the fastest committed Dy-Snake runs' wall time per episode
# (0.11-0.19 s), whose episodes shorten as the snake learns. TD3 and SAC were not measured and are
# assumed to cost what DDPG does.
FALLBACK_S_PER_EPISODE = {"ddpg": 0.30, "td3": 0.30, "sac": 0.30, "dqn": 0.15}
_SPEED_COLUMNS = ("task", "algo", "method", "episodes", "cpu_s")


def speed_keys(task: str, algo: str, method: str) -> tuple[tuple, tuple]:
    """The keys a run's speed is pooled under, most specific first: (task, algo, method), (task, algo)."""
    return (task, algo, method), (task, algo)


def add_to_totals(totals: dict[tuple, list[float]], task: str, algo: str, method: str, cpu_s: float,
                  episodes: float) -> None:
    """Pool one measurement into ``totals`` ([CPU seconds, episodes] per ``speed_keys``)."""
    for key in speed_keys(task, algo, method):
        totals[key][0] += cpu_s
        totals[key][1] += episodes


def measured_speed(out: str | Path) -> dict[tuple, float]:
    """CPU seconds per training episode over every stored epoch that recorded its CPU time (``speed_keys``)."""
    totals: dict[tuple, list[float]] = defaultdict(lambda: [0.0, 0.0])
    for metrics in Path(out, store.RUNS).glob(f"*/{store.METRICS}"):
        try:
            if not set(_SPEED_COLUMNS) <= set(pq.read_schema(metrics).names):
                continue  # stored before cpu_s was recorded
            table = pq.read_table(metrics, columns=list(_SPEED_COLUMNS))
            if table.num_rows == 0:
                continue
            columns = {c: table.column(c).to_pylist() for c in _SPEED_COLUMNS}
        except Exception:
            continue
        episodes, cpu = columns["episodes"], columns["cpu_s"]
        cell = (columns["task"][0], columns["algo"][0], columns["method"][0])
        for i, seconds in enumerate(cpu):
            if seconds is None or episodes[i] is None:
                continue
            n = episodes[i] - (episodes[i - 1] if i > 0 and episodes[i - 1] is not None else 0)
            add_to_totals(totals, *cell, float(seconds), float(n))
    return {k: s / n for k, (s, n) in totals.items() if n > 0}


def seconds_per_episode(speed: dict[tuple, float], config: RunConfig) -> float:
    """The most specific measured speed for this run, else the algorithm's fallback."""
    for key in speed_keys(config.task, config.algo, config.method):
        if key in speed:
            return speed[key]
    return FALLBACK_S_PER_EPISODE[config.algo]


def plan(configs: list[RunConfig], out: str | Path) -> tuple[list[RunState], Counter, float]:
    """(state of each run, count per state, CPU seconds left)."""
    speed = measured_speed(out)
    states = [safe_state(c, out) for c in configs]
    left = 0.0
    for config, state in zip(configs, states):
        if state.state == "done":
            continue
        left += (config.epochs - state.epochs_done) * config.episodes_per_epoch * seconds_per_episode(speed, config)
    return states, Counter(s.state for s in states), left


def check_writable(out: str | Path) -> None:
    """A one-line error now rather than a traceback in every worker later."""
    path = Path(out)
    try:
        (path / store.RUNS).mkdir(parents=True, exist_ok=True)
        probe = path / store.RUNS / ".write-probe"
        probe.write_text("")
        probe.unlink()
    except OSError as error:
        raise ValueError(f"--results {out}: not writable ({error.strerror or error})") from None



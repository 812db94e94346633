"""A grid's plan: how many runs, how many done, and the CPU time left.

The estimate comes from measured speed: seconds per training episode (test
episodes included) in the runs already stored under the same results folder,
per task and algorithm; where none exist yet, the fallbacks below, measured
on the development machine (2-core x86_64, one torch thread per run).
"""

from __future__ import annotations

from collections import Counter, defaultdict
from pathlib import Path

import pandas as pd

from . import store
from .config import RunConfig
from .inventory import safe_state
from .runner import RunState

# Seconds per training episode (test episodes and checkpoints included), measured on the
# development machine with 2 runs sharing its 2 cores: DDPG on Dy-Reaching 0.65..1.1 s
# (10-epoch runs of DHER, HER, DDPG), DQN on Dy-Snake 0.15 s. TD3 and SAC were not
# measured and are assumed to cost what DDPG does.
FALLBACK_S_PER_EPISODE = {"ddpg": 0.9, "td3": 0.9, "sac": 0.9, "dqn": 0.15}


def measured_speed(out: str | Path) -> dict[tuple[str, str], float]:
    """(task, algo) -> seconds per training episode over every stored epoch."""
    totals: dict[tuple[str, str], list[float]] = defaultdict(lambda: [0.0, 0.0])
    for metrics in Path(out, store.RUNS).glob(f"*/{store.METRICS}"):
        try:
            frame = pd.read_parquet(metrics, columns=["task", "algo", "wall_s", "episodes"])
        except Exception:
            continue
        if frame.empty:
            continue
        per_epoch = frame["episodes"].diff().fillna(frame["episodes"].iloc[0])
        key = (frame["task"].iloc[0], frame["algo"].iloc[0])
        totals[key][0] += float(frame["wall_s"].sum())
        totals[key][1] += float(per_epoch.sum())
    return {k: s / n for k, (s, n) in totals.items() if n > 0}


def plan(configs: list[RunConfig], out: str | Path) -> tuple[list[RunState], Counter, float]:
    """(state of each run, count per state, CPU seconds left)."""
    speed = measured_speed(out)
    states = [safe_state(c, out) for c in configs]
    left = 0.0
    for config, state in zip(configs, states):
        if state.state == "done":
            continue
        per_episode = speed.get((config.task, config.algo), FALLBACK_S_PER_EPISODE[config.algo])
        left += (config.epochs - state.epochs_done) * config.episodes_per_epoch * per_episode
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



"""A grid's plan: how many runs, how many done, and the CPU time left.

The estimate adds up measured CPU time (``cpu_s``, each epoch's process CPU
seconds) per training episode of the runs already stored under the same
results folder: per (task, algorithm, method) where such runs exist, else per
(task, algorithm), else the fallbacks below; each first from the runs made on
this machine's CPU type (their config.json records it), since one CPU type runs
the same work a fifth faster than another (Dy-Reaching's DDPG runs: 27-31
CPU-minutes on the Intel Xeon, 31-38 on the AMD EPYC of the committed runs),
and before that from those among them trained by code of today's speed
revision (``provenance.SPEED_REVISION``): after a change that makes runs
cheaper, the plan follows the first faster runs instead of averaging them
with every slower one before them.
Wall time is not used: two runs that share a core each take twice the wall
time for the same CPU time, so wall-time plans overstate the work by whatever
else was running (epochs stored before ``cpu_s`` was recorded have only wall
time and are left out).
"""

from __future__ import annotations

import time
from collections import Counter, defaultdict
from pathlib import Path

import pyarrow.parquet as pq

from . import store
from .config import RunConfig
from .provenance import SPEED_REVISION, cpu_model, recorded_cpu_model, recorded_speed_revision
from .runner import RunState, safe_state

# CPU seconds per training episode (its share of the test episodes and checkpoints included) where no
# stored run has measured it. DDPG: 28-31 s per epoch of 100 training and 20 test episodes on an idle
# core of the development machine (2-core x86_64, one torch thread), on all three Fetch tasks and for
# HER and DHER alike. DQN on Dy-Snake: the fastest committed Dy-Snake runs' wall time per episode
# (0.11-0.19 s), whose episodes shorten as the snake learns. TD3 and SAC were not measured and are
# assumed to cost what DDPG does.
FALLBACK_S_PER_EPISODE = {"ddpg": 0.30, "td3": 0.30, "sac": 0.30, "dqn": 0.15}
_SPEED_COLUMNS = ("task", "algo", "method", "episodes", "cpu_s")


def speed_keys(task: str, algo: str, method: str, cpu: str | None = None,
               revision: int | None = None) -> tuple[tuple, ...]:
    """The keys a run's speed is pooled under, most specific first: (revision, cpu, task, algo, method),
    (revision, cpu, task, algo) where both the speed revision and the CPU type are known, (cpu, task, algo,
    method), (cpu, task, algo) where the CPU type is, then (task, algo, method), (task, algo)."""
    pooled = ((task, algo, method), (task, algo))
    if cpu is None:
        return pooled
    on = ("cpu", cpu)  # a tuple of its own: no key of one kind can equal a key of the other
    keys = ((on, task, algo, method), (on, task, algo), *pooled)
    if revision is None:
        return keys
    code = ("speed revision", revision)
    return ((code, on, task, algo, method), (code, on, task, algo), *keys)


def add_to_totals(totals: dict[tuple, list[float]], task: str, algo: str, method: str, cpu_s: float,
                  episodes: float, cpu: str | None = None, revision: int | None = None) -> None:
    """Pool one measurement, made on CPU type ``cpu`` (None: not recorded) by code of speed revision
    ``revision``, into ``totals`` ([CPU seconds, episodes] per ``speed_keys``)."""
    for key in speed_keys(task, algo, method, cpu, revision):
        totals[key][0] += cpu_s
        totals[key][1] += episodes


def _recorded_machine(folder: Path) -> tuple[str | None, int]:
    """(the CPU type a stored run was made on, None where unreadable or unrecorded; its speed revision)."""
    try:
        saved = store.read_json(folder / store.CONFIG)
    except Exception:
        return None, 1
    return recorded_cpu_model(saved), recorded_speed_revision(saved)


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
        cpu_type, revision = _recorded_machine(metrics.parent)
        for i, seconds in enumerate(cpu):
            if seconds is None or episodes[i] is None:
                continue
            n = episodes[i] - (episodes[i - 1] if i > 0 and episodes[i - 1] is not None else 0)
            add_to_totals(totals, *cell, float(seconds), float(n), cpu_type, revision)
    return {k: s / n for k, (s, n) in totals.items() if n > 0}


def seconds_per_episode(speed: dict[tuple, float], config: RunConfig, cpu: str | None = None,
                        revision: int = SPEED_REVISION) -> float:
    """The most specific measured speed for this run on CPU type ``cpu`` (None: any) by code of speed revision
    ``revision`` (today's), else the algorithm's fallback."""
    for key in speed_keys(config.task, config.algo, config.method, cpu, revision):
        if key in speed:
            return speed[key]
    return FALLBACK_S_PER_EPISODE[config.algo]


def cpu_seconds_left(configs: list[RunConfig], epochs_done: list[int], speed: dict[tuple, float],
                     cpu: str | None = None) -> float:
    """CPU seconds the runs' unfinished epochs cost at ``speed`` on CPU type ``cpu``."""
    return sum((c.epochs - done) * c.episodes_per_epoch * seconds_per_episode(speed, c, cpu)
               for c, done in zip(configs, epochs_done))


def plan(configs: list[RunConfig], out: str | Path) -> tuple[list[RunState], Counter, float]:
    """(state of each run, count per state, CPU seconds left on this machine's CPU type)."""
    states, counts, costs = plan_runs(configs, out)
    return states, counts, sum(costs)


def plan_runs(configs: list[RunConfig], out: str | Path) -> tuple[list[RunState], Counter, list[float]]:
    """``plan`` with the CPU seconds left per run (what a --dry-run lists beside each run), not only their sum."""
    states = [safe_state(c, out) for c in configs]
    speed, cpu = measured_speed(out), cpu_model()
    costs = [cpu_seconds_left([c], [c.epochs if s.state == "done" else s.resumable], speed, cpu)
             for c, s in zip(configs, states)]
    return states, Counter(s.state for s in states), costs


class Pace:
    """A running grid's time left: the plan's CPU work finished since the start, per wall second, applied
    to the work still left.

    Finished runs make a poor clock: a resumed run finishes early, and between finishes their count
    stands still while time passes. Finished epochs, each weighed by its planned cost (speed fixed at
    the start, so that runs landing meanwhile do not move the yardstick), move with the work.
    """

    REFRESH_S = 10.0  # the progress display asks twice a second; run states are read this often at most

    def __init__(self, configs: list[RunConfig], out: str | Path, jobs: int, clock=time.monotonic):
        self.configs, self.out, self.jobs, self.clock = configs, out, jobs, clock
        self.speed, self.cpu = measured_speed(out), cpu_model()
        states = [safe_state(c, out) for c in configs]
        # A run done at the start is in a grid's work only under --force, which retrains it from epoch 0.
        self.forced = {c.run_id for c, s in zip(configs, states) if s.state == "done"}
        self.done_at_start = self._epochs_done(states, set())
        self.started = clock()
        self._cached: tuple[float, tuple[float, bool]] | None = None

    def _epochs_done(self, states: list[RunState], succeeded: set[str]) -> list[int]:
        return [c.epochs if c.run_id in succeeded else
                0 if c.run_id in self.forced and s.state == "done" else s.resumable  # forced: not restarted yet
                for c, s in zip(self.configs, states)]

    def minutes_left(self, finished: dict[str, str]) -> tuple[float, bool]:
        """(minutes left, measured) given the finished runs' statuses by run id: from the pace so far
        once an epoch has finished, else the plan's CPU time spread over the jobs."""
        now = self.clock()
        if self._cached is not None and now - self._cached[0] < self.REFRESH_S:
            return self._cached[1]
        states = [safe_state(c, self.out) for c in self.configs]
        done = self._epochs_done(states, {i for i, status in finished.items() if status == "done"})
        worked = (cpu_seconds_left(self.configs, self.done_at_start, self.speed, self.cpu)
                  - cpu_seconds_left(self.configs, done, self.speed, self.cpu))
        unfinished = [(c, d) for c, d in zip(self.configs, done) if c.run_id not in finished]
        left = cpu_seconds_left([c for c, _ in unfinished], [d for _, d in unfinished], self.speed, self.cpu)
        elapsed = now - self.started
        estimate = ((elapsed * left / worked / 60, True) if worked > 0 and elapsed > 0 else
                    (left / self.jobs / 60, False))
        self._cached = (now, estimate)
        return estimate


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



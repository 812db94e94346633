"""How close `dherbench run GRID --dry-run` comes to what runs then cost, in CPU time.

For every complete stored run that recorded its CPU time on every epoch, the
plan's estimate is compared with the CPU seconds the run took. The
target: within 25%. Each run is planned as `--dry-run` on its own CPU type
(``provenance.cpu.model``) would plan it. Two ways to make the plan:

- default, leave one out: each run planned from the *other* stored runs. The
  per-run ratios are the test: summed over runs of one cell, leave-one-out
  means add up to the cell's total by construction, so the total's ratio is
  close to 1.00 whatever the plan's quality.
- ``--before T`` (an ISO time in UTC, e.g. 2026-12-18T11:13): the runs started
  at or after T (``provenance.written_at``) are planned from the complete runs
  started before it only, so the total is a real out-of-sample check. Where no
  run was in progress at T this is the speed `--dry-run` planned with then (it
  also pools the finished epochs of runs in progress).

    python benchmarks/plan_accuracy.py [--results results] [--before T]
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import pyarrow.parquet as pq

from dherbench.experiment import plan, store
from dherbench.experiment.config import RunConfig
from dherbench.experiment.provenance import recorded_cpu_model, recorded_speed_revision

Run = tuple[str, RunConfig, float, float, str, "str | None", int]


def stored(results: Path) -> list[Run]:
    """(run id, request, CPU seconds, training episodes, start time, CPU type, speed revision) of each complete
    run whose every epoch has cpu_s."""
    out = []
    for folder in store.run_folders(results):
        metrics, config = folder / store.METRICS, folder / store.CONFIG
        if not (metrics.exists() and config.exists()) or (folder / store.CHECKPOINT).exists():
            continue
        table = pq.read_table(metrics)
        stored_config = store.read_json(config)
        request = RunConfig.from_dict(stored_config)
        cpu = table.column("cpu_s").to_pylist() if "cpu_s" in table.column_names else [None]
        if table.num_rows < (request.epochs or 0) or any(v is None for v in cpu):
            continue
        started = str(stored_config.get("provenance", {}).get("written_at", ""))
        out.append((folder.name, request, float(sum(cpu)), float(request.epochs * request.episodes_per_epoch),
                    started, recorded_cpu_model(stored_config), recorded_speed_revision(stored_config)))
    return out


def _totals(runs: list[Run]) -> dict[tuple, list[float]]:
    """[CPU seconds, episodes] summed per speed key."""
    totals: dict[tuple, list[float]] = defaultdict(lambda: [0.0, 0.0])
    for _, config, cpu, episodes, _, cpu_type, revision in runs:
        plan.add_to_totals(totals, config.task, config.algo, config.method, cpu, episodes, cpu_type, revision)
    return totals


def _speed(totals: dict[tuple, list[float]], config: RunConfig, cpu_type: str | None, revision: int,
           cpu: float = 0.0, episodes: float = 0.0) -> dict[tuple, float]:
    """Seconds per episode per speed key, with one run's own (cpu, episodes) taken out."""
    speed = {}
    for key in plan.speed_keys(config.task, config.algo, config.method, cpu_type, revision):
        s, n = totals[key][0] - cpu, totals[key][1] - episodes
        if n > 0:
            speed[key] = s / n
    return speed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--before", help="plan the runs started at or after this ISO time from those started "
                                         "before it (what --dry-run said then); default: leave one out")
    args = parser.parse_args()
    runs = stored(args.results)
    if args.before:
        basis = [r for r in runs if r[4] and r[4] < args.before]
        runs = [r for r in runs if not r[4] or r[4] >= args.before]
        print(f"Runs started at or after {args.before}, planned from the {len(basis)} complete runs started "
              "before it.\n")
    else:
        basis = runs
    totals = _totals(basis)
    print("| run | task | method | CPU min taken | CPU min planned | planned / taken |")
    print("|---|---|---|---:|---:|---:|")
    planned_sum = taken_sum = 0.0
    ratios = []
    for run_id, config, cpu, episodes, _, cpu_type, revision in runs:  # each planned as the code that trained it
        speed = _speed(totals, config, cpu_type, revision) if args.before else \
            _speed(totals, config, cpu_type, revision, cpu, episodes)
        planned = episodes * plan.seconds_per_episode(speed, config, cpu_type, revision)
        planned_sum, taken_sum = planned_sum + planned, taken_sum + cpu
        ratios.append(planned / cpu)
        print(f"| {run_id} | {config.task} | {config.method} | "
              f"{cpu / 60:.1f} | {planned / 60:.1f} | {planned / cpu:.2f} |")
    if runs:
        within = sum(0.75 <= r <= 1.25 for r in ratios)
        print(f"\n{len(runs)} runs: planned {planned_sum / 3600:.2f} CPU-hours, taken {taken_sum / 3600:.2f} "
              f"(ratio {planned_sum / taken_sum:.2f}); per run {min(ratios):.2f}-{max(ratios):.2f}, "
              f"{within} of {len(runs)} within 25%")
    else:
        print("no complete run with CPU time per epoch yet")


if __name__ == "__main__":
    main()

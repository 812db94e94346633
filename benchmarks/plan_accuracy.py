"""How close `dherbench run GRID --dry-run` comes to what runs then cost, in CPU time.

For every complete stored run that recorded its CPU time on every epoch, the
plan's estimate is made from the *other* stored runs (leave one out: the
speed the run would have been planned at before it ran) and compared with the
CPU seconds the run took. The issue's target: within 25%.

    python benchmarks/plan_accuracy.py [--results results]
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import pyarrow.parquet as pq

from dherbench.experiment import plan, store
from dherbench.experiment.config import RunConfig


def stored(results: Path) -> list[tuple[str, RunConfig, float, float]]:
    """(run id, request, CPU seconds, training episodes) of each complete run whose every epoch has cpu_s."""
    out = []
    for folder in store.run_folders(results):
        metrics, config = folder / store.METRICS, folder / store.CONFIG
        if not (metrics.exists() and config.exists()) or (folder / store.CHECKPOINT).exists():
            continue
        table = pq.read_table(metrics)
        request = RunConfig.from_dict(store.read_json(config))
        cpu = table.column("cpu_s").to_pylist() if "cpu_s" in table.column_names else [None]
        if table.num_rows < (request.epochs or 0) or any(v is None for v in cpu):
            continue
        out.append((folder.name, request, float(sum(cpu)), float(request.epochs * request.episodes_per_epoch)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=Path("results"))
    runs = stored(parser.parse_args().results)
    totals: dict[tuple, list[float]] = defaultdict(lambda: [0.0, 0.0])
    for _, config, cpu, episodes in runs:
        for key in plan.speed_keys(config.task, config.algo, config.method):
            totals[key][0] += cpu
            totals[key][1] += episodes
    print("| run | task | method | CPU min taken | CPU min planned (others) | planned / taken |")
    print("|---|---|---|---:|---:|---:|")
    planned_sum = taken_sum = 0.0
    for run_id, config, cpu, episodes in runs:
        speed = {}
        for key in plan.speed_keys(config.task, config.algo, config.method):
            s, n = totals[key][0] - cpu, totals[key][1] - episodes
            if n > 0:
                speed[key] = s / n
        planned = episodes * plan.seconds_per_episode(speed, config)
        planned_sum, taken_sum = planned_sum + planned, taken_sum + cpu
        print(f"| {run_id} | {config.task} | {config.method} | "
              f"{cpu / 60:.1f} | {planned / 60:.1f} | {planned / cpu:.2f} |")
    if runs:
        print(f"\n{len(runs)} runs: planned {planned_sum / 3600:.2f} CPU-hours, taken {taken_sum / 3600:.2f} "
              f"(ratio {planned_sum / taken_sum:.2f})")
    else:
        print("no complete run with CPU time per epoch yet")


if __name__ == "__main__":
    main()

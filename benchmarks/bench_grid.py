"""Grid throughput: runs per hour of a smoke-sized grid with 1 and with 2 local workers.

Every round trains the same runs from scratch into a fresh temporary folder
through the local launcher (the process pool ``dherbench run`` uses: spawned
workers, one torch thread each), so a round pays what a real grid pays: worker
start-up and imports, env and model construction, training, checkpoints,
metrics. Rounds alternate between worker counts so a change in the machine's
load touches both; the best round of each is reported.

    MUJOCO_GL=egl python benchmarks/bench_grid.py [--grid fig3] [--rounds 2] [--epochs N]

Needs the cores to itself: run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

os.environ.setdefault("MUJOCO_GL", "egl")


def round_s(configs, jobs: int) -> float:
    from dherbench.experiment.launchers import launch

    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        results = launch(configs, out, jobs=jobs)
        elapsed = time.perf_counter() - start
    bad = [r for r in results if r["status"] != "done"]
    if bad:
        raise SystemExit(f"{len(bad)} run(s) did not finish: {bad[0]}")
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", default="fig3", help="a shipped grid or a .toml path (its --smoke runs are used)")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--epochs", type=int, default=None, help="epochs per run (default: the smoke schedule's)")
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    args = parser.parse_args()

    from dherbench.experiment.grid import expand, load_grid

    configs, _ = expand(load_grid(args.grid), epochs=args.epochs, smoke=True)
    workers = [int(w) for w in args.workers.split(",")]
    times: dict[int, list[float]] = {w: [] for w in workers}
    for _ in range(args.rounds):
        for w in workers:
            times[w].append(round_s(configs, w))
            print(f"  {w} worker(s): {times[w][-1]:.1f} s for {len(configs)} runs", flush=True)
    base = workers[0]
    print(f"\n{args.grid} --smoke: {len(configs)} runs, {configs[0].epochs} epochs of "
          f"{configs[0].episodes_per_epoch} episodes each; {os.cpu_count()} cores; best of {args.rounds} rounds\n")
    print("| workers | seconds | runs per hour | vs 1 worker |")
    print("|---:|---:|---:|---:|")
    for w in workers:
        s = min(times[w])
        print(f"| {w} | {s:.1f} | {3600 * len(configs) / s:.0f} | {min(times[base]) / s:.2f} |")


if __name__ == "__main__":
    main()

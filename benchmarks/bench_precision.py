"""What the inexact speed/memory options do to learning: each against the default, same seeds.

An optimisation that changes floating-point results is an option, off by
default; this measures its effect on success. Every variant trains
the same configs (task, method, velocity, seeds, schedule) and differs only in
the option; the table gives each variant's success with 95% bootstrap
intervals over seeds and its difference from the default (speed is measured
apart, on a quiet machine, by ``bench_training.py``).

    MUJOCO_GL=egl python benchmarks/bench_precision.py [--jobs 2] [--seeds 3] [--epochs 5]

Runs go through the normal runner into ``benchmarks/results/precision`` (one
folder per run, resumable: rerunning the command trains only what is missing,
then prints the table from the stored metrics).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

OUT = Path(__file__).parent / "results" / "precision"
NET = {"net_arch": [256, 256, 256]}
VARIANTS = {
    "default (float64 storage, Adam)": {},
    "replay.float32_storage=True": {"replay.float32_storage": True},
    "fused Adam (optimizer_kwargs fused=True)": {"policy_kwargs": dict(NET, optimizer_kwargs={"fused": True})},
}


def configs(task: str, method: str, velocity: float, seeds: int, epochs: int):
    from dherbench.experiment.config import RunConfig

    return {
        name: [RunConfig(task, method, seed=seed, velocity=velocity, epochs=epochs,
                         hyperparameters=tuple(sorted(hyper.items()))).resolved() for seed in range(seeds)]
        for name, hyper in VARIANTS.items()
    }


def summarise(grid: dict, out: Path) -> None:
    from dherbench.analysis.stats import mean, pooled_difference
    from dherbench.experiment import store

    frames = {name: [store.read_metrics(store.run_dir(out, c.run_id) / "metrics.parquet") for c in cs]
              for name, cs in grid.items()}
    default = next(iter(frames))
    metrics = {
        "final test success": lambda f: f["test_success_rate"].iloc[-1],
        "mean test success (all epochs)": lambda f: f["test_success_rate"].mean(),
        "mean train success": lambda f: f["train_success_rate"].mean(),
        "final test distance (m)": lambda f: f["test_final_distance"].iloc[-1],
    }
    print("| variant | " + " | ".join(metrics) + " |")
    print("|---|" + "---:|" * len(metrics))
    for name, fs in frames.items():
        cells = []
        for fn in metrics.values():
            values = np.array([fn(f) for f in fs], dtype=float)
            cell = mean(values).format()
            if name != default:
                ref = np.array([fn(f) for f in frames[default]], dtype=float)
                cell += f"; diff {pooled_difference([(values, ref)]).format()}"
            cells.append(cell)
        print(f"| {name} | " + " | ".join(cells) + " |")
    seeds = len(next(iter(grid.values())))
    epochs = len(frames[default][0])
    print(f"\n{seeds} seeds x {epochs} epochs each; per seed, test success per epoch:")
    for name, fs in frames.items():
        print(f"- {name}: " + "; ".join(" ".join(f"{v:.2f}" for v in f["test_success_rate"]) for f in fs))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="dy-circling")
    parser.add_argument("--method", default="her")
    parser.add_argument("--velocity", type=float, default=0.011)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--epochs", type=int, default=5)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()

    from dherbench.experiment.launchers import launch

    grid = configs(args.task, args.method, args.velocity, args.seeds, args.epochs)
    flat = [c for cs in zip(*grid.values()) for c in cs]  # seed-major: every variant's seed 0 first
    results = launch(flat, args.out, jobs=args.jobs)
    unfinished = [r for r in results if r.get("status") not in ("done", "skipped")]
    if unfinished:
        raise SystemExit(f"{len(unfinished)} run(s) not finished here ({unfinished[0]['status']}): "
                         f"see {args.out}/runs; run this again when they are")
    print(f"# {args.task} / {args.method}, velocity {args.velocity}; runs in {args.out}\n")
    summarise(grid, args.out)


if __name__ == "__main__":
    main()

"""The first learning check under the companion's settings: Dy-Reaching at 0.011 m/step, 2 seeds x 5 epochs,
7 configurations (the defaults, each against the initial-goal view or our goal start).

Each run is what ``dherbench train --task dy-reaching --velocity 0.011 --epochs 5 --seed S --method M
[--hp ...] [--env ...] --results benchmarks/results/reaching-learning-check`` trains (same RunConfig, same id);
called through ``experiment.train`` here so that several run side by side. Run folders:
benchmarks/results/reaching-learning-check/runs/<run_id>/ (config.json + metrics.parquet committed).

    python benchmarks/reaching_learning_check.py [--jobs 2]     # train every missing run
    python benchmarks/reaching_learning_check.py --table        # the per-epoch table (benchmarks/README.md)
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

OUT = Path(__file__).parent / "results" / "reaching-learning-check"
CONFIGS = {  # name: (method, hyperparameters, env_kwargs)
    "DDPG": ("plain", {}, {}),
    "DDPG+HER": ("her", {}, {}),
    "DHER": ("dher", {}, {}),
    "DDPG, initial-goal view": ("plain", {"goal_view": "initial"}, {}),
    "DDPG+HER, initial-goal view": ("her", {"goal_view": "initial"}, {}),
    "DDPG+HER, our start": ("her", {}, {"goal_start": "ours"}),
    "DHER, our start": ("dher", {}, {"goal_start": "ours"}),
}
SEEDS, EPOCHS = (0, 1), 5


def config(name: str, seed: int):
    from dherbench.experiment.config import RunConfig

    method, hyper, env = CONFIGS[name]
    return RunConfig(task="dy-reaching", method=method, seed=seed, velocity=0.011, epochs=EPOCHS,
                     hyperparameters=tuple(sorted(hyper.items())), env_kwargs=tuple(sorted(env.items())))


def train_one(name: str, seed: int) -> str:
    from dherbench.experiment.train import train

    c = config(name, seed).resolved()

    def line(row):
        print(f"{name} seed {seed} epoch {row['epoch']}: test {row['test_success_rate']:.2f} "
              f"train {row['train_success_rate']:.2f} ({row['wall_s']:.0f} s)", flush=True)

    train(c, out=OUT, on_epoch=line)
    return c.run_id


def table() -> str:
    import pandas as pd

    lines = ["| configuration | seed | run | test success, epochs 0..4 | train success, epochs 0..4 |",
             "|---|---|---|---|---|"]
    for name in CONFIGS:
        for seed in SEEDS:
            run_id = config(name, seed).run_id
            path = OUT / "runs" / run_id / "metrics.parquet"
            if not path.exists():
                lines.append(f"| {name} | {seed} | {run_id} | (not run) | |")
                continue
            m = pd.read_parquet(path).sort_values("epoch")
            test = " ".join(f"{v:.2f}" for v in m["test_success_rate"])
            tr = " ".join(f"{v:.2f}" for v in m["train_success_rate"])
            lines.append(f"| {name} | {seed} | {run_id} | {test} | {tr} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--table", action="store_true")
    args = parser.parse_args()
    if args.table:
        print(table())
        return
    jobs = [(name, seed) for seed in SEEDS for name in CONFIGS]  # every configuration's seed 0 first
    with ProcessPoolExecutor(args.jobs) as pool:
        for run_id in pool.map(train_one, *zip(*jobs)):
            print("done", run_id, flush=True)


if __name__ == "__main__":
    sys.exit(main())

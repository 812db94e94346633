"""Dy-Snake on the paper's geometry and the companion code's: DQN, DQN+HER and DHER at 1,000 episodes.

    python benchmarks/snake_geometry.py run [--seeds 0 1] [--jobs 2]   # the 12 runs, resumable
    python benchmarks/snake_geometry.py run --methods plain --losses squared   # DQN with a squared TD loss
    python benchmarks/snake_geometry.py table                          # the table in benchmarks/README.md

Does the geometry decide the paper's ordering (Figure 6: DQN close to DHER
around 800 episodes, DQN+HER worst)? The paper's text gives a 30 x 40 grid and
four actions (the default); the companion's training script registers a
20 x 20 grid with five actions, a no-op among them (``--env geometry=companion``).
Each run is ``dherbench train --task dy-snake --method METHOD --seed SEED
--epochs 50 [--env geometry=companion]`` (50 epochs x 20 training episodes,
10 deterministic test episodes after each), stored under
``benchmarks/results/snake-geometry-1000-episodes/``; one process per run.
``--losses squared`` runs the same with ``--hp td_loss=squared`` (the TD loss
under which DQN learns Dy-Snake; Huber, the companion's, is the default): does
the geometry decide whether a squared-loss DQN learns within 1,000 episodes?
The table adds what a uniformly random policy catches on each geometry.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent / "results" / "snake-geometry-1000-episodes"
GEOMETRIES = ("paper", "companion")
METHODS = {"plain": "DQN", "her": "DQN+HER", "dher": "DHER"}
LOSSES = ("huber", "squared")  # DQN's td_loss; huber is the default
EPOCHS = 50
LAST = 5  # epochs averaged for the final success: the last 100 training episodes' tests (50 test episodes)

CHILD = """
import sys
from dherbench.experiment.runner import run_one
geometry, method, seed, epochs, loss, out = sys.argv[1:7]
env = {} if geometry == "paper" else {"geometry": geometry}
hyper = {} if loss == "huber" else {"td_loss": loss}
print(run_one({"task": "dy-snake", "method": method, "seed": int(seed), "epochs": int(epochs), "env_kwargs": env,
               "hyperparameters": hyper}, out), flush=True)
"""


def requests(seeds, methods=tuple(METHODS), losses=("huber",)) -> list[tuple[str, str, int, str]]:
    return [(g, m, s, loss) for loss in losses for s in seeds for g in GEOMETRIES for m in methods]


def run(seeds, jobs: int, out: Path, methods=tuple(METHODS), losses=("huber",)) -> None:
    def one(item):
        geometry, method, seed, loss = item
        done = subprocess.run([sys.executable, "-c", CHILD, geometry, method, str(seed), str(EPOCHS), loss,
                               str(out)], capture_output=True, text=True)
        print(geometry, method, seed, loss, done.stdout.strip() or done.stderr.strip().splitlines()[-1], flush=True)

    with ThreadPoolExecutor(jobs) as pool:
        list(pool.map(one, requests(seeds, methods, losses)))


def random_policy(geometry: str, episodes: int = 4000) -> float:
    """Catch rate of uniformly random actions within the horizon (the task's own steps)."""
    from dherbench.environments import SNAKE_PRESETS, DySnakeEnv

    env = DySnakeEnv(**SNAKE_PRESETS[geometry])
    rng = np.random.default_rng(0)
    caught = 0
    for seed in range(episodes):
        env.reset(seed=seed)
        for _ in range(env.horizon):
            _, _, terminated, truncated, _ = env.step(int(rng.integers(env.n_actions)))
            if terminated or truncated:
                caught += terminated
                break
    return caught / episodes


def table(out: Path) -> str:
    import json

    import pandas as pd

    rows = []
    for folder in sorted((out / "runs").iterdir()):
        config = json.loads((folder / "config.json").read_text())
        metrics = pd.read_parquet(folder / "metrics.parquet").sort_values("epoch")
        geometry = "companion" if config["effective"]["task"]["parameters"]["width"] == 20 else "paper"
        loss = config["effective"]["algorithm"]["arguments"].get("td_loss", "huber")  # stored before it: huber
        success = metrics["test_success_rate"]
        rows.append({
            "geometry": geometry, "method": config["method"], "loss": loss, "seed": config["seed"], "run": folder.name,
            "epochs": len(metrics), "first": success.iloc[:LAST].mean(), "half": success.iloc[:EPOCHS // 2].mean(),
            "final": success.iloc[-LAST:].mean(), "q_end": metrics["q_mean"].iloc[-1], "q_min": metrics["q_mean"].min(),
            "steps": int(metrics["env_steps"].iloc[-1]),
        })
    order = {(g, m): i for i, (g, m) in enumerate((g, m) for g in GEOMETRIES for m in METHODS)}
    rows.sort(key=lambda r: (LOSSES.index(r["loss"]), order[(r["geometry"], r["method"])], r["seed"]))
    lines = ["| geometry | method | TD loss | seed | run | epochs | success, epochs 1-5 | success, epochs 1-25 | "
             f"success, last {LAST} epochs | q_mean at the end | lowest q_mean | training steps |",
             "|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['geometry']} | {METHODS[r['method']]} | {r['loss']} | {r['seed']} | {r['run']} | "
                     f"{r['epochs']} | "
                     f"{r['first']:.2f} | {r['half']:.2f} | {r['final']:.2f} | {r['q_end']:.1f} | {r['q_min']:.1f} | "
                     f"{r['steps']} |")
    lines.append("")
    lines.append("Random policy (uniform actions, 4,000 episodes): " + ", ".join(
        f"{g} {random_policy(g):.3f}" for g in GEOMETRIES))
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("command", choices=("run", "table"))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--methods", nargs="+", choices=tuple(METHODS), default=list(METHODS))
    parser.add_argument("--losses", nargs="+", choices=LOSSES, default=["huber"], help="DQN's TD loss")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    if args.command == "run":
        run(args.seeds, args.jobs, args.out, tuple(args.methods), tuple(args.losses))
    else:
        print(table(args.out))

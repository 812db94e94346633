"""What a checkpoint costs: size on disk and seconds to write and read, by buffer fill.

Builds a real DHER run on Dy-Reaching, fills its replay buffer with N stored
transitions (episodes of 50 steps from the env, random actions), then times
`checkpoint.save` and `checkpoint.load` + `restore`. An epoch of the paper's
schedule adds 5,000 transitions, so N = 250,000 is the end of a 50-epoch run.

    python benchmarks/bench_checkpoint.py [--sizes 5000,50000,250000]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from dherbench.experiment import checkpoint
from dherbench.experiment.config import RunConfig
from dherbench.experiment.train import build_run


def fill(run, transitions: int) -> None:
    """Store real episodes (random actions) until the buffer holds ``transitions``."""
    env, buffer = run.train_env, run.model.replay_buffer
    env.reset()
    original = env.get_original_obs()
    while buffer.size() * buffer.n_envs < transitions:
        actions = np.random.uniform(-1, 1, size=(env.num_envs, 4)).astype(np.float32)
        _, _, dones, infos = env.step(actions)
        next_original = env.get_original_obs()
        stored_next = {k: v.copy() for k, v in next_original.items()}
        for k, done in enumerate(dones):
            if done:  # VecNormalize hands the terminal observation over normalised
                terminal = env.unnormalize_obs(infos[k]["terminal_observation"])
                for key, value in terminal.items():
                    stored_next[key][k] = value
        buffer.add(original, stored_next, actions, env.get_original_reward(), dones, infos)
        original = next_original


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="5000,50000,250000")
    args = parser.parse_args()
    print("| stored transitions | checkpoint size | save s | load + restore s |")
    print("|---:|---:|---:|---:|")
    for size in (int(s) for s in args.sizes.split(",")):
        run = build_run(RunConfig("dy-reaching", "dher", epochs=1))
        fill(run, size)
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            start = time.perf_counter()
            checkpoint.save(run, 0, [], folder)
            save_s = time.perf_counter() - start
            bytes_ = (folder / checkpoint.CHECKPOINT).stat().st_size
            start = time.perf_counter()
            fresh = build_run(RunConfig("dy-reaching", "dher", epochs=1))
            build_s = time.perf_counter() - start
            start = time.perf_counter()
            checkpoint.restore(fresh, checkpoint.load(folder))
            load_s = time.perf_counter() - start
        print(f"| {size:,} | {bytes_ / 2**20:.1f} MiB | {save_s:.2f} | {load_s:.2f} (+ {build_s:.1f} to build) |")


if __name__ == "__main__":
    main()

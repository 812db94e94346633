"""Env steps per second of each task beside plain Fetch and MuJoCo's own stepping.

One process, one run, interleaved rounds (A B A B ...) so machine noise hits
every row alike; the table reports the median rate per row and its ratio to
the plain gymnasium-robotics env it builds on. Run:

    python benchmarks/bench_envs.py [--steps 3000] [--rounds 5]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import platform
import time

import gymnasium as gym
import mujoco
import numpy as np

import dherbench  # noqa: F401  (registers the tasks)

with contextlib.redirect_stderr(io.StringIO()):
    import gymnasium_robotics

gym.register_envs(gymnasium_robotics)


def env_rate(env_id: str, steps: int, stock_joints: bool = False, **kwargs) -> float:
    env = gym.make(env_id, **kwargs)
    if stock_joints:  # undo the cached joint lookup: isolates what the moving goal costs
        env.unwrapped._utils = env.unwrapped._utils._utils
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(steps, 4)).astype(np.float32)
    start = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - start)


def snake_rate(steps: int) -> float:
    env = gym.make("dherbench/DySnake-v0")
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 4, size=steps)
    start = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(int(a))
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - start)


def mujoco_rate(env_id: str, steps: int) -> float:
    """MuJoCo alone: the time inside mj_step (n_substeps = 20) during a real rollout.

    The env is driven as usual (actions, finger pinning), but only the physics
    calls are timed, so this is the floor any Fetch env step pays.
    """
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    model, data = env.model, env.data
    actions = np.random.default_rng(0).uniform(-1, 1, size=(steps, 4)).astype(np.float32)
    physics = 0.0
    for i, a in enumerate(actions):
        if i % 50 == 0:  # episodes of the paper's horizon, as in the env rows
            env.reset(seed=i)
        env._set_action(a)
        start = time.perf_counter()
        mujoco.mj_step(model, data, nstep=env.n_substeps)
        physics += time.perf_counter() - start
        env._step_callback()
    return steps / physics


ROWS = {
    "FetchReach-v4 (plain)": lambda n: env_rate("FetchReach-v4", n),
    "Dy-Reaching": lambda n: env_rate("dherbench/DyReaching-v0", n),
    "Dy-Reaching, stock joint lookup": lambda n: env_rate("dherbench/DyReaching-v0", n, stock_joints=True),
    "Dy-Circling": lambda n: env_rate("dherbench/DyCircling-v0", n),
    "MuJoCo physics only (reach model)": lambda n: mujoco_rate("FetchReach-v4", n),
    "FetchPush-v4 (plain)": lambda n: env_rate("FetchPush-v4", n),
    "Dy-Pushing": lambda n: env_rate("dherbench/DyPushing-v0", n),
    "Dy-Pushing, stock joint lookup": lambda n: env_rate("dherbench/DyPushing-v0", n, stock_joints=True),
    "MuJoCo physics only (push model)": lambda n: mujoco_rate("FetchPush-v4", n),
    "Dy-Snake": snake_rate,
}
BASE = {
    "Dy-Reaching": "FetchReach-v4 (plain)", "Dy-Circling": "FetchReach-v4 (plain)",
    "Dy-Reaching, stock joint lookup": "FetchReach-v4 (plain)",
    "Dy-Pushing, stock joint lookup": "FetchPush-v4 (plain)",
    "MuJoCo physics only (reach model)": "FetchReach-v4 (plain)",
    "Dy-Pushing": "FetchPush-v4 (plain)", "MuJoCo physics only (push model)": "FetchPush-v4 (plain)",
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    rates: dict[str, list[float]] = {name: [] for name in ROWS}
    for _ in range(args.rounds):
        for name, fn in ROWS.items():
            rates[name].append(fn(args.steps))
    median = {name: float(np.median(r)) for name, r in rates.items()}
    print(f"# {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"mujoco {mujoco.__version__}, gymnasium-robotics {gymnasium_robotics.__version__}; "
          f"{args.rounds} rounds x {args.steps} steps, median")
    print(f"| {'row':34s} | steps/s | ms/step | vs plain env | cost over plain |")
    print(f"|{'-' * 36}|--------:|--------:|-------------:|----------------:|")
    for name, rate in median.items():
        base = BASE.get(name)
        ratio = f"{rate / median[base]:.3f}" if base else "-"
        over = f"{median[base] / rate - 1:+.1%}" if base and "MuJoCo" not in name else "-"
        print(f"| {name:34s} | {rate:7.0f} | {1000 / rate:7.3f} | {ratio:>12s} | {over:>15s} |")


if __name__ == "__main__":
    main()

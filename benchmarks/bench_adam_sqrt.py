"""Why late epochs slow down, in isolation: torch's sqrt on zeros and subnormals, and FlatAdam's step on them.

(a) ``sqrt`` over 250,000 float32 values that are all normal, all zero, or all
    subnormal; the same with the CPU's flush modes on (``torch.set_flush_denormal``),
    through numpy, and raised to the smallest normal first (``clamp_min`` then
    ``sqrt_``, what ``FlatAdam.floor_sqrt`` does).
(b) One ``FlatAdam`` step of a critic-sized network (the 3 x 256 MLP of
    Dy-Reaching's critic, 137,217 values) whose second moments are 65% subnormal
    and whose gradient is zero there (dead units late in a run: after epoch 48 of
    a Dy-Circling DDPG+HER run, 58% of its optimisers' second moments and 65% of
    all their moments were subnormal): before the floor,
    with it (the default), with it and ``flush_subnormals``, with the flush alone.

Best of ``--rounds`` interleaved rounds, one torch thread; milliseconds.

    python benchmarks/bench_adam_sqrt.py [--rounds 5]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
import torch as th

from dherbench.baselines.flat_adam import FlatAdam
from dherbench.baselines.subnormals import flush_subnormals_in_steps

N = 250_000
TINY = th.finfo(th.float32).tiny


def timed(fn, repeats: int) -> float:
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats * 1e3


def sqrt_cases() -> dict:
    values = {"normal": th.rand(N) * 1e-6 + 1e-30, "zero": th.zeros(N), "subnormal": th.logspace(-39, -44, N)}
    out = th.empty(N)

    def flushed(x):
        th.set_flush_denormal(True)
        try:
            x.sqrt()
        finally:
            th.set_flush_denormal(False)

    cases = {}
    for name, x in values.items():
        as_numpy = x.numpy()
        cases[f"torch sqrt, {name}"] = lambda x=x: x.sqrt()
        cases[f"torch sqrt with the flush modes on, {name}"] = lambda x=x: flushed(x)
        cases[f"numpy sqrt, {name}"] = lambda a=as_numpy: np.sqrt(a)
        cases[f"clamp_min(tiny) then sqrt_ (the floor), {name}"] = lambda x=x: th.clamp_min(x, TINY, out=out).sqrt_()
    return cases


def critic_step(floor: bool, flush: bool):
    """A step function of a FlatAdam over a critic whose second moments are 65% subnormal, gradient zero there."""
    th.manual_seed(0)
    layers = [th.nn.Linear(20, 256), th.nn.ReLU(), th.nn.Linear(256, 256), th.nn.ReLU(), th.nn.Linear(256, 256),
              th.nn.ReLU(), th.nn.Linear(256, 1)]
    optimizer = FlatAdam(th.nn.Sequential(*layers).parameters(), lr=1e-3)
    dead = int(0.65 * optimizer._flat.numel())
    optimizer._exp_avg_sq[:dead] = th.logspace(-39, -44, dead)
    optimizer._exp_avg[:dead] = th.logspace(-39, -44, dead)
    optimizer._step.fill_(5000.0)
    optimizer._grad.normal_()
    optimizer._grad[:dead] = 0.0
    if flush:
        flush_subnormals_in_steps(optimizer)

    def step():
        FlatAdam.floor_sqrt = floor
        try:
            optimizer.step()
        finally:
            FlatAdam.floor_sqrt = True

    return step, optimizer._flat.numel()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    th.set_num_threads(1)
    cases = sqrt_cases()
    steps = {}
    settings = (("before the floor", False, False), ("the floor (default)", True, False),
                ("the floor and flush_subnormals", True, True), ("flush_subnormals alone", False, True))
    for label, floor, flush in settings:
        steps[label], size = critic_step(floor, flush)
    best: dict[str, float] = {}
    for _ in range(args.rounds):
        for name, fn in cases.items():
            best[name] = min(best.get(name, float("inf")), timed(fn, 50))
        for name, fn in steps.items():  # each optimiser keeps stepping: its dead moments stay at zero gradient
            best[name] = min(best.get(name, float("inf")), timed(fn, 50))
    print(f"# {args.rounds} interleaved rounds, best kept, one torch thread ({th.__version__}, "
          f"{th.backends.cpu.get_cpu_capability()})")
    print(f"\n(a) sqrt of {N:,} float32 values, ms\n")
    print("| values | torch sqrt | with the flush modes on | numpy sqrt | the floor (clamp_min, sqrt_) |")
    print("|---|---:|---:|---:|---:|")
    for kind in ("normal", "zero", "subnormal"):
        print(f"| {kind} | {best[f'torch sqrt, {kind}']:.3f} "
              f"| {best[f'torch sqrt with the flush modes on, {kind}']:.3f} | "
              f"{best[f'numpy sqrt, {kind}']:.3f} | {best[f'clamp_min(tiny) then sqrt_ (the floor), {kind}']:.3f} |")
    print(f"\n(b) one FlatAdam step of a critic ({size:,} values), second moments 65% subnormal, ms\n")
    print("| step | ms | / before |")
    print("|---|---:|---:|")
    before = best["before the floor"]
    for name in steps:
        print(f"| {name} | {best[name]:.3f} | {best[name] / before:.3f} |")


if __name__ == "__main__":
    main()

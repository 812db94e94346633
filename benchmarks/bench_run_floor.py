"""A paper-schedule run's epochs, early and late, against their floor: before the sqrt floor, today, and flushed.

The proxy for a whole run: epochs resumed from a real run's own checkpoints
(its optimiser moments, buffer, normaliser and random state after epoch N), so
a late epoch is timed in the state a late epoch trains in, without training
the 49 epochs before it. Each resumed epoch is trained as ``dherbench train``
trains it (``begin_epoch``, ``train_epoch``, the checkpoint written) in three
variants: "before" (``FlatAdam.floor_sqrt`` off: the optimiser step as it was
before the floor, the code that trained the committed runs), "default"
(today's), and "flushed" (today's with ``flush_subnormals``: subnormals flushed
to zero in the CPU's float modes inside every optimiser step); epoch 0 is
trained from a fresh build. Every epoch's metrics row is compared with the
stored run's row of that epoch: "same" means every non-timing column is
equal, so the variant computed the stored run's bits.

The floor is the epoch's unavoidable compute, as in ``bench_training.py``:
its updates (40 per cycle) at the cost of the same networks' forward, backward
and Adam steps in plain torch on pre-made tensors (fresh moments: no
subnormals), plus its env steps (training and test) on a bare env of the task
with random actions.

Rounds are interleaved (every epoch and variant once per round, the floor
too) and each one's fastest kept; CPU seconds (``time.process_time``) of one
torch thread. Take it on idle cores. Checkpoints: a folder holding the run's
``config.json`` and ``epochN.pkl`` copies of its ``checkpoint.pkl`` after
epoch N (``dherbench train ... --stop-after N+1`` leaves that checkpoint in the
run's folder); the stored rows are read from ``--results``.

    MUJOCO_GL=egl python benchmarks/bench_run_floor.py CHECKPOINTS [CHECKPOINTS ...] [--epochs 29,48] [--rounds 2]
        [--variants before,default]

Several checkpoint folders are timed in the same rounds, so their ratios (DHER's epoch over DDPG+HER's) come
from one run.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import pickle
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import torch as th

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_training import PhaseTimer, plain_torch_update

VARIANTS = {"before": (False, False), "default": (True, False), "flushed": (True, True)}  # (floor_sqrt, flush)


def same_bits(row: dict, stored: dict) -> bool:
    """Every non-timing column equal, as ``dherbench verify`` compares them."""
    from dherbench.experiment.verify import compare

    return not compare([stored], [row])[0]


def slow_share(model) -> tuple[float, float]:
    """Shares of the optimisers' second-moment values that are subnormal, and that are exactly zero: the
    values torch's sqrt is slow on (``flat_adam``)."""
    from dherbench.baselines.subnormals import count_subnormals

    subnormal = zero = total = 0
    for optimizer in model.optimizers():
        for state in optimizer.state_dict()["state"].values():
            subnormal += count_subnormals(state["exp_avg_sq"])
            zero += int((state["exp_avg_sq"] == 0).sum())
            total += state["exp_avg_sq"].numel()
    return subnormal / max(total, 1), zero / max(total, 1)


def epoch(saved: dict, state: dict | None, variant: str) -> dict:
    """One epoch trained as the train loop trains it; its CPU time by phase and its metrics row."""
    from dherbench.baselines.flat_adam import FlatAdam
    from dherbench.baselines.subnormals import flush_subnormals_in_steps
    from dherbench.experiment import checkpoint
    from dherbench.experiment import train as train_module
    from dherbench.experiment.config import RunConfig

    FlatAdam.floor_sqrt, flush = VARIANTS[variant]
    run = train_module.build_run(RunConfig.reproducing(saved))
    number = 0
    if state is not None:
        checkpoint.restore(run, state)
        number = state["epoch"] + 1
    share = slow_share(run.model)
    if flush:
        for optimizer in run.model.optimizers():
            flush_subnormals_in_steps(optimizer)
    timer = PhaseTimer()
    timer.t["adam"] = 0.0
    for optimizer in run.model.optimizers():
        timer.wrap(optimizer, "step", "adam")
    timer.wrap(run.model, "train", "train")
    timer.wrap(run.model.replay_buffer, "sample", "sample")
    start, wall = time.process_time(), time.perf_counter()
    try:
        train_module.begin_epoch(run, number)
        row = train_module.train_epoch(run, number)
    finally:
        timer.unwrap()  # before the checkpoint: a wrapped object does not pickle
    with tempfile.TemporaryDirectory() as tmp:
        checkpoint.save(run, number, [row], Path(tmp))
    cpu, wall = time.process_time() - start, time.perf_counter() - wall
    del run
    gc.collect()
    # the phases are wall-clock (PhaseTimer); as shares of the epoch's wall time they hold on an idle core
    return {"epoch": number, "cpu": cpu, "adam_share": timer.t["adam"] / wall, "row": row, "subnormal": share}


def floor(saved: dict, rounds: int) -> float:
    """CPU s of the epoch's updates in plain torch plus its env steps on a bare env (``bench_training``)."""
    from dherbench.environments import make_env

    effective = saved["effective"]
    task = effective["task"]
    env = make_env(task["name"], **task["parameters"])
    obs_dim = sum(int(np.prod(s.shape)) for s in env.observation_space.spaces.values())
    act_dim = int(np.prod(env.action_space.shape))
    schedule, algorithm = effective["schedule"], effective["algorithm"]
    horizon = schedule["horizon"]
    cycles = schedule["episodes_per_epoch"] // algorithm["n_envs"]
    updates = cycles * algorithm["arguments"]["gradient_steps"]
    steps = (schedule["episodes_per_epoch"] + schedule["test_episodes"]) * horizon
    step = plain_torch_update(obs_dim, act_dim, algorithm["arguments"]["batch_size"])
    actions = np.random.default_rng(0).uniform(-1, 1, (1000, act_dim)).astype(np.float32)
    env.reset(seed=0)
    best_update = best_step = float("inf")
    for _ in range(rounds):
        start = time.process_time()
        for _ in range(100):
            step()
        best_update = min(best_update, (time.process_time() - start) / 100)
        start = time.process_time()
        for i, action in enumerate(actions):
            if i % horizon == 0:
                env.reset()
            env.step(action)
        best_step = min(best_step, (time.process_time() - start) / len(actions))
    return updates * best_update + steps * best_step


def load(folder: Path, epochs: list[int], results: Path) -> dict:
    """One run's checkpoint folder: its config.json, the stored rows (read and checked as ``dherbench verify``
    does), and the checkpoints' bytes (each unpickled afresh for every use: an epoch mutates it)."""
    from dherbench.experiment import verify

    saved = json.loads((folder / "config.json").read_text())
    target = verify.load(results / "runs" / saved["run_id"])
    states = {None: None, **{n: (folder / f"epoch{n}.pkl").read_bytes() for n in epochs}}
    return {"saved": saved, "stored": list(target.rows), "states": states,
            "same_cpu": target.expected_identical, "best": {}, "floors": []}


def floor_key(saved: dict) -> str:
    """What the floor depends on: the task and its parameters, the schedule, the batch and update counts."""
    effective = saved["effective"]
    arguments = effective["algorithm"]["arguments"]
    return json.dumps([effective["task"], effective["schedule"], effective["algorithm"]["n_envs"],
                       arguments["batch_size"], arguments["gradient_steps"]], sort_keys=True, default=str)


def pool_floors(runs: list[dict]) -> None:
    """Runs whose floor is the same computation share the fastest of all their floor measurements: the floor
    is a minimum, and one run's few rounds of it drift with the host (the same floor read 28.7-33.7 CPU s
    across three runs' rounds)."""
    pooled: dict[str, list[float]] = {}
    for run in runs:
        pooled.setdefault(floor_key(run["saved"]), []).extend(run["floors"])
    for run in runs:
        run["floor_s"] = min(pooled[floor_key(run["saved"])])


def print_run(run: dict, variants: list[str], rounds: int) -> None:
    saved, stored, best = run["saved"], run["stored"], run["best"]
    floor_s = run["floor_s"]
    first = {v: best[None, v]["cpu"] for v in variants}
    reference = "before" if "before" in variants else variants[0]
    cpu = {r["epoch"]: r.get("cpu_s") for r in stored}
    print(f"# run {saved['run_id']} ({saved['task']} / {saved['method']}, seed {saved['seed']}); "
          f"{rounds} interleaved rounds, fastest kept; CPU s, one torch thread; "
          f"floor {floor_s:.2f} CPU s an epoch (fastest of every run's floor rounds with the same floor; this "
          f"run's own: {', '.join(f'{f:.2f}' for f in run['floors'])})")
    print(f"| epoch | second moments subnormal, zero | variant | CPU s | / floor | / its epoch 0 | / {reference} | "
          "Adam step share | same bits as stored |")
    print("|---:|---:|---|---:|---:|---:|---:|---:|---|")
    for key in run["states"]:
        for variant in variants:
            r, before = best[key, variant], best[key, reference]
            n = r["epoch"]
            same = same_bits(r["row"], stored[n]) if run["same_cpu"] else "n/a: made on another CPU type"
            print(f"| {n} | {r['subnormal'][0]:.1%}, {r['subnormal'][1]:.1%} | {variant} | {r['cpu']:.2f} | "
                  f"{r['cpu'] / floor_s:.3f} | {r['cpu'] / first[variant]:.3f} | {r['cpu'] / before['cpu']:.3f} | "
                  f"{r['adam_share']:.1%} | {same} |")
    stored_ratio = {n: cpu[n] / cpu[0] for n in cpu if cpu.get(n) and cpu.get(0)}
    print("\nThe stored run's own cpu_s / its epoch 0's (as it trained, beside whatever else ran): "
          + ", ".join(f"epoch {best[k, reference]['epoch']}: "
                      f"{stored_ratio.get(best[k, reference]['epoch'], float('nan')):.3f}" for k in run["states"]))
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", type=Path, nargs="+",
                        help="folders with config.json and epochN.pkl files (several: timed in the same rounds)")
    parser.add_argument("--epochs", default="29,48", help="checkpoints to resume from (the epoch after each is timed)")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--variants", default=",".join(VARIANTS), help=f"any of {', '.join(VARIANTS)}")
    parser.add_argument("--results", type=Path, default=Path("results"))
    args = parser.parse_args()
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown or not variants:
        parser.error(f"unknown variant {', '.join(unknown) or '(none)'}; choose from {', '.join(VARIANTS)}")
    th.set_num_threads(1)
    runs = [load(folder, [int(x) for x in args.epochs.split(",") if x], args.results) for folder in args.checkpoints]
    for _ in range(args.rounds):  # every run, epoch and variant once a round, each run's floor too
        for run in runs:
            run["floors"].append(floor(run["saved"], 3))
            for key, state in run["states"].items():
                for variant in variants:
                    result = epoch(run["saved"], None if state is None else pickle.loads(state), variant)
                    kept = run["best"].get((key, variant))
                    if kept is None or result["cpu"] < kept["cpu"]:
                        run["best"][key, variant] = result
    pool_floors(runs)
    for run in runs:
        print_run(run, variants, args.rounds)
    if len(runs) > 1:
        variant = "default" if "default" in variants else variants[0]
        base = runs[0]
        print(f"Each run's epochs over {base['saved']['run_id']}'s ({base['saved']['method']}), variant {variant}: "
              + "; ".join(f"{run['saved']['run_id']} ({run['saved']['method']}): "
                          + ", ".join(f"epoch {run['best'][k, variant]['epoch']} "
                                      f"{run['best'][k, variant]['cpu'] / base['best'][k, variant]['cpu']:.3f}"
                                      for k in run["states"])
                          for run in runs[1:]))


if __name__ == "__main__":
    main()

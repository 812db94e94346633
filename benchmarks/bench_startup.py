"""What `dherbench train` costs from the process's start to its first update, phase by phase.

Each round starts a fresh process that runs the real command line
(``dherbench train ... --stop-after 1``, through ``dherbench.cli.app``) with
timers wrapped around its phases, and ends the process at the first update.
Beside it, in the same rounds: the bare interpreter (``python -c pass``) and
``import torch`` alone, the floor every Python process that trains pays.
Times are wall seconds from the parent's ``Popen`` (so interpreter start is
in), medians over the rounds; run it on idle cores, where wall time is CPU time.

    MUJOCO_GL=egl python benchmarks/bench_startup.py [--rounds 5] [--task dy-reaching] [--method dher]
        [--against OTHER_CHECKOUT]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

# The child: the phases' end times (time.time(), to compare with the parent's start), one JSON line.
CHILD = r"""
import json, os, sys, time
marks = {}
def mark(name):
    marks.setdefault(name, time.time())
def report():
    print("MARKS " + json.dumps(marks), flush=True)
    os._exit(0)
import torch
mark("import torch")
import dherbench.cli as cli
mark("import dherbench.cli")
from dherbench.experiment import train as train_module
from dherbench.experiment import preflight
original_build, original_check = train_module.build_run, preflight.check_buildable
def check_buildable(configs):
    mark("start of the pre-flight build (command parsed)")
    original_check(configs)
    mark("pre-flight build done (model with a 1,000-row buffer)")
preflight.check_buildable = check_buildable
def build_run(config):
    mark("start of build_run")
    run = original_build(config)
    mark("build_run: envs, model, buffer")
    algo = type(run.model)
    original_train = algo.train
    def first_update(self, *args, **kwargs):
        mark("first update (after the first cycle's steps)")
        report()
    algo.train = first_update
    original_collect = algo.collect_rollouts
    def collect(self, *args, **kwargs):
        mark("start of collecting (config.json written, epoch begun)")
        return original_collect(self, *args, **kwargs)
    algo.collect_rollouts = collect
    return run
train_module.build_run = build_run
sys.argv = ["dherbench"] + json.loads(os.environ["BENCH_ARGS"])
cli.app()
"""


def child(args: list[str], env: dict, cwd: str) -> dict:
    """Run the child in ``cwd``: with ``-c`` the working directory comes first on sys.path, so a folder without
    a dherbench package leaves the choice to PYTHONPATH (``--against``) or the installed one."""
    start = time.time()
    out = subprocess.run([sys.executable, "-c", CHILD], env={**env, "BENCH_ARGS": json.dumps(args)},
                         capture_output=True, text=True, cwd=cwd)
    line = next((x for x in out.stdout.splitlines() if x.startswith("MARKS ")), None)
    if line is None:
        raise SystemExit(f"the child ended without reaching an update:\n{out.stdout}\n{out.stderr}")
    return {k: v - start for k, v in json.loads(line[6:]).items()}


def bare(code: str, env: dict) -> float:
    start = time.time()
    subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True)
    return time.time() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--task", default="dy-reaching")
    parser.add_argument("--method", default="dher")
    parser.add_argument("--against", default=None,
                        help="another checkout (e.g. a git worktree of an older commit), timed in the same rounds")
    args = parser.parse_args()
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "OMP_NUM_THREADS": "1"}
    trees = {"this checkout": env}
    if args.against:
        trees[f"{args.against}"] = {**env, "PYTHONPATH": os.path.abspath(args.against)}
    bare_samples: dict[str, list[float]] = {}
    samples: dict[str, dict[str, list[float]]] = {tree: {} for tree in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.rounds):  # interleaved: each round times everything once
            bare_samples.setdefault("python -c pass", []).append(bare("pass", env))
            bare_samples.setdefault("python -c 'import torch'", []).append(bare("import torch", env))
            for n, (tree, tree_env) in enumerate(trees.items()):
                train_args = ["train", "--task", args.task, "--method", args.method, "--seed", str(i),
                              "--results", os.path.join(tmp, f"{n}-{i}"), "--stop-after", "1"]
                for name, t in child(train_args, tree_env, tmp).items():
                    samples[tree].setdefault(name, []).append(t)
    print(f"# {sys.version.split()[0]}, {args.task} {args.method}, {args.rounds} interleaved rounds, "
          "median wall s since Popen")
    print("| process: point reached | s since start | phase s |")
    print("|---|---:|---:|")
    for name, values in bare_samples.items():
        print(f"| {name}: exit | {statistics.median(values):.3f} | |")
    for tree, marks in samples.items():
        previous = 0.0
        for name, values in marks.items():  # the train process's marks, in the order it reached them
            t = statistics.median(values)
            print(f"| dherbench train ({tree}): {name} | {t:.3f} | {t - previous:.3f} |")
            previous = t

if __name__ == "__main__":
    main()

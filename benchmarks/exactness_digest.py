"""Metrics and final-parameter digests of 15 short runs, to compare two versions of the code for exactness.

Runs every method on Dy-Reaching, DHER on Dy-Circling, HER on Dy-Pushing, TD3 and
SAC on Dy-Reaching and five methods on Dy-Snake (seed 3, 2 epochs x 10 episodes,
4 test episodes), each in this process, and writes one JSON: per configuration its
metrics rows (timings and run id dropped) and a sha256 of the saved networks and
optimiser states. Run it on two checkouts and compare the files:

    PYTHONPATH=<checkout> MUJOCO_GL=egl python benchmarks/exactness_digest.py out.json [--algo td3]

Used to hold the run-identity refactor bit-identical to the code before it
(0 of 15 configurations differ). Run TD3 and SAC (``--algo``) in a fresh process
when comparing against code older than that refactor: it shared one
``policy_kwargs`` dict between the algorithm specs, which DDPG's constructor wrote
``n_critics=1`` into, so TD3/SAC built after a DDPG run in one process had one critic.
"""

import argparse
import hashlib
import io
import json
import tempfile
import zipfile
from pathlib import Path

import pyarrow.parquet as pq
import torch as th

from dherbench.experiment import store
from dherbench.experiment.config import RunConfig
from dherbench.experiment.train import train

DROPPED = {*store.TIMING_COLUMNS, "run_id"}
CONFIGS = [dict(task="dy-reaching", method=m, velocity=0.011) for m in ("plain", "her", "dher", "herplus", "dense",
                                                                        "dense2")] + [
    dict(task="dy-circling", method="dher", velocity=0.011),
    dict(task="dy-pushing", method="her", velocity=0.011),
    dict(task="dy-reaching", method="her", velocity=0.011, algo="td3"),
    dict(task="dy-reaching", method="dher", velocity=0.011, algo="sac"),
] + [dict(task="dy-snake", method=m, hyperparameters=(("learning_starts", 100),))
     for m in ("plain", "her", "dher", "herplus", "dense")]


def digest(model_zip: Path) -> str:
    """sha256 over every tensor (and value) of the saved policy and optimiser state dicts, in key order."""
    h = hashlib.sha256()

    def walk(x):
        if isinstance(x, th.Tensor):
            h.update(x.detach().contiguous().numpy().tobytes())
        elif isinstance(x, dict):
            for k in sorted(x, key=str):
                h.update(str(k).encode())
                walk(x[k])
        elif isinstance(x, (list, tuple)):
            for v in x:
                walk(v)
        else:
            h.update(repr(x).encode())

    with zipfile.ZipFile(model_zip) as z:
        for name in sorted(n for n in z.namelist() if n.endswith(".pth")):
            walk(th.load(io.BytesIO(z.read(name)), weights_only=False))
    return h.hexdigest()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("out", type=Path)
    parser.add_argument("--algo", help="only the configurations of this algorithm")
    args = parser.parse_args()
    results, tmp = {}, Path(tempfile.mkdtemp())
    for c in CONFIGS:
        if args.algo and c.get("algo") != args.algo:
            continue
        config = RunConfig(seed=3, epochs=2, episodes_per_epoch=10, test_episodes=4, **c)
        train(config, tmp)
        folder = store.run_dir(tmp, config.resolved().run_id)
        rows = pq.read_table(folder / store.METRICS).to_pylist()
        key = json.dumps(c, sort_keys=True, default=str)
        results[key] = {"rows": [{k: v for k, v in r.items() if k not in DROPPED} for r in rows],
                        "params": digest(folder / store.MODEL)}
        print(key, results[key]["params"][:12], flush=True)
    args.out.write_text(json.dumps(results, indent=1, sort_keys=True, default=str))


if __name__ == "__main__":
    main()

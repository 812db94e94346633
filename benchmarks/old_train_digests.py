"""The training digests that tests/test_companion_semantics.py compares against, made by the code at 94a65c1.

That test checks that today's code under the old settings trains bit for bit as the code
before the companion settings did under its defaults. Training digests depend on the CPU's
float kernels (torch picks AVX2 or AVX-512 code by CPU), so each CPU type needs its own,
made by the old code on that type:

    git worktree add --detach /tmp/old 94a65c1
    cd /tmp/old && PYTHONPATH=/tmp/old python /path/to/dherbench/benchmarks/old_train_digests.py

It prints torch's CPU capability and one line per digest, in the test's form.
"""
import hashlib

import numpy as np
import torch

from dherbench.experiment import train
from dherbench.experiment.config import RunConfig

CASES = [("dy-reaching", "her"), ("dy-reaching", "dher"), ("dy-circling", "plain"), ("dy-pushing", "her")]


def train_digest(task: str, method: str, env_kwargs: dict | None = None, hyper: dict | None = None) -> str:
    """One short epoch's policy, metrics and normaliser, hashed (the test calls this too, with the old settings)."""
    c = RunConfig(task, method, epochs=1, episodes_per_epoch=4, test_episodes=2,
                  hyperparameters=tuple(sorted((hyper or {}).items())),
                  env_kwargs=tuple(sorted((env_kwargs or {}).items())))
    run = train.build_run(c)
    train.begin_epoch(run, 0)
    row = train.train_epoch(run, 0)
    h = hashlib.sha256()
    for v in run.model.policy.state_dict().values():
        h.update(v.numpy().tobytes())
    for k in ("test_success_rate", "train_success_rate", "critic_loss", "actor_loss", "q_mean", "test_final_distance"):
        h.update(np.float64(row[k]).tobytes())
    for _, rms in sorted(run.train_env.obs_rms.items()):
        h.update(rms.mean.tobytes())
        h.update(rms.var.tobytes())
    return h.hexdigest()[:16]


if __name__ == "__main__":
    print("torch CPU capability:", torch.backends.cpu.get_cpu_capability())
    for task, method in CASES:
        print(f'"train {task} {method}": "{train_digest(task, method)}",', flush=True)

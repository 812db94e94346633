"""The `dherbench train` command line that trains a stored run again, under the same id.

Policies (model.zip) are not committed, only metrics; a run trained again
from its config.json gets the same run id and, by the exact-resume design,
the same metrics, and this time keeps its policy.
"""

from __future__ import annotations

import shlex
from pathlib import Path


def train_command(config: dict, results: str | Path) -> str:
    """A shell command that trains the run ``config`` (a config.json's contents) into ``results``.

    The request is rebuilt from the stored effective configuration against today's
    defaults (``RunConfig.reproducing``), so the command gives the same run id even
    after a default has changed; ``ValueError`` where today's code cannot.
    """
    if "effective" in config:
        from .config import RunConfig

        config = RunConfig.reproducing(config).to_dict()
    args = ["dherbench", "train", "--task", str(config["task"]), "--method", str(config["method"])]
    for name, flag in (("velocity", "--velocity"), ("seed", "--seed"), ("epochs", "--epochs"),
                       ("episodes_per_epoch", "--episodes-per-epoch"), ("test_episodes", "--test-episodes"),
                       ("algo", "--algo")):
        if config.get(name) is not None:
            args += [flag, str(config[name])]
    for flag, key in (("--hp", "hyperparameters"), ("--env", "env_kwargs")):
        for name, value in sorted((config.get(key) or {}).items()):
            args += [flag, f"{name}={value!r}"]
    args += ["--results", str(results)]
    return shlex.join(args)

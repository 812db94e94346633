"""Build every distinct configuration once, before anything is written, so a bad value is one line.

A task parameter or hyperparameter of the right name but a wrong value
(``--env radius=-1``, ``--hp learning_rate=fast``) is only found when the env
or the SB3 model is built. Inside a worker that would leave a failed run folder
behind for every seed; here each distinct effective configuration (seed aside)
is built once in this process: its training env, and its algorithm with the
replay buffer capped at ``PROBE_BUFFER`` rows (a 1e6-row buffer costs seconds
to build and says nothing more). Nothing is trained and nothing is written.
"""

from __future__ import annotations

import copy
import json

from ..checks import is_integer
from .config import RunConfig, canonical

PROBE_BUFFER = 1_000


def check_buildable(configs: list[RunConfig]) -> None:
    """``ValueError`` (one line, naming the run's task and method) for the first configuration that cannot be built."""
    seen = set()
    for config in configs:
        config = config.resolved()
        effective = config.effective()
        key = json.dumps(canonical({k: v for k, v in effective.items() if k != "seed"}), sort_keys=True)
        if key in seen:
            continue
        seen.add(key)
        try:
            _build(effective, config.seed)
        except Exception as error:  # whatever the library raises, said in one line
            what = f"{config.task} / {config.method} ({config.algo})"
            detail = " ".join(str(error).split()) or type(error).__name__
            raise ValueError(f"{what} cannot be built: {type(error).__name__}: {detail}") from None


def _build(effective: dict, seed: int) -> None:
    from stable_baselines3.common.vec_env import DummyVecEnv

    from ..baselines.methods import ALGOS, REPLAYS
    from ..environments import make_env

    task, algo, replay = effective["task"], effective["algorithm"], effective["replay"]
    env = DummyVecEnv([lambda: make_env(task["name"], **task["parameters"])])
    try:
        arguments = copy.deepcopy(algo["arguments"])
        size = arguments.get("buffer_size")
        if is_integer(size, PROBE_BUFFER + 1):
            arguments["buffer_size"] = PROBE_BUFFER
        ALGOS[algo["name"]].cls(algo["policy"], env, replay_buffer_class=REPLAYS[replay["name"]].cls,
                                replay_buffer_kwargs=copy.deepcopy(replay["options"]), seed=seed, device="cpu",
                                verbose=0, **arguments)
    finally:
        env.close()

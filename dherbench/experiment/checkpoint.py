"""Checkpoints that let a killed run resume as if it had never stopped.

One file per run, ``store.CHECKPOINT``, replaced atomically after every epoch.
It holds the metrics rows so far, the networks and optimisers, the
observation normaliser, the replay buffer (only its filled rows: an unfilled
1e6-row buffer would otherwise cost hundreds of MB per epoch) and every
random state the next epoch draws from. The training envs need no state: each
epoch starts them from a seed of its own (see ``train.begin_epoch``).
"""

from __future__ import annotations

import copy
import pickle
import random
from pathlib import Path

import numpy as np
import torch as th
from stable_baselines3.common.vec_env import VecNormalize

from ..seam import sb3
from . import store


def _filled_rows(buffer) -> int:
    return buffer.buffer_size if buffer.full else buffer.pos


def buffer_state(buffer) -> dict:
    """The buffer's attributes, with every per-row array cut to its filled rows."""
    rows, size = _filled_rows(buffer), buffer.buffer_size
    state = {}
    for name, value in buffer.__getstate__().items():
        if name == "env":
            continue
        if isinstance(value, np.ndarray) and value.ndim and value.shape[0] == size:
            state[name] = ("rows", value[:rows])
        elif isinstance(value, dict) and value and all(
                isinstance(v, np.ndarray) and v.ndim and v.shape[0] == size for v in value.values()):
            state[name] = ("row_dict", {k: v[:rows] for k, v in value.items()})
        else:
            state[name] = ("value", value)
    return state


def load_buffer_state(buffer, state: dict) -> None:
    """Write a ``buffer_state`` back into a freshly built buffer of the same shape."""
    for name, (kind, value) in state.items():
        if kind == "rows":
            getattr(buffer, name)[: len(value)] = value
        elif kind == "row_dict":
            target = getattr(buffer, name)
            for k, v in value.items():
                target[k][: len(v)] = v
        else:
            setattr(buffer, name, value)


def _own_storage(value):
    """Tensors that view a larger storage, copied out: pickle writes a view's whole storage.

    ``FlatAdam`` keeps each network's parameters and moments as views of one
    flat tensor; pickled as they are, every view would carry the whole network.
    """
    if isinstance(value, th.Tensor):
        return value.clone() if value.untyped_storage().nbytes() > value.nbytes else value
    if isinstance(value, dict):
        return {k: _own_storage(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_own_storage(v) for v in value)
    return value


def save(run, epoch: int, rows: list[dict], folder: Path) -> None:
    model = run.model
    state = {
        "epoch": epoch,
        "rows": rows,
        "parameters": _own_storage(model.get_parameters()),
        "counters": sb3.counters(model),
        "action_space_rng": copy.deepcopy(model.action_space.np_random.bit_generator.state),
        "normalizer": run.train_env.obs_rms if isinstance(run.train_env, VecNormalize) else None,
        "buffer": buffer_state(model.replay_buffer),
        "rng": {"python": random.getstate(), "numpy": np.random.get_state(), "torch": th.get_rng_state()},
    }
    store.atomic_write(folder / store.CHECKPOINT, lambda tmp: tmp.write_bytes(pickle.dumps(state, protocol=5)))


def load(folder: Path) -> dict | None:
    path = folder / store.CHECKPOINT
    if not path.exists():
        return None
    return pickle.loads(path.read_bytes())


def resume_epoch(folder: Path) -> int:
    """The epoch ``train`` resumes this run from, read as it reads it: the one after the checkpoint's, 0 without one.

    The checkpoint is written before the epoch's metrics, so after a signal between the two it is
    one epoch ahead of metrics.parquet; what resumes is what it holds.
    """
    state = load(folder)
    return 0 if state is None else state["epoch"] + 1


def restore(run, state: dict) -> None:
    """Put a built run (same config) back into the checkpointed state."""
    model = run.model
    model.set_parameters(state["parameters"], exact_match=True)
    sb3.set_counters(model, state["counters"])
    model.action_space.np_random.bit_generator.state = state["action_space_rng"]
    if state["normalizer"] is not None:
        run.train_env.obs_rms = state["normalizer"]
    load_buffer_state(model.replay_buffer, state["buffer"])
    random.setstate(state["rng"]["python"])
    np.random.set_state(state["rng"]["numpy"])
    th.set_rng_state(state["rng"]["torch"])

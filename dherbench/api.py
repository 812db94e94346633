"""DHER in your own stable-baselines3 code: the public names, re-exported by ``dherbench``.

The replay buffers are SB3 ``HerReplayBuffer`` subclasses, so any SB3 off-policy
algorithm (DDPG, TD3, SAC; DQN on Dy-Snake) takes them as they are::

    from stable_baselines3 import DDPG
    from dherbench import DHERReplayBuffer

    model = DDPG("MultiInputPolicy", env, replay_buffer_class=DHERReplayBuffer,
                 replay_buffer_kwargs={"distance_threshold": 0.05})  # your task's success tolerance

SB3 passes the buffer its size, spaces, device and ``env`` itself; what goes in
``replay_buffer_kwargs`` are the task facts (``distance_threshold``: the success
tolerance, 0 on a grid; ``terminal_on_success``: episodes end on success;
``seed``: the buffer's own random stream) and the method's options
(``future_p`` for DHER, ``n_sampled_goal`` for HER and HER+). ``sb3_replay``
reads the task facts from the environment and gives both keyword arguments at
once, exactly as ``dherbench train`` builds them.

DHER works on any goal environment (``observation["achieved_goal"]``,
``observation["desired_goal"]``, ``compute_reward`` and ``info["is_success"]``),
a stock gymnasium-robotics Fetch task included. HER+ also needs each step's
``info["goal_law"]``, which only dherbench's tasks report.

This module imports torch and SB3; ``import dherbench`` loads it only when one
of these names is first used.
"""

from __future__ import annotations

from typing import Any

from .baselines.dher import DHERReplayBuffer
from .baselines.herplus import HerPlusReplayBuffer
from .baselines.methods import METHODS, REPLAYS, get_method, replay_options

__all__ = ["DHERReplayBuffer", "HerPlusReplayBuffer", "METHOD_NAMES", "reward_type", "sb3_replay"]

METHOD_NAMES: tuple[str, ...] = tuple(METHODS)
"""The six methods, as ``dherbench train --method`` and the grids name them."""


def reward_type(method: str) -> str:
    """The reward a method trains on: ``sparse``, or ``dense`` / ``dense2`` (the paper's).

    Pass it when you make one of our tasks, e.g.
    ``gym.make("dherbench/DyReaching-v0", reward_type=dherbench.reward_type("dense"))``;
    the dense rewards are defined for dherbench's tasks only.
    """
    return get_method(method).reward_type


def sb3_replay(method: str, env: Any, *, seed: int | None = None, **options: Any) -> dict[str, Any]:
    """``replay_buffer_class`` and ``replay_buffer_kwargs`` that run ``method`` in an SB3 algorithm.

    :param method: one of ``dherbench.METHOD_NAMES``: ``plain``, ``her``, ``dense``,
        ``dense2`` (no relabelling), ``herplus`` (HER+), ``dher`` (DHER).
    :param env: the environment you train on (a Gymnasium env or an SB3 VecEnv);
        its success tolerance (``distance_threshold``, default 0.01) and whether its
        episodes end on success (``terminates_on_success``, default False) are read
        from it, as ``dherbench train`` does; None takes those defaults.
    :param seed: the buffer's own random stream (DHER's match sampling); None: fresh.
    :param options: the buffer's own options, e.g. ``future_p=0.5`` for DHER or
        ``n_sampled_goal=8`` for HER; they override the defaults (the companion code's values).
    :returns: ``{"replay_buffer_class": ..., "replay_buffer_kwargs": {...}}``, to
        pass as ``DDPG("MultiInputPolicy", env, **dherbench.sb3_replay("dher", env))``.
    """
    spec = get_method(method)
    facts = {"distance_threshold": float(_env_attr(env, "distance_threshold", 0.01)),
             "terminal_on_success": bool(_env_attr(env, "terminates_on_success", False)), "seed": seed}
    task = _our_task(env)
    return {"replay_buffer_class": REPLAYS[spec.replay].cls,
            "replay_buffer_kwargs": replay_options(spec, facts, options, task.replay_defaults if task else None)}


def _our_task(env: Any):
    """The dherbench task ``env`` is (its TaskSpec, for the task's own replay defaults), or None."""
    from .environments import TASKS

    if env is None:
        return None
    if hasattr(env, "get_attr") and hasattr(env, "num_envs"):  # an SB3 VecEnv
        cls = type(env.unwrapped.envs[0].unwrapped) if hasattr(env.unwrapped, "envs") else None
    else:
        cls = type(getattr(env, "unwrapped", env))
    return next((spec for spec in TASKS.values() if spec.env_class is cls), None)


def _env_attr(env: Any, name: str, default: Any) -> Any:
    """An attribute of the innermost environment, through Gymnasium wrappers or an SB3 VecEnv."""
    if hasattr(env, "get_attr") and hasattr(env, "num_envs"):  # an SB3 VecEnv
        return env.get_attr(name, [0])[0] if env.has_attr(name) else default
    return getattr(getattr(env, "unwrapped", env), name, default)


"""What HER+ and DHER share: recomputing rewards and packing relabelled samples.

Both build raw transitions with new goals; this turns them into the batch SB3
expects (normalised like every other sample, rewards from the task itself).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.type_aliases import DictReplayBufferSamples


def task_rewards(buffer, next_obs: dict[str, np.ndarray]) -> np.ndarray:
    """The task's own ``compute_reward`` on (next achieved goal, next desired goal)."""
    n = len(next_obs["achieved_goal"])
    rewards = buffer.env.env_method(
        "compute_reward", next_obs["achieved_goal"], next_obs["desired_goal"], [{}] * n, indices=[0]
    )[0]
    return np.asarray(rewards, dtype=np.float32)


def relabelled_dones(dones: np.ndarray, rewards: np.ndarray, terminal_on_success: bool) -> np.ndarray:
    """Stored dones; plus, where the task ends on success, a relabelled success ends it too.

    Only for the sparse reward, where success is exactly reward 0.
    """
    if terminal_on_success:
        return np.maximum(dones, (rewards == 0).astype(dones.dtype))
    return dones


def to_samples(buffer, obs, next_obs, actions, rewards, dones, env=None) -> DictReplayBufferSamples:
    return DictReplayBufferSamples(
        observations={k: buffer.to_torch(v) for k, v in buffer._normalize_obs(obs, env).items()},
        actions=buffer.to_torch(actions),
        next_observations={k: buffer.to_torch(v) for k, v in buffer._normalize_obs(next_obs, env).items()},
        dones=buffer.to_torch(dones).reshape(-1, 1),
        rewards=buffer.to_torch(buffer._normalize_reward(rewards.reshape(-1, 1), env)),
    )

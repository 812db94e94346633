"""What HER+ and DHER share: rewards and done flags of transitions given new goals.

Both build raw transitions with new goals; rewards come from the task itself,
and ``FastHerReplayBuffer._pack`` turns them into the batch SB3 expects.
"""

from __future__ import annotations

import numpy as np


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

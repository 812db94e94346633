"""HER+ (paper, appendix Algorithm 2): HER for a goal whose law of motion is known.

HER relabels a transition with one future achieved goal as a *static* goal,
which a moving-goal task can never produce. HER+ instead takes that future
achieved goal as where the goal *ends*, and runs the task's law backwards to
get where the goal was at every earlier step, so the relabelled transition is
one the task could have produced. The law comes from the task itself (each
step's ``info["goal_law"]``); nothing here knows how any goal moves.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .fast_buffer import FastHerReplayBuffer
from .relabel import relabelled_dones, task_rewards, with_goals


class HerPlusReplayBuffer(FastHerReplayBuffer):
    """A HerReplayBuffer whose virtual goals follow the task's law (strategy 'future').

    Usable as ``replay_buffer_class`` by any SB3 off-policy algorithm with a goal
    environment that reports ``info["goal_law"]`` (every dherbench task does); its
    options go in ``replay_buffer_kwargs``: those of ``FastHerReplayBuffer``
    (``n_sampled_goal``, the task facts of ``contract``); ``terminal_on_success``
    marks a relabelled success as terminal.
    """

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("goal_selection_strategy", "future")
        super().__init__(*args, **kwargs)
        # one law reference per stored transition; laws are shared, immutable values
        self.laws = np.empty((self.buffer_size, self.n_envs), dtype=object)

    def add(self, obs, next_obs, action, reward, done, infos: list[dict[str, Any]]) -> None:
        for env_idx, info in enumerate(infos):
            law = info.get("goal_law")
            if law is None:
                raise KeyError("HER+ needs info['goal_law'] from the task: it relabels along the goal's law")
            self.laws[self.pos, env_idx] = law
        super().add(obs, next_obs, action, reward, done, infos)

    def relabelled_goals(self, batch_indices: np.ndarray, env_indices: np.ndarray):
        """(goal at t, goal at t+1) of a path that ends on a future achieved goal.

        With the future transition f >= t, the goal reaches ``achieved_{f+1}`` at
        step f + 1; so at step t it was ``law.backward(achieved_{f+1}, f - t + 1)``.
        """
        ep_start = self.ep_start[batch_indices, env_indices]
        ep_length = self.ep_length[batch_indices, env_indices]
        t = (batch_indices - ep_start) % self.buffer_size
        f = np.random.randint(t, ep_length)
        future = (ep_start + f) % self.buffer_size
        end = self.next_observations["achieved_goal"][future, env_indices].astype(np.float64)
        goal = np.empty_like(end)
        next_goal = np.empty_like(end)
        laws = self.laws[batch_indices, env_indices]
        for law in set(laws):
            rows = np.flatnonzero(laws == law)
            goal[rows] = law.backward(end[rows], f[rows] - t[rows] + 1)
            next_goal[rows] = law.backward(end[rows], f[rows] - t[rows])
        return goal, next_goal

    def _virtual_raw(self, batch_indices, env_indices):
        """Raw (unnormalised) relabelled transitions: obs, next_obs, actions, rewards, dones."""
        obs = {key: o[batch_indices, env_indices, :] for key, o in self.observations.items()}
        next_obs = {key: o[batch_indices, env_indices, :] for key, o in self.next_observations.items()}
        goal, next_goal = self.relabelled_goals(batch_indices, env_indices)
        stored_goal = next_obs["desired_goal"]
        with_goals(self, obs, next_obs, goal, next_goal)
        rewards = task_rewards(self, next_obs)
        dones = self.dones[batch_indices, env_indices] * (1 - self.timeouts[batch_indices, env_indices])
        dones = relabelled_dones(self, next_obs, dones, stored_goal)
        return obs, next_obs, self.actions[batch_indices, env_indices], rewards, dones

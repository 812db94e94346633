"""The learner's view of a moving goal: live, or the goal seen at reset (stock OpenAI Baselines HER).

Baselines HER's rollout worker reads the desired goal once, at reset, and
feeds that goal to the policy for the whole episode; it stores it with every
transition and its sampler recomputes every reward against it, so the learner
never observes the goal move. ``InitialGoalView`` gives a task env that view:
observations carry the reset goal and rewards are computed against it, while
``info["is_success"]`` (training success, the episode's end on a catch) stays
the task's own, on the real moving goal. ``InitialGoalTracker`` does the same
for the policy input of test episodes, whose success is read from the
unwrapped task (``experiment.train.evaluate``).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

GOAL_VIEWS = ("live", "initial")


class InitialGoalView(gym.Wrapper):
    """Observation and reward against the goal read at reset (see module docstring)."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._goal = np.array(obs["desired_goal"], copy=True)
        return self._view(obs), info

    def step(self, action):
        obs, _, terminated, truncated, info = self.env.step(action)
        view = self._view(obs)
        reward = self.env.unwrapped.compute_reward(view["achieved_goal"], view["desired_goal"], info)
        return view, float(reward), terminated, truncated, info

    def _view(self, obs: dict) -> dict:
        return {**obs, "desired_goal": self._goal.copy()}


class InitialGoalTracker:
    """The reset goal of each env of a VecEnv, for the policy input of a test rollout."""

    def __init__(self, obs: dict):
        self.goals = np.array(obs["desired_goal"], copy=True)

    def view(self, obs: dict, dones=None) -> dict:
        """``obs`` with each env's reset goal; an env just done has started a new episode at ``obs``."""
        if dones is not None and np.any(dones):
            self.goals[dones] = obs["desired_goal"][dones]
        return {**obs, "desired_goal": self.goals.copy()}

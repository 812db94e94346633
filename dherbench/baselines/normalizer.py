"""Baselines HER's observation normaliser, as a ``VecNormalize`` the rest of SB3 already knows how to use.

OpenAI Baselines HER (which the paper cites for its DDPG and DDPG+HER, and the
DHER companion code keeps) normalises the observation ``o`` and the goal ``g``
with running statistics that differ from SB3's ``VecNormalize`` in three ways:

- they are updated once per stored episode batch, from ``T x episodes``
  transitions sampled out of the new episodes by the method's own replay
  strategy, so HER's relabelled goals count (``EpisodeBatchNormalizer``);
  VecNormalize updates on every raw step, where a moving goal's height never
  varies (measured: its z std is 0.0002 after one epoch, so a relabelled goal
  5 cm off that height is clipped at +/-5);
- mean and std come from running sums (the count starts at 1, with zero sums,
  as Baselines' TensorFlow variables do), std floored at eps = 0.01;
- values are clipped to +/-200 before, and to +/-5 after, normalising.

SB3's policy also takes the achieved goal: it shares the goal's statistics
(the same object), which only desired goals update, as in Baselines.
Terminal observations stay raw in ``info`` (``unnormalize_obs`` is then the
identity), so SB3 stores them exactly rather than un-normalising clipped values.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import VecNormalize

from ..seam import sb3

GOAL_KEYS = ("achieved_goal", "desired_goal")


class SumMeanStd(RunningMeanStd):
    """Baselines HER's ``Normalizer`` statistics: mean = sum / count, std = sqrt(max(eps^2, sumsq / count - mean^2)).

    ``var`` holds the floored variance, so ``VecNormalize``'s (x - mean) /
    sqrt(var + epsilon) with epsilon 0 is Baselines' (x - mean) / std.
    """

    def __init__(self, shape: tuple[int, ...], eps: float = 0.01):
        super().__init__(shape=shape)
        self.eps = float(eps)
        self.sum = np.zeros(shape, np.float64)
        self.sumsq = np.zeros(shape, np.float64)
        self.count = 1.0  # Baselines' count variable starts at one
        self.mean = np.zeros(shape, np.float64)
        self.var = np.ones(shape, np.float64)  # std 1 until the first update, as in Baselines

    def update(self, x: np.ndarray) -> None:
        x = np.asarray(x, dtype=np.float64).reshape((-1,) + self.mean.shape)
        self.sum += x.sum(axis=0)
        self.sumsq += np.square(x).sum(axis=0)
        self.count += len(x)
        self.mean = self.sum / self.count
        self.var = np.maximum(self.eps ** 2, self.sumsq / self.count - np.square(self.mean))


class BaselinesNormalize(VecNormalize):
    """``VecNormalize`` with Baselines HER's statistics and clipping; never updated by steps (see module docstring)."""

    def __init__(self, venv, eps: float = 0.01, clip: float = 5.0, clip_obs: float = 200.0):
        super().__init__(venv, training=False, norm_obs=True, norm_reward=False, clip_obs=clip, epsilon=0.0)
        self.pre_clip = float(clip_obs)
        spaces_ = venv.observation_space.spaces
        goal_stats = SumMeanStd(spaces_["desired_goal"].shape, eps)
        self.obs_rms = {key: goal_stats if key in GOAL_KEYS else SumMeanStd(spaces_[key].shape, eps)
                        for key in self.norm_obs_keys}

    def _normalize_obs(self, obs: np.ndarray, obs_rms: RunningMeanStd) -> np.ndarray:
        return super()._normalize_obs(np.clip(obs, -self.pre_clip, self.pre_clip), obs_rms)

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self.old_obs, self.old_reward = obs, rewards
        return self.normalize_obs(obs), rewards, dones, infos  # terminal observations stay raw

    def unnormalize_obs(self, obs):
        """The identity: what SB3 un-normalises here is a terminal observation, kept raw by ``step_wait``."""
        return obs

    def update_from(self, transitions: dict) -> None:
        """One episode batch's update: observations and (possibly relabelled) desired goals."""
        for key in self.norm_obs_keys:
            if key != "achieved_goal":  # shares the desired goal's statistics
                self.obs_rms[key].update(transitions[key])


class EpisodeBatchNormalizer:
    """Mixin for an SB3 off-policy algorithm: updates a ``BaselinesNormalize`` as each episode batch is stored.

    When episodes end, as many transitions as they hold are drawn from them
    (episode uniform, step uniform, as Baselines' sampler) and handed to the
    replay buffer's ``normalizer_sample`` (its own relabelling; ``contract``).
    Does nothing under any other normaliser.
    """

    def _store_transition(self, replay_buffer, buffer_action, new_obs, reward, dones, infos) -> None:
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
        normalizer = sb3.vec_normalize_env(self)
        if not isinstance(normalizer, BaselinesNormalize):
            return
        steps = getattr(self, "_episode_steps", None)
        if steps is None or len(steps) != len(dones):
            steps = self._episode_steps = np.zeros(len(dones), dtype=np.int64)
        steps += 1
        ended = np.flatnonzero(dones)
        if len(ended) == 0:
            return
        lengths = steps[ended].copy()
        steps[ended] = 0
        n = int(lengths.sum())
        which = np.random.randint(0, len(ended), size=n)
        t = (np.random.uniform(size=n) * lengths[which]).astype(np.int64)
        rows = (replay_buffer.pos - lengths[which] + t) % replay_buffer.buffer_size
        normalizer.update_from(replay_buffer.normalizer_sample(rows, ended[which]))

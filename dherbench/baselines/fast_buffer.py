"""SB3's ``HerReplayBuffer`` with the same samples, drawn faster (exact optimisations only).

On a task whose observation holds no goal and whose episodes run to the
horizon (the Fetch tasks), every change here leaves the sampled batch
bit-for-bit what stock ``HerReplayBuffer.sample`` returns under the same
``np.random`` state (``tests/test_exactness.py`` checks it against stock SB3 as
the oracle). Where the observation holds the goal or a success ends the
episode (Dy-Snake), the virtual part departs from stock on purpose: its
observations are rebuilt for the new goal and a relabelled success is done
(``relabel``). The exact speed-ups:

- **valid indices cached.** Stock ``sample`` runs ``np.flatnonzero(ep_length > 0)``
  over the whole ``(buffer_size, n_envs)`` array for every batch: O(buffer) per
  batch, ~2 ms at 1e6 transitions. ``ep_length`` only changes in ``add`` (an
  episode ends or an old one is overwritten), so the array is recomputed at
  most once per ``add`` between samples (once per cycle, not once per batch),
  and drawn from with the very same ``np.random.choice`` call.
- **one normalisation and one tensor per key.** Stock sampling normalises the
  real and the virtual part separately (each through ``VecNormalize.normalize_obs``,
  which deep-copies the dict first) and concatenates tensors. Here the raw
  numpy parts are concatenated first and normalised once with the same
  element-wise function; element-wise results do not depend on the batch they
  sit in.
- **no info-dict array unless asked for.** Stock ``__init__`` builds a
  ``(buffer_size, n_envs)`` object array of empty dicts even with
  ``copy_info_dict=False``, when nothing reads it (2e6 dicts at 1e6: ~0.2 GB
  that every checkpoint would pickle). With ``copy_info_dict=False`` the
  constructor is SB3's less that array (``seam.sb3.init_her_buffer_without_infos``;
  building it cost ~0.8 CPU-s at every run's start).

Not exact, hence off by default: ``float32_storage=True`` stores float64
observations (the Fetch tasks') as float32, halving the buffer's largest
arrays (about 130 MB less at 1e6 transitions on Dy-Reaching); the normalised
observations then differ in the last float32 bits from the default's, so runs
are no longer bit-identical to the float64-stored ones.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize
from stable_baselines3.her.goal_selection_strategy import GoalSelectionStrategy

from ..seam import sb3
from .contract import TaskFacts
from .relabel import relabelled_dones, with_goals

Raw = tuple  # (obs dict, next_obs dict, actions, rewards (n,), dones (n,)), unnormalised numpy


class DiscardedInfos:
    """Stands in for the info-dict array when ``copy_info_dict`` is False: writes vanish.

    Item assignment is accepted (so checkpoints written by the stock buffer,
    which hold the info rows, still load) and reading gives empty dicts.
    """

    def __setitem__(self, key, value) -> None:
        pass

    def __getitem__(self, key):
        return np.array([{}], dtype=object)

    def __len__(self) -> int:
        return 0


class FastHerReplayBuffer(TaskFacts, HerReplayBuffer):
    """``HerReplayBuffer`` with exact speed-ups (see module docstring).

    Takes SB3's arguments plus ``float32_storage`` and the task facts of
    ``contract``: ``terminal_on_success`` sets the done flag of a relabelled
    success as HER+ and DHER do (``relabel.relabelled_dones``).
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space,
        action_space,
        env,
        device="auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        n_sampled_goal: int = 4,
        goal_selection_strategy: GoalSelectionStrategy | str = "future",
        copy_info_dict: bool = False,
        float32_storage: bool = False,
        distance_threshold: float = 0.01,
        terminal_on_success: bool = False,
        seed: int | None = None,
    ):
        if copy_info_dict:
            super().__init__(buffer_size, observation_space, action_space, env, device=device, n_envs=n_envs,
                             optimize_memory_usage=optimize_memory_usage,
                             handle_timeout_termination=handle_timeout_termination, n_sampled_goal=n_sampled_goal,
                             goal_selection_strategy=goal_selection_strategy, copy_info_dict=True)
        else:  # SB3's constructor without the info-dict array it would build and we would drop
            sb3.init_her_buffer_without_infos(self, buffer_size, observation_space, action_space, env, device, n_envs,
                                              optimize_memory_usage, handle_timeout_termination, n_sampled_goal,
                                              goal_selection_strategy)
            self.infos = DiscardedInfos()
        self._keep_task_facts(distance_threshold, terminal_on_success, seed)
        self.float32_storage = bool(float32_storage)
        if self.float32_storage:  # inexact option (module docstring)
            for store in (self.observations, self.next_observations):
                for key, array in store.items():
                    if array.dtype == np.float64:
                        store[key] = np.zeros(array.shape, dtype=np.float32)
        self._valid = None

    # valid-index cache -------------------------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        state["_valid"] = None  # derived; rebuilt after a restore writes ep_length in place
        return state

    def add(self, obs, next_obs, action, reward, done, infos) -> None:
        self._valid = None
        super().add(obs, next_obs, action, reward, done, infos)

    def _compute_episode_length(self, env_idx: int) -> None:
        self._valid = None
        super()._compute_episode_length(env_idx)

    def valid_indices(self) -> np.ndarray:
        """``np.flatnonzero(self.ep_length > 0)``, recomputed only after ``ep_length`` changed."""
        if self._valid is None:
            self._valid = np.flatnonzero(self.ep_length > 0)
        return self._valid

    def _draw(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Stock sampling's draw of n valid (batch, env) indices: same RNG call, same result."""
        valid = self.valid_indices()
        if len(valid) == 0:
            raise RuntimeError("Unable to sample before the end of the first episode")
        sampled = np.random.choice(valid, size=n, replace=True)
        return np.unravel_index(sampled, self.ep_length.shape)

    # raw parts -----------------------------------------------------------------
    def _real_raw(self, batch_indices, env_indices) -> Raw:
        obs = {k: o[batch_indices, env_indices, :] for k, o in self.observations.items()}
        next_obs = {k: o[batch_indices, env_indices, :] for k, o in self.next_observations.items()}
        dones = self.dones[batch_indices, env_indices] * (1 - self.timeouts[batch_indices, env_indices])
        return obs, next_obs, self.actions[batch_indices, env_indices], self.rewards[batch_indices, env_indices], dones

    def _virtual_raw(self, batch_indices, env_indices) -> Raw:
        """Stock HER's virtual transitions ('future' etc.), unnormalised; observations rebuilt for the
        new goal and done flags by ``relabel`` (both as stock where the task keeps no goal in its
        observation and does not end on success: the Fetch tasks)."""
        obs = {k: o[batch_indices, env_indices, :] for k, o in self.observations.items()}
        next_obs = {k: o[batch_indices, env_indices, :] for k, o in self.next_observations.items()}
        if self.copy_info_dict:
            infos = copy.deepcopy(self.infos[batch_indices, env_indices])
        else:
            infos = [{} for _ in range(len(batch_indices))]
        new_goals = sb3.sample_her_goals(self, batch_indices, env_indices)
        stored_goal = next_obs["desired_goal"]
        with_goals(self, obs, next_obs, new_goals, new_goals)
        rewards = self.env.env_method("compute_reward", next_obs["achieved_goal"], obs["desired_goal"], infos,
                                      indices=[0])[0].astype(np.float32)
        dones = self.dones[batch_indices, env_indices] * (1 - self.timeouts[batch_indices, env_indices])
        dones = relabelled_dones(self, next_obs, dones, stored_goal)
        return obs, next_obs, self.actions[batch_indices, env_indices], rewards, dones

    def normalizer_sample(self, batch_indices, env_indices) -> dict:
        """Stored raw observations, a ``her_ratio`` share of goals relabelled by HER's strategy
        (Baselines HER's normaliser samples its update this way; DHER's companion code too)."""
        obs = {k: np.array(v[batch_indices, env_indices]) for k, v in self.observations.items()}
        relabel = np.random.uniform(size=len(batch_indices)) < self.her_ratio
        if relabel.any():
            obs["desired_goal"][relabel] = sb3.sample_her_goals(self, batch_indices[relabel], env_indices[relabel])
        return obs

    # packing -------------------------------------------------------------------
    @staticmethod
    def _normalize_dict(obs: dict, env) -> dict:
        """``env.normalize_obs(obs)`` without its deep copy (obs holds fresh arrays)."""
        if env is None:
            return obs
        if isinstance(env, VecNormalize) and isinstance(env.obs_rms, dict):
            if not env.norm_obs:
                return obs
            out = dict(obs)
            for key in env.norm_obs_keys:
                out[key] = sb3.normalize_with(env, obs[key], env.obs_rms[key]).astype(np.float32)
            return out
        return env.normalize_obs(obs)

    def _pack(self, parts: list[Raw], env=None) -> DictReplayBufferSamples:
        """Concatenate raw parts, normalise once, one tensor per key (values as stock's per-part path)."""
        def cat(arrays):
            return np.concatenate(arrays) if len(arrays) > 1 else np.array(arrays[0], copy=True)

        keys = parts[0][0].keys()
        obs = self._normalize_dict({k: cat([p[0][k] for p in parts]) for k in keys}, env)
        next_obs = self._normalize_dict({k: cat([p[1][k] for p in parts]) for k in keys}, env)
        actions = cat([p[2] for p in parts])
        rewards = sb3.normalize_reward(self, cat([np.asarray(p[3]).reshape(-1, 1) for p in parts]), env)
        dones = cat([np.asarray(p[4]).reshape(-1) for p in parts])
        return DictReplayBufferSamples(
            observations={k: th.as_tensor(v, device=self.device) for k, v in obs.items()},
            actions=th.as_tensor(actions, device=self.device),
            next_observations={k: th.as_tensor(v, device=self.device) for k, v in next_obs.items()},
            dones=th.as_tensor(dones, device=self.device).reshape(-1, 1),
            rewards=th.as_tensor(np.ascontiguousarray(rewards), device=self.device),
        )

    # sampling ------------------------------------------------------------------
    def sample(self, batch_size: int, env: VecNormalize | None = None) -> DictReplayBufferSamples:
        batch_indices, env_indices = self._draw(batch_size)
        nb_virtual = int(self.her_ratio * batch_size)
        virtual_b, real_b = np.split(batch_indices, [nb_virtual])
        virtual_e, real_e = np.split(env_indices, [nb_virtual])
        real = self._real_raw(real_b, real_e)
        virtual = self._virtual_raw(virtual_b, virtual_e)
        return self._pack([real, virtual], env)

"""DHER (paper, Algorithm 1): assemble successes from two failed episodes.

When an achieved goal of failed episode i at step p meets a desired goal of
failed episode j at step q (within the success tolerance), the stretch of
episode i that led there, read with episode j's goal trajectory, is an
experience of *catching a moving goal*, which no single failed episode holds.

``DHERReplayBuffer`` owns storage and sampling; the geometry lives in a match
index, updated when the episodes that end together are stored and when the
circular buffer overwrites one (``SEARCHES``):

- ``search="exact"`` (default, the paper's Algorithm 1: "Search another E_j
  (i != j) in E where g_ac_{i,p} = g_de_{j,q}", E the failed episodes, goals equal
  within eps): ``dher_search.MatchIndex``, every such pair;
- ``search="companion"``: ``companion_search.CompanionMatchIndex``, the companion
  DDPG buffer's goals keyed by two-decimal strings, one entry per key, last
  writer wins (mengf1/DHER, ``dher/dher/ddpg_dher/dher_replay_buffer.py``,
  ``store_episode``).

Both searches feed the same sampling, so the two settings differ only in which
matches exist. Sampling follows the companion code (mengf1/DHER,
``dher/dher/ddpg_dher/dher_sample.py``):

- a share ``future_p * (1 - recent success rate)`` of each batch is assembled,
  the rest are plain stored transitions (no HER relabelling alongside);
- for a match (i, p, j, q), a back-off s is uniform in {0, ..., min(p, q)};
  the transition is episode i's at step p - s, its goal episode j's desired
  goal at q - s and its next goal episode j's at q - s + 1; the reward is
  recomputed with the task's ``compute_reward``.

This is ``assembly="algorithm1"``, named for the paper's Algorithm 1, whose
matches and goal windows it uses; but Algorithm 1 stores each assembled window
whole in the replay buffer (lines 17-21) and samples minibatches uniformly
from it (line 25). One transition per match at a uniform back-off, in a batch
share drawn afresh for every batch, is the companion's sampling scheme, and it
is the one shipped. The companion code's DQN version
(``dqn_dher/dher_sample.py``) assembles differently, and is offered as
``assembly="companion"`` (the default on Dy-Snake, ``methods``):

- every batch keeps all ``batch_size`` stored transitions, and
  ``segments_per_batch`` (default: the batch size, as the companion's) assembled
  segments are *appended* to it (no success discount, ``future_p`` unused);
- a segment is the up to ``segment_length`` (8) consecutive steps of episode i
  that end at the match, each read with episode j's goals at the same back-off,
  so its last transition is the catch (reward 0, done) and the earlier ones are
  scored by the task's own reward.

On a grid (the task's tolerance is 0) the exact search matches equal cells;
either assembly draws from whichever search the buffer keeps. Every
assembled observation is rebuilt for its new goal and every done flag follows
``relabel.relabelled_dones``.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
from stable_baselines3.common.type_aliases import DictReplayBufferSamples

from ..checks import check_integer
from ..seam import sb3
from .companion_search import CompanionMatchIndex
from .dher_search import MatchIndex
from .fast_buffer import FastHerReplayBuffer
from .relabel import relabelled_dones, task_rewards, with_goals

ASSEMBLIES = ("algorithm1", "companion")
# The match search, by name (the first is the default), each building its index from
# (goal_dim, eps, max_matches, seed); module docstring.
SEARCHES = {
    "exact": lambda goal_dim, eps, max_matches, seed: MatchIndex(goal_dim, eps, max_matches=max_matches, seed=seed),
    "companion": lambda goal_dim, eps, max_matches, seed: CompanionMatchIndex(goal_dim),
}


class DHERReplayBuffer(FastHerReplayBuffer):
    """Replay buffer with DHER's experience assembly, for any SB3 off-policy algorithm.

    An SB3 user passes ``replay_buffer_class=DHERReplayBuffer`` and, in
    ``replay_buffer_kwargs``, the task facts (``contract``) and any option below;
    SB3 supplies the size, spaces, device and ``env``.

    :param distance_threshold: the task's success tolerance (0 on a grid); two goals
        match when they are at most this far apart.
    :param terminal_on_success: mark an assembled success as terminal (tasks whose
        episodes end on success, e.g. Dy-Snake).
    :param seed: seed of the match index's own generator (which matches it keeps past ``max_matches``).
    :param future_p: the companion code's assembled share before the success discount.
    :param success_window: episodes over which the recent success rate is taken.
    :param max_matches: bound on stored matches (a uniform sample is kept past it).
    :param assembly: "algorithm1" (named for the paper's algorithm; sampled as the companion's DDPG
        samples, one transition per match replacing part of the batch) or "companion" (the
        companion DQN's segments, appended); module docstring.
    :param segment_length: steps per companion segment (at most; fewer near an episode's start).
    :param segments_per_batch: companion segments appended to each batch; None: the batch size.
    :param search: "exact" (the paper's Algorithm 1: every pair of failed episodes within the
        tolerance) or "companion" (the companion DDPG buffer's keyed dicts; ``max_matches`` and
        the tolerance unused); module docstring.
    """

    # options with named values, checked when a run is resolved (``methods.split_replay_options``)
    OPTION_CHOICES = {"assembly": ASSEMBLIES, "search": tuple(SEARCHES)}

    def __init__(
        self,
        *args,
        future_p: float = 0.8,
        success_window: int = 100,
        max_matches: int = 1_000_000,
        assembly: str = "algorithm1",
        segment_length: int = 8,
        segments_per_batch: int | None = None,
        search: str = "exact",
        **kwargs,
    ):
        kwargs.setdefault("n_sampled_goal", 4)  # unused: DHER replaces HER's sampling
        super().__init__(*args, **kwargs)
        if not 0.0 <= future_p <= 1.0:
            raise ValueError(f"future_p must be in [0, 1], got {future_p}")
        if assembly not in ASSEMBLIES:
            raise ValueError(f"assembly must be one of {', '.join(ASSEMBLIES)}, got {assembly!r}")
        if search not in SEARCHES:
            raise ValueError(f"search must be one of {', '.join(SEARCHES)}, got {search!r}")
        check_integer("segment_length", segment_length)
        if segments_per_batch is not None:  # None: the batch size, as the companion's
            check_integer("segments_per_batch", segments_per_batch, 0)
        self.future_p = float(future_p)
        self.assembly = assembly
        self.segment_length = int(segment_length)
        self.segments_per_batch = None if segments_per_batch is None else int(segments_per_batch)
        goal_dim = self.obs_shape["desired_goal"][0]
        self.search = search
        self.index = SEARCHES[search](goal_dim, self.distance_threshold, max_matches,
                                      0 if self.seed is None else self.seed)
        self.recent_success = deque(maxlen=int(success_window))
        # episode bookkeeping: which episode id each stored transition belongs to
        self.slot_episode = np.full((self.buffer_size, self.n_envs), -1, dtype=np.int64)
        self.episodes: dict[int, tuple[int, int, int]] = {}  # id -> (start, env, length)
        self._current_id = np.arange(self.n_envs, dtype=np.int64)
        self._next_id = self.n_envs
        self._current_success = np.zeros(self.n_envs, dtype=bool)
        self.assembled_drawn = 0
        self.samples_drawn = 0
        self._ep_table = None  # episode id -> (start, env) as arrays; derived from self.episodes

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        state["_ep_table"] = None  # derived; rebuilt from self.episodes after a restore
        return state

    def _episode_table(self) -> np.ndarray:
        """(capacity, 2) int64: row id holds (start, env) of episode id (stale rows for dropped ids)."""
        if self._ep_table is None:
            table = np.zeros((max(self._next_id, 16), 2), dtype=np.int64)
            for episode_id, (start, env_idx, _) in self.episodes.items():
                table[episode_id] = (start, env_idx)
            self._ep_table = table
        return self._ep_table

    # storage -----------------------------------------------------------------
    def add(self, obs, next_obs, action, reward, done, infos: list[dict[str, Any]]) -> None:
        for env_idx in range(self.n_envs):
            old = int(self.slot_episode[self.pos, env_idx])
            if old >= 0 and old in self.episodes:  # the circular buffer is overwriting it
                del self.episodes[old]
                self.index.remove_episode(old)
            self.slot_episode[self.pos, env_idx] = self._current_id[env_idx]
            self._current_success[env_idx] |= bool(infos[env_idx].get("is_success", False))
        start = sb3.current_episode_starts(self).copy()
        super().add(obs, next_obs, action, reward, done, infos)
        ended = [self._end_episode(int(env_idx), int(start[env_idx])) for env_idx in np.flatnonzero(done)]
        if ended:  # the episodes that end together, indexed as one batch (the companion's store_episode)
            self.index.add_episodes(ended)

    def _end_episode(self, env_idx: int, start: int) -> tuple:
        """Record an ended episode; (episode_id, next achieved goals, next desired goals, failed) to index."""
        length = int(self.ep_length[start, env_idx])
        episode_id = int(self._current_id[env_idx])
        positions = (start + np.arange(length)) % self.buffer_size
        success = bool(self._current_success[env_idx])
        self.episodes[episode_id] = (start, env_idx, length)
        if self._ep_table is not None:
            if episode_id >= len(self._ep_table):
                grown = np.zeros((2 * (episode_id + 1), 2), dtype=np.int64)
                grown[: len(self._ep_table)] = self._ep_table
                self._ep_table = grown
            self._ep_table[episode_id] = (start, env_idx)
        self.recent_success.append(success)
        self._current_id[env_idx] = self._next_id
        self._next_id += 1
        self._current_success[env_idx] = False
        return (episode_id, self.next_observations["achieved_goal"][positions, env_idx],
                self.next_observations["desired_goal"][positions, env_idx], not success)

    @property
    def recent_success_rate(self) -> float:
        return float(np.mean(self.recent_success)) if self.recent_success else 0.0

    def pop_assembled_fraction(self) -> float:
        """Share of the transitions sampled since the last call that were assembled."""
        fraction = self.assembled_drawn / self.samples_drawn if self.samples_drawn else 0.0
        self.assembled_drawn = self.samples_drawn = 0
        return fraction

    def epoch_metrics(self) -> dict[str, float]:
        """Matches held and found so far, and the assembled share of the batches drawn since the last call."""
        return {"dher_matches": int(len(self.index)), "dher_matches_found": int(self.index.total_found),
                "dher_assembled_fraction": float(self.pop_assembled_fraction())}

    # sampling ----------------------------------------------------------------
    def sample(self, batch_size: int, env=None) -> DictReplayBufferSamples:
        if self.assembly == "companion":
            return self._sample_companion(batch_size, env)
        matches = self.index.matches
        n_assembled = int(self.future_p * (1.0 - self.recent_success_rate) * batch_size) if len(matches) else 0
        self.samples_drawn += batch_size
        self.assembled_drawn += n_assembled
        real = self._real_raw(*self._draw(batch_size - n_assembled))
        if n_assembled == 0:
            return self._pack([real], env)
        rows = matches[np.random.randint(len(matches), size=n_assembled)]
        return self._pack([real, self.assemble(rows)], env)

    def assemble(self, rows: np.ndarray):
        """Raw (unnormalised) assembled transitions for match rows (i, p, j, q).

        Returns (obs, next_obs, actions, rewards, dones) as numpy arrays.
        """
        rows = np.asarray(rows, dtype=np.int64).reshape(-1, 4)
        table = self._episode_table()
        ep_i, ep_j = table[rows[:, 0]], table[rows[:, 2]]  # (start, env) of each side's episode
        p, q = rows[:, 1], rows[:, 3]
        s = np.random.randint(0, np.minimum(p, q) + 1)
        pos_i, env_i = (ep_i[:, 0] + p - s) % self.buffer_size, ep_i[:, 1]
        pos_j, env_j = (ep_j[:, 0] + q - s) % self.buffer_size, ep_j[:, 1]
        return self._transitions(pos_i, env_i, pos_j, env_j)

    def _transitions(self, pos_i, env_i, pos_j, env_j):
        """Raw transitions: episode i's at (pos_i, env_i), read with episode j's goals at (pos_j, env_j)."""
        obs = {k: v[pos_i, env_i].copy() for k, v in self.observations.items()}
        next_obs = {k: v[pos_i, env_i].copy() for k, v in self.next_observations.items()}
        stored_goal = next_obs["desired_goal"]
        with_goals(self, obs, next_obs,
                   self.observations["desired_goal"][pos_j, env_j].copy(),  # episode j at q - s
                   self.next_observations["desired_goal"][pos_j, env_j].copy())  # and at q - s + 1
        rewards = task_rewards(self, next_obs)
        dones = self.dones[pos_i, env_i] * (1 - self.timeouts[pos_i, env_i])
        dones = relabelled_dones(self, next_obs, dones, stored_goal)
        return obs, next_obs, self.actions[pos_i, env_i], rewards, dones

    # the companion code's DQN assembly -------------------------------------------
    def _sample_companion(self, batch_size: int, env=None) -> DictReplayBufferSamples:
        """``batch_size`` stored transitions, then the assembled segments appended."""
        real = self._real_raw(*self._draw(batch_size))
        matches = self.index.matches
        n_segments = batch_size if self.segments_per_batch is None else self.segments_per_batch
        if len(matches) == 0 or n_segments == 0:
            self.samples_drawn += batch_size
            return self._pack([real], env)
        rows = matches[np.random.randint(len(matches), size=n_segments)]
        segments = self.assemble_segments(rows)
        n_assembled = len(segments[3])
        self.samples_drawn += batch_size + n_assembled
        self.assembled_drawn += n_assembled
        return self._pack([real, segments], env)

    def assemble_segments(self, rows: np.ndarray):
        """Raw companion segments for match rows (i, p, j, q), one after the other.

        Row (i, p, j, q) gives k = min(segment_length, p + 1, q + 1) transitions:
        episode i's at steps p - k + 1 .. p, read with episode j's goals at
        q - k + 1 .. q, so the last one reaches j's goal (the match).
        """
        rows = np.asarray(rows, dtype=np.int64).reshape(-1, 4)
        table = self._episode_table()
        p, q = rows[:, 1], rows[:, 3]
        lengths = np.minimum(self.segment_length, np.minimum(p, q) + 1)
        segment = np.repeat(np.arange(len(rows)), lengths)
        ends = np.cumsum(lengths)
        back = ends[segment] - 1 - np.arange(int(ends[-1]) if len(ends) else 0)  # k-1 .. 0 within each segment
        ep_i, ep_j = table[rows[segment, 0]], table[rows[segment, 2]]
        pos_i = (ep_i[:, 0] + p[segment] - back) % self.buffer_size
        pos_j = (ep_j[:, 0] + q[segment] - back) % self.buffer_size
        return self._transitions(pos_i, ep_i[:, 1], pos_j, ep_j[:, 1])

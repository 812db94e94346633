"""DHER's match search as the companion code's DDPG buffer keeps it: three keyed dicts, last writer wins.

The paper's Algorithm 1 searches every failed episode for an achieved goal equal (within eps) to another failed
episode's desired goal; ``dher_search.MatchIndex`` does exactly that. The code that produced the paper's curves
(mengf1/DHER, ``dher/dher/ddpg_dher/dher_replay_buffer.py``, ``ReplayBuffer.store_episode``, and
``dher_sample.py``, ``search_memory``) keeps something much narrower, and this module keeps the same thing, so
that a run can ask what the narrower search does to DHER's results (``DHERReplayBuffer(search="companion")``):

- Every next-step achieved and desired goal of every stored episode (successful ones too) is keyed by its
  coordinates printed with two decimals, ``"%.2f,%.2f,%.2f"``: a cell of 1 cm, so two goals in one cell may be
  up to eps * sqrt(3) apart, and two goals 1 mm apart across a cell border never meet. The companion's rollout
  holds goals as float32, so they are rounded to float32 before printing.
- Three dicts map a key to one entry each: ``achieved`` and ``desired`` to (episode, step), ``cells`` (the
  companion's ``inter_hash``) to a match (i, p, j, q). Storing a batch of episodes (the episodes that end
  together, the companion's ``rollout_batch_size``) first writes all their goals into ``achieved`` and
  ``desired``, in episode then step order, so a later step overwrites an earlier one in the same cell; then,
  for each of their steps, an achieved goal whose cell holds another episode's desired goal writes
  (i, p, that entry) into ``cells``, and a desired goal whose cell holds another episode's achieved goal writes
  (that entry, j, q), each replacing whatever match the cell held. So a cell keeps at most one match, the
  latest.
- Forgetting an overwritten episode deletes, step by step, its ``achieved`` / ``desired`` entry where it is
  still the cell's entry, and the cell's match only where that same entry is the match's achieved (or desired)
  side. A match naming the episode survives when its cell has since been rewritten in ``achieved`` (or
  ``desired``) by another episode.
- The matches drawn are the values of ``cells`` whose desired-side episode failed (``search_memory``'s filter;
  the achieved side may be a success), in the dict's order.

One difference is forced by the buffers, not chosen: the companion's entries name buffer slots, so a match that
survives its episode's overwrite is read from whatever episode fills that slot next. This buffer is a circular
array of transitions with no slots, so such a match stays in ``cells`` (where the companion keeps it) but is not
drawn. At the companion's schedule (5,000 episodes into a buffer of 1e6 transitions) no episode is ever
overwritten, so it never arises there.
"""

from __future__ import annotations

import operator

import numpy as np

__all__ = ["CompanionMatchIndex", "companion_keys"]

_EMPTY_ROWS = np.empty((0, 4), dtype=np.int64)


def companion_keys(goals) -> list[str]:
    """The companion's dict key of each goal (a row): its float32 coordinates printed with two decimals,
    comma-separated (``"%.2f,%.2f,%.2f"`` for the Fetch tasks' 3-d goals)."""
    goals = np.asarray(goals, dtype=np.float32)
    if goals.ndim != 2:
        raise ValueError(f"goals must have shape (T, goal_dim), got {goals.shape}")
    form = ",".join(["%.2f"] * goals.shape[1])
    return [form % tuple(row) for row in goals.tolist()]


class CompanionMatchIndex:
    """The companion DDPG buffer's three dicts over the stored episodes (module docstring).

    Keeps the interface of ``MatchIndex`` that ``DHERReplayBuffer`` uses: :meth:`add_episodes` for the
    episodes that end together, :meth:`remove_episode` when the buffer overwrites one, :attr:`matches` (the
    rows drawn from), ``len()`` and ``total_found`` (every match written into ``cells``, overwritten ones
    included). Episode ids are unique non-negative ints that are never reused.
    """

    def __init__(self, goal_dim: int):
        goal_dim = operator.index(goal_dim)
        if goal_dim < 1:
            raise ValueError(f"goal_dim must be >= 1, got {goal_dim}")
        self.goal_dim = goal_dim
        self.achieved: dict[str, tuple[int, int]] = {}
        self.desired: dict[str, tuple[int, int]] = {}
        self.cells: dict[str, tuple[int, int, int, int]] = {}  # the companion's inter_hash
        self._goals: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # stored episode -> its float32 goals
        self._failed: dict[int, bool] = {}
        self.total_found = 0
        self._rows: np.ndarray | None = None  # the drawable rows, rebuilt after a change

    # -- queries ---------------------------------------------------------------
    @property
    def matches(self) -> np.ndarray:
        """(M, 4) int64 rows (i, p, j, q) of ``cells`` whose desired-side episode j failed and whose two
        episodes are still stored, in ``cells``' order. Read-only; valid until the next change."""
        if self._rows is None:
            stored, failed = self._goals, self._failed
            rows = [m for m in self.cells.values() if m[0] in stored and failed.get(m[2], False)]
            self._rows = np.array(rows, dtype=np.int64).reshape(-1, 4) if rows else _EMPTY_ROWS.copy()
            self._rows.flags.writeable = False
        return self._rows

    def __len__(self) -> int:
        return len(self.matches)

    def __contains__(self, episode_id) -> bool:
        return episode_id in self._goals

    # -- updates ---------------------------------------------------------------
    def add_episodes(self, episodes) -> int:
        """Store episodes that ended together, as ``store_episode`` stores a batch (module docstring).

        ``episodes``: (episode_id, achieved, desired, failed) each, with (T, goal_dim) next-step goals.
        Returns the number of matches written into ``cells``.
        """
        batch = []
        for episode_id, achieved, desired, failed in episodes:
            episode_id = operator.index(episode_id)
            if episode_id < 0:
                raise ValueError(f"episode_id must be >= 0, got {episode_id}")
            if episode_id in self._goals or any(episode_id == e for e, *_ in batch):
                raise ValueError(f"episode {episode_id} is already stored")
            achieved, desired = self._checked(achieved), self._checked(desired)
            if achieved.shape != desired.shape:
                raise ValueError(f"achieved {achieved.shape} and desired {desired.shape} must have the same shape")
            batch.append((episode_id, achieved, desired, bool(failed)))
        keyed = []
        for episode_id, achieved, desired, failed in batch:
            self._goals[episode_id] = (achieved, desired)
            self._failed[episode_id] = failed
            a_keys, d_keys = companion_keys(achieved), companion_keys(desired)
            for t, (a_key, d_key) in enumerate(zip(a_keys, d_keys)):
                self.achieved[a_key] = (episode_id, t)
                self.desired[d_key] = (episode_id, t)
            keyed.append((episode_id, a_keys, d_keys))
        found = 0
        for episode_id, a_keys, d_keys in keyed:
            for t, (a_key, d_key) in enumerate(zip(a_keys, d_keys)):
                other = self.desired.get(a_key)
                if other is not None and other[0] != episode_id:
                    self.cells[a_key] = (episode_id, t, *other)
                    found += 1
                other = self.achieved.get(d_key)
                if other is not None and other[0] != episode_id:
                    self.cells[d_key] = (*other, episode_id, t)
                    found += 1
        self.total_found += found
        self._rows = None
        return found

    def remove_episode(self, episode_id) -> int:
        """Forget an overwritten episode by the companion's rule (module docstring); unknown ids are a no-op.
        Returns the number of matches deleted from ``cells``."""
        goals = self._goals.pop(episode_id, None)
        if goals is None:
            return 0
        del self._failed[episode_id]
        deleted = 0
        for t, (a_key, d_key) in enumerate(zip(*map(companion_keys, goals))):
            if self.achieved.get(a_key) == (episode_id, t):
                del self.achieved[a_key]
                match = self.cells.get(a_key)
                if match is not None and match[:2] == (episode_id, t):
                    del self.cells[a_key]
                    deleted += 1
            if self.desired.get(d_key) == (episode_id, t):
                del self.desired[d_key]
                match = self.cells.get(d_key)
                if match is not None and match[2:] == (episode_id, t):
                    del self.cells[d_key]
                    deleted += 1
        self._rows = None
        return deleted

    def _checked(self, goals) -> np.ndarray:
        goals = np.asarray(goals)
        if goals.ndim != 2 or goals.shape[1] != self.goal_dim:
            raise ValueError(f"goals must have shape (T, {self.goal_dim}), got {goals.shape}")
        if not np.isfinite(goals).all():
            raise ValueError("goals must be finite")
        return np.array(goals, dtype=np.float32)  # a copy, as the companion's rollout holds them

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_rows"] = None  # derived from the dicts
        return state

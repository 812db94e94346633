"""Exact search for DHER's goal matches.

DHER (Fang et al., ICLR 2019) assembles a successful experience from two
failed episodes i and j when an achieved goal of i at step p comes within eps
of a desired goal of j at step q. The companion code found such pairs by
hashing goals rounded to 2 decimals, which (a) misses pairs that straddle a
rounding border, (b) accepts pairs up to 0.01*sqrt(3) apart in 3-d (for
the paper's eps = 0.01) and (c) keeps only the last writer per cell. Here the search is exact: every pair
that the project's success rule accepts is found, and no other.

The rule is ``is_success(goal_distance(a, b), eps)`` from
:mod:`dherbench.environments.rewards`, i.e. ``norm(a - b) <= eps`` in float64,
so a transition DHER assembles as a success is one the task rewards as such.
Spatial structures (a KD-tree, a hash of eps-sized cells) only propose
candidates, with a slightly inflated radius; the rule itself decides
membership, so float rounding at distance == eps agrees with the reward.

* :func:`find_matches` is the batch search over a whole set of episodes.
* :class:`MatchIndex` is the incremental version a replay buffer keeps: it
  indexes each failed episode as it is stored and forgets it when overwritten.
"""

from __future__ import annotations

import itertools
import math
import operator

import numpy as np

from dherbench.environments.rewards import check_positive, goal_distance, is_success

__all__ = ["find_matches", "MatchIndex"]

# Candidate searches use eps * (1 + _REL_SLACK) + _ABS_SLACK. The relative part
# covers rounding in the norm (~1e-16 relative) and in cell division; the
# absolute part covers differences below 2**-537 ~ 1.7e-162, whose squares
# underflow to 0 so the rule calls them distance 0 whatever eps is.
_REL_SLACK = 1e-9
_ABS_SLACK = 1e-161
# Cell coordinates floor(x / cell) must be exact to well under _REL_SLACK of
# a cell; float64 gives that while |x / cell| <= 2**20.
_MAX_CELL_COORD = 2.0**20
# With eps == 0, coordinates below this are all bucketed together: two distinct
# doubles closer than 2**-537 (distance 0 by the rule) are both below it.
_TINY = 1e-140

_EMPTY_ROWS = np.empty((0, 4), dtype=np.int64)
_EMPTY_INT = np.empty(0, dtype=np.int64)


def _check_eps(eps) -> float:
    try:
        return check_positive("eps", eps, allow_zero=True)
    except (TypeError, ValueError):
        raise ValueError(f"eps must be a finite number >= 0, got {eps!r}") from None


def _sorted_unique(values: np.ndarray) -> np.ndarray:
    """np.unique for 1-d ints by sorting (numpy 2's hash-based unique is slower here)."""
    values = np.sort(values)
    if len(values) > 1:
        values = values[np.concatenate([[True], values[1:] != values[:-1]])]
    return values


def _sort_unique(rows: np.ndarray) -> np.ndarray:
    """Rows sorted lexicographically with duplicates removed."""
    if len(rows) == 0:
        return _EMPTY_ROWS.copy()
    rows = rows[np.lexsort(rows.T[::-1])]
    keep = np.ones(len(rows), dtype=bool)
    keep[1:] = np.any(rows[1:] != rows[:-1], axis=1)
    return np.ascontiguousarray(rows[keep], dtype=np.int64)


def find_matches(achieved, desired, failed, eps) -> np.ndarray:
    """All rows (i, p, j, q) with goal_distance(achieved[i, p], desired[j, q]) <= eps.

    ``achieved`` and ``desired`` are (episodes, steps, goal_dim) arrays of the
    next-step achieved and desired goals, ``failed`` a bool (episodes,) mask.
    Only pairs of two different failed episodes count (i != j): a successful
    episode needs no assembling, and i == j is plain HER.

    Returns an int64 (M, 4) array sorted lexicographically, without duplicates.
    KD-trees over the failed episodes' achieved and desired goals enumerate the
    candidate pairs within a slightly inflated radius, at a cost that grows with
    the number of pairs found rather than with the square of the number of goals;
    the project's rule then decides each candidate.
    """
    eps = _check_eps(eps)
    achieved = np.asarray(achieved, dtype=np.float64)
    desired = np.asarray(desired, dtype=np.float64)
    failed = np.asarray(failed)
    if achieved.ndim != 3:
        raise ValueError(f"achieved must have shape (episodes, steps, goal_dim), got {achieved.shape}")
    if desired.shape != achieved.shape:
        raise ValueError(f"desired must have the shape of achieved {achieved.shape}, got {desired.shape}")
    if failed.dtype != np.bool_ or failed.shape != achieved.shape[:1]:
        raise ValueError(
            f"failed must be a bool array of shape {achieved.shape[:1]}, got {failed.dtype} {failed.shape}"
        )
    n_episodes, steps, dim = achieved.shape
    if n_episodes == 0 or steps == 0:
        return _EMPTY_ROWS.copy()
    if dim == 0:
        raise ValueError("goal_dim must be >= 1")
    if not (np.isfinite(achieved).all() and np.isfinite(desired).all()):
        raise ValueError("achieved and desired goals must be finite")

    episodes = np.flatnonzero(failed)
    if len(episodes) < 2:
        return _EMPTY_ROWS.copy()
    ach = achieved[episodes].reshape(-1, dim)
    des = desired[episodes].reshape(-1, dim)
    radius = eps * (1.0 + _REL_SLACK) + _ABS_SLACK * math.sqrt(dim)
    from scipy.spatial import cKDTree  # here: scipy.spatial costs ~0.6 s to import, and training never calls this

    pairs = cKDTree(ach).sparse_distance_matrix(cKDTree(des), radius, p=2.0, output_type="ndarray")
    a = pairs["i"].astype(np.int64)
    d = pairs["j"].astype(np.int64)
    other = a // steps != d // steps
    a, d = a[other], d[other]
    hit = is_success(goal_distance(ach[a], des[d]), eps)
    a, d = a[hit], d[hit]
    if len(ach) * len(des) < 2**63:
        # Flat indices grow with (i, p) and (j, q), so sorting one int64 code
        # per pair gives lexicographic row order, much faster than a 4-key lexsort.
        code = _sorted_unique(a * len(des) + d)
        a, d = np.divmod(code, len(des))
        return np.stack([episodes[a // steps], a % steps, episodes[d // steps], d % steps], axis=1)
    rows = np.stack([episodes[a // steps], a % steps, episodes[d // steps], d % steps], axis=1)
    return _sort_unique(rows)


class _PointHash:
    """One kind of goal (achieved or desired) of the indexed episodes, by cell.

    eps > 0: cells of side eps (times 1 + 1e-9), so a point within eps of a
    query lies in one of the 3^d cells around the query's cell. eps == 0: the
    key is the coordinates themselves (only equal points match). Keys are a
    linear hash of the integer cell (or of the float bits) into 64 bits, so a
    neighbouring cell's key is the cell's key plus the offset's key; two cells
    that collide only add candidates, which the exact rule then rejects.

    Buckets are a plain dict key -> list of slots; a slot indexes the point
    arrays (coordinates, episode id, step). Freed slots are reused, so storage
    follows the number of indexed points, not the number ever added.
    """

    def __init__(self, dim: int, eps: float):
        self.dim = dim
        self.eps = eps
        self.cell = eps * (1.0 + _REL_SLACK) + _ABS_SLACK if eps > 0 else 0.0
        mix = np.random.default_rng(0x0D4E5).integers(1, 2**63, size=dim, dtype=np.uint64)
        self.mult = mix * np.uint64(2) + np.uint64(1)  # odd 64-bit multipliers
        if eps > 0:
            offsets = np.array(list(itertools.product((-1, 0, 1), repeat=dim)), dtype=np.int64)
            self.offset_keys = self._mix(offsets.view(np.uint64))
        else:
            self.offset_keys = np.zeros(1, dtype=np.uint64)
        self.buckets: dict[int, list[int]] = {}
        self.points = np.empty((0, dim), dtype=np.float64)
        self.episode = np.empty(0, dtype=np.int64)
        self.step = np.empty(0, dtype=np.int64)
        self.free: list[int] = []
        self.used = 0  # slots ever handed out (high-water mark)

    def _mix(self, words: np.ndarray) -> np.ndarray:
        return (words * self.mult).sum(axis=1, dtype=np.uint64)

    def keys(self, points: np.ndarray) -> np.ndarray:
        if self.eps > 0:
            cells = np.floor(points / self.cell)
            if len(cells) and np.abs(cells).max() > _MAX_CELL_COORD:
                raise ValueError(f"goal coordinates must lie within {_MAX_CELL_COORD:.0f} * eps of the origin")
            return self._mix(cells.astype(np.int64).view(np.uint64))
        exact = np.where(np.abs(points) < _TINY, 0.0, points)  # also folds -0.0 into 0.0
        return self._mix(np.ascontiguousarray(exact).view(np.uint64))

    def insert(self, episode_id: int, points: np.ndarray, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(points)
        take = min(n, len(self.free))
        reused = self.free[len(self.free) - take :]
        del self.free[len(self.free) - take :]
        fresh = list(range(self.used, self.used + n - take))
        self.used += n - take
        if self.used > len(self.points):
            cap = max(2 * len(self.points), self.used, 64)
            self.points = np.concatenate([self.points, np.zeros((cap - len(self.points), self.dim))])
            self.episode = np.concatenate([self.episode, np.full(cap - len(self.episode), -1, np.int64)])
            self.step = np.concatenate([self.step, np.full(cap - len(self.step), -1, np.int64)])
        slots = np.array(reused + fresh, dtype=np.int64)
        self.points[slots] = points
        self.episode[slots] = episode_id
        self.step[slots] = np.arange(n)
        buckets = self.buckets
        for key, slot in zip(keys.tolist(), slots.tolist()):
            bucket = buckets.get(key)
            if bucket is None:
                buckets[key] = [slot]
            else:
                bucket.append(slot)
        return slots, keys

    def remove(self, slots: np.ndarray, keys: np.ndarray) -> None:
        buckets = self.buckets
        for key, slot in zip(keys.tolist(), slots.tolist()):
            bucket = buckets[key]
            bucket.remove(slot)
            if not bucket:
                del buckets[key]
        self.episode[slots] = -1
        self.free.extend(slots.tolist())

    def candidates(self, query_keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(query row, slot) pairs for the points in the cells around each query, each once."""
        if not self.buckets or len(query_keys) == 0:
            return _EMPTY_INT, _EMPTY_INT
        n_off = len(self.offset_keys)
        around = (query_keys[:, None] + self.offset_keys[None, :]).ravel()
        cells, which = np.unique(around, return_inverse=True)
        bucket_list = list(map(self.buckets.get, cells.tolist(), itertools.repeat(())))
        sizes = np.fromiter(map(len, bucket_list), dtype=np.int64, count=len(bucket_list))
        owner = np.repeat(np.arange(len(query_keys), dtype=np.int64), n_off)
        hit = sizes[which] > 0
        if not hit.any():
            return _EMPTY_INT, _EMPTY_INT
        # Each (query, bucket) once, even if two of its neighbour cells share a key.
        visit = _sorted_unique(owner[hit] * len(cells) + which[hit])
        owner, which = visit // len(cells), visit % len(cells)
        flat = np.fromiter(itertools.chain.from_iterable(bucket_list), dtype=np.int64, count=int(sizes.sum()))
        starts = np.cumsum(sizes) - sizes
        count = sizes[which]
        first = np.repeat(starts[which] - (np.cumsum(count) - count), count)
        slots = flat[first + np.arange(count.sum())]
        return np.repeat(owner, count), slots


def _check_goals(name: str, goals, dim: int) -> np.ndarray:
    goals = np.asarray(goals, dtype=np.float64)
    if goals.ndim != 2 or goals.shape[1] != dim:
        raise ValueError(f"{name} must have shape (T, {dim}), got {goals.shape}")
    if not np.isfinite(goals).all():
        raise ValueError(f"{name} goals must be finite")
    return np.ascontiguousarray(goals)


class MatchIndex:
    """Incremental DHER match search over the failed episodes a replay buffer holds.

    The buffer calls :meth:`add_episode` for each stored episode and
    :meth:`remove_episode` when it overwrites one; :attr:`matches` holds the
    current rows (episode_i, p, episode_j, q) with
    goal_distance(achieved_i[p], desired_j[q]) <= eps, i != j, both failed.
    Episode ids are unique non-negative ints that are never reused.

    Each failed episode's goals go into two spatial hashes (achieved, desired)
    with cells of side eps, so adding one looks only at the 3^d cells around
    each of its goals: its cost follows the number of nearby goals and matches,
    not the number stored (``candidates_examined`` counts distance evaluations).

    Bound: at most ``max_matches`` rows are stored. Every row found gets an
    independent uniform priority from the index's own
    ``np.random.Generator(seed)`` and the index keeps rows of lowest priority
    (bottom-k reservoir sampling): the stored rows are always exactly the
    current matches whose priority is below a threshold, so every current
    match is stored with the same chance, however early or late it was found.
    Without removals that is a uniform sample of all rows found; when an add
    would exceed max_matches, rows are evicted (highest priority first) down to
    max_matches - max_matches // 64, so the O(max_matches) partition this takes
    runs once per ~max_matches/64 admitted rows rather than on every add
    (bounds below 64 are kept exactly full).
    A dropped row cannot come back, so the threshold stays below the lowest
    priority of any dropped row that names a still-indexed episode: after
    removals fewer than max_matches rows may be stored, and once the episodes
    of the dropped rows are all removed the index fills up to the bound again. ``total_found`` counts every row
    ever found, ``dropped_by_bound`` those the bound discarded (on arrival or
    evicted later). Everything is deterministic given the seed and the
    sequence of calls, and survives pickling.

    Rows live in one preallocated (capacity, 4) int64 array; removal finds an
    episode's rows with a boolean mask (O(stored rows)) and fills the holes
    with the last rows.
    """

    def __init__(self, goal_dim: int, eps: float, max_matches: int = 1_000_000, seed=0):
        goal_dim = operator.index(goal_dim)
        if goal_dim < 1:
            raise ValueError(f"goal_dim must be >= 1, got {goal_dim}")
        max_matches = operator.index(max_matches)
        if max_matches < 0:
            raise ValueError(f"max_matches must be >= 0, got {max_matches}")
        self.goal_dim = goal_dim
        self.eps = _check_eps(eps)
        self.max_matches = max_matches
        self._rng = np.random.default_rng(seed)
        self._achieved = _PointHash(goal_dim, self.eps)
        self._desired = _PointHash(goal_dim, self.eps)
        self._episodes: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
        self._rows = np.empty((0, 4), dtype=np.int64)
        self._priority = np.empty(0, dtype=np.float64)
        self._n = 0
        # Indexed (failed) episode ids, sorted, and per episode the lowest
        # priority of a dropped row naming it; their minimum sets the threshold.
        self._ids = np.empty(0, dtype=np.int64)
        self._drop_min = np.empty(0, dtype=np.float64)
        self.total_found = 0
        self.dropped_by_bound = 0
        self.candidates_examined = 0

    # -- queries ---------------------------------------------------------------
    @property
    def matches(self) -> np.ndarray:
        """(M, 4) int64 rows (episode_i, p, episode_j, q), in no particular order.

        A read-only view of the index's storage, valid until the next
        add_episode/remove_episode (copy it to keep it).
        """
        view = self._rows[: self._n].view()
        view.flags.writeable = False
        return view

    def __len__(self) -> int:
        return self._n

    def __contains__(self, episode_id) -> bool:
        return episode_id in self._episodes

    # -- updates ---------------------------------------------------------------
    def add_episode(self, episode_id, achieved, desired, failed) -> int:
        """Index a failed episode and record its matches with every indexed one.

        ``achieved``/``desired`` are its (T, goal_dim) next-step goals; T may
        differ between episodes. Both directions are searched: its achieved
        goals against the others' desired ones and its desired goals against
        the others' achieved ones. A successful episode is not indexed
        (nothing to assemble) and returns 0. Returns the number of new matches
        found, including any the bound then drops.
        """
        episode_id = operator.index(episode_id)
        if episode_id < 0:
            raise ValueError(f"episode_id must be >= 0, got {episode_id}")
        if episode_id in self._episodes:
            raise ValueError(f"episode {episode_id} is already indexed")
        achieved = _check_goals("achieved", achieved, self.goal_dim)
        desired = _check_goals("desired", desired, self.goal_dim)
        if achieved.shape != desired.shape:
            raise ValueError(f"achieved {achieved.shape} and desired {desired.shape} must have the same shape")
        if not bool(failed):
            return 0
        ach, des = self._achieved, self._desired
        # Both hashes share one key function; computing the keys first means a
        # rejected episode (coordinates too far out) leaves the index untouched.
        a_keys, d_keys = ach.keys(achieved), ach.keys(desired)
        # Its achieved goals vs the others' desired goals: rows (self, t, j, q).
        qa, sa = des.candidates(a_keys)
        # Its desired goals vs the others' achieved goals: rows (i, p, self, t).
        qd, sd = ach.candidates(d_keys)
        self.candidates_examined += len(sa) + len(sd)
        hit_a = is_success(goal_distance(achieved[qa], des.points[sa]), self.eps)
        hit_d = is_success(goal_distance(ach.points[sd], desired[qd]), self.eps)
        qa, sa, qd, sd = qa[hit_a], sa[hit_a], qd[hit_d], sd[hit_d]
        new = np.concatenate(
            [
                np.stack([np.full(len(qa), episode_id), qa, des.episode[sa], des.step[sa]], axis=1),
                np.stack([ach.episode[sd], ach.step[sd], np.full(len(qd), episode_id), qd], axis=1),
            ]
        ).astype(np.int64)
        new = _sort_unique(new)
        a_entry, d_entry = ach.insert(episode_id, achieved, a_keys), des.insert(episode_id, desired, d_keys)
        self._episodes[episode_id] = (*a_entry, *d_entry)  # (slots, keys) per hash
        at = int(np.searchsorted(self._ids, episode_id))
        self._ids = np.insert(self._ids, at, episode_id)
        self._drop_min = np.insert(self._drop_min, at, math.inf)
        self._store(new)
        return len(new)

    def add_episodes(self, episodes) -> int:
        """:meth:`add_episode` for each (episode_id, achieved, desired, failed) in turn (episodes that ended
        together, in the buffer's order); the number of new matches found."""
        return sum(self.add_episode(*episode) for episode in episodes)

    def remove_episode(self, episode_id) -> int:
        """Forget an overwritten episode: its goals and every row naming it.

        Unknown ids (never added, successful, or already removed) are a no-op.
        Returns the number of stored rows dropped.
        """
        record = self._episodes.pop(episode_id, None)
        if record is None:
            return 0
        a_slots, a_keys, d_slots, d_keys = record
        self._achieved.remove(a_slots, a_keys)
        self._desired.remove(d_slots, d_keys)
        at = int(np.searchsorted(self._ids, episode_id))
        self._ids = np.delete(self._ids, at)
        self._drop_min = np.delete(self._drop_min, at)
        rows = self._rows[: self._n]
        dead = np.flatnonzero((rows[:, 0] == episode_id) | (rows[:, 2] == episode_id))
        self._delete(dead)
        return len(dead)

    # -- storage and the bound -------------------------------------------------
    def _threshold(self) -> float:
        """Rows with priority <= this are admitted.

        Just below the lowest priority of a dropped row that names an indexed
        episode: every current match up to it is stored, so admitting new rows
        up to it keeps the sample uniform.
        """
        if self.max_matches == 0:
            return -math.inf
        low = float(self._drop_min.min()) if len(self._drop_min) else math.inf
        return low if low == math.inf else float(np.nextafter(low, -math.inf))

    def _record_drops(self, rows: np.ndarray, priority: np.ndarray) -> None:
        self.dropped_by_bound += len(rows)
        if len(rows):
            at = np.searchsorted(self._ids, np.concatenate([rows[:, 0], rows[:, 2]]))
            np.minimum.at(self._drop_min, at, np.concatenate([priority, priority]))

    def _delete(self, dead: np.ndarray) -> None:
        """Remove rows at the sorted positions ``dead``, moving the last rows into the holes."""
        if len(dead) == 0:
            return
        n = self._n
        keep_n = n - len(dead)
        holes = dead[dead < keep_n]
        tail = np.ones(len(dead), dtype=bool)
        tail[dead[dead >= keep_n] - keep_n] = False
        movers = keep_n + np.flatnonzero(tail)
        self._rows[holes] = self._rows[movers]
        self._priority[holes] = self._priority[movers]
        self._n = keep_n

    def _store(self, new: np.ndarray) -> None:
        """Append new rows that pass the threshold, then evict down to the bound."""
        m = len(new)
        self.total_found += m
        if m == 0:
            return
        priority = self._rng.random(m)  # drawn for every row, so the stream is reproducible
        admit = priority <= self._threshold()
        if not admit.all():
            self._record_drops(new[~admit], priority[~admit])
            new, priority = new[admit], priority[admit]
            m = len(new)
            if m == 0:
                return
        n = self._n
        if n + m > len(self._rows):
            cap = max(2 * len(self._rows), n + m, 64)
            rows = np.empty((cap, 4), dtype=np.int64)
            rows[:n] = self._rows[:n]
            prio = np.empty(cap, dtype=np.float64)
            prio[:n] = self._priority[:n]
            self._rows, self._priority = rows, prio
        self._rows[n : n + m] = new
        self._priority[n : n + m] = priority
        self._n = n = n + m
        if n > self.max_matches:
            # Evict down to max_matches minus a little headroom, so the O(n)
            # partition runs once per ~max_matches/64 admitted rows, not per add.
            k = self.max_matches - self.max_matches // 64
            prio = self._priority[:n]
            kth = np.partition(prio, k - 1)[k - 1]
            evict = np.flatnonzero(prio > kth)
            if len(evict) < n - k:  # ties at the k-th priority (practically never)
                tied = np.flatnonzero(prio == kth)
                evict = np.sort(np.concatenate([evict, tied[len(tied) - (n - k - len(evict)) :]]))
            self._record_drops(self._rows[evict], prio[evict])
            self._delete(evict)

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_rows"] = self._rows[: self._n].copy()  # no spare capacity in checkpoints
        state["_priority"] = self._priority[: self._n].copy()
        return state

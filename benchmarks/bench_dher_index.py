"""Benchmark DHER's match search on reaching-like data (a script, not a test).

Compares, at 100, 1k, 10k and 20k stored episodes (T = 50, 3-d goals,
eps = 0.01):

* ``MatchIndex.add_episode``: cost per episode of indexing one more failed
  episode and finding all its new matches (mean over the last inserts before
  the size is reached), with the default bound of 1e6 stored matches;
* ``find_matches``: the batch KD-tree search over all N episodes, per episode;
* brute force: one new episode against every stored goal (both directions),
  and the full O(N^2) batch where that is feasible;
* the companion code's rounded-key hashing (re-implemented here only for the
  comparison): goals rounded to 2 decimals, a dict from cell to its last
  writer. Its per-episode cost, and against the exact matches how many it
  misses (straddling a rounding border, or overwritten by a later writer in
  the same cell) and how many it wrongly accepts (same cell, > eps apart).

Episodes: the gripper (achieved goal) random-walks from near a start point,
the desired goal moves on a straight line in the table plane at 0.011 per
step, like the paper's Dynamic Reaching. Timings are single-threaded wall
clock with the garbage collector off. Run: python benchmarks/bench_dher_index.py
(optionally with other sizes as arguments; ~2.5 minutes on 2 slow cores).
"""

from __future__ import annotations

import gc
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dherbench.baselines.dher_search import MatchIndex, find_matches
from dherbench.environments.rewards import goal_distance, is_success

SIZES = tuple(int(s) for s in sys.argv[1:]) or (100, 1_000, 10_000, 20_000)
T, DIM, EPS = 50, 3, 0.01
START = np.array([1.34, 0.75, 0.53])  # Fetch gripper's initial position
TIMED_INSERTS = 100  # add_episode cost = mean over the last inserts before each size
BRUTE_PROBES = 1
BRUTE_BATCH_MAX_PAIRS = 3e7  # (N*T)^2 goal pairs the full brute force may evaluate


def reaching_episodes(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    gripper0 = START + rng.uniform(-0.1, 0.1, (n, 1, DIM))
    achieved = gripper0 + np.cumsum(rng.normal(0.0, 0.03, (n, T, DIM)), axis=1)
    goal0 = START + rng.uniform(-0.15, 0.15, (n, 1, DIM))
    angle = rng.uniform(0.0, 2 * np.pi, n)
    velocity = 0.011 * np.stack([np.cos(angle), np.sin(angle), np.zeros(n)], axis=1)[:, None, :]
    desired = goal0 + velocity * np.arange(1, T + 1)[None, :, None]
    failed = ~is_success(goal_distance(achieved[:, -1], desired[:, -1]), EPS)
    return achieved, desired, failed


def brute_add(achieved_new, desired_new, achieved, desired, failed, chunk=2_000):
    """One new failed episode against every stored failed one, O(N * T^2)."""
    count = 0
    for lo in range(0, len(achieved), chunk):
        f = failed[lo : lo + chunk]
        a = achieved[lo : lo + chunk][f].reshape(-1, DIM)
        d = desired[lo : lo + chunk][f].reshape(-1, DIM)
        count += int(is_success(goal_distance(achieved_new[:, None, :], d[None, :, :]), EPS).sum())
        count += int(is_success(goal_distance(a[:, None, :], desired_new[None, :, :]), EPS).sum())
    return count


def brute_batch(achieved, desired, failed):
    a = achieved[failed].reshape(-1, DIM)
    d = desired[failed].reshape(-1, DIM)
    ep = np.repeat(np.arange(failed.sum()), T)
    count = 0
    for lo in range(0, len(a), 500):
        hit = is_success(goal_distance(a[lo : lo + 500, None, :], d[None, :, :]), EPS)
        hit &= ep[lo : lo + 500, None] != ep[None, :]
        count += int(hit.sum())
    return count


class RoundedHash:
    """The companion code's search: cells = goals rounded to 2 decimals, last writer wins."""

    def __init__(self):
        self.achieved: dict[tuple, tuple[int, int]] = {}
        self.desired: dict[tuple, tuple[int, int]] = {}

    def add_episode(self, e, achieved, desired):
        found = []
        a_keys = [tuple(k) for k in np.round(achieved, 2).tolist()]
        d_keys = [tuple(k) for k in np.round(desired, 2).tolist()]
        for p, key in enumerate(a_keys):
            hit = self.desired.get(key)
            if hit is not None:
                found.append((e, p, *hit))
        for q, key in enumerate(d_keys):
            hit = self.achieved.get(key)
            if hit is not None:
                found.append((*hit, e, q))
        for p, key in enumerate(a_keys):
            self.achieved[key] = (e, p)
        for q, key in enumerate(d_keys):
            self.desired[key] = (e, q)
        return found


def rounded_batch(achieved, desired, failed):
    """Original batch semantics: dict rounded achieved goal -> last writer, look up each desired goal."""
    cell: dict[tuple, tuple[int, int]] = {}
    for i in np.flatnonzero(failed).tolist():
        for p, key in enumerate(map(tuple, np.round(achieved[i], 2).tolist())):
            cell[key] = (i, p)
    rows = []
    for j in np.flatnonzero(failed).tolist():
        for q, key in enumerate(map(tuple, np.round(desired[j], 2).tolist())):
            hit = cell.get(key)
            if hit is not None and hit[0] != j:
                rows.append((*hit, j, q))
    return np.array(rows, dtype=np.int64).reshape(-1, 4)


def main():
    gc.disable()  # no collector pauses inside the timed sections (nothing here makes cycles)
    t_start = time.perf_counter()
    n_max = max(SIZES)
    achieved, desired, failed = reaching_episodes(n_max + BRUTE_PROBES)
    probes = range(n_max, n_max + BRUTE_PROBES)
    probes = [p for p in probes if failed[p]] or [n_max]
    print(f"{n_max} episodes, T={T}, {DIM}-d goals, eps={EPS}: {failed[:n_max].mean():.1%} failed", flush=True)

    rounded_batch(achieved[:3], desired[:3], failed[:3])  # warm up before timing
    index = MatchIndex(DIM, EPS)  # default bound: 1e6 stored matches
    rounded = RoundedHash()
    results = []
    stored = 0
    for n in SIZES:
        timed_from = n - min(TIMED_INSERTS, n - stored)
        t_index = t_round = 0.0
        for e in range(stored, n):
            if e == timed_from:
                found0, examined0 = index.total_found, index.candidates_examined
            t0 = time.perf_counter()
            index.add_episode(e, achieved[e], desired[e], failed[e])
            t1 = time.perf_counter()
            if failed[e]:
                rounded.add_episode(e, achieved[e], desired[e])
            t2 = time.perf_counter()
            if e >= timed_from:
                t_index += t1 - t0
                t_round += t2 - t1
        stored = n
        timed = n - timed_from

        a, d, f = achieved[:n], desired[:n], failed[:n]
        t0 = time.perf_counter()
        true = find_matches(a, d, f, EPS)
        t_find = time.perf_counter() - t0
        assert index.total_found == len(true), (index.total_found, len(true))

        t0 = time.perf_counter()
        for p in probes:
            brute_add(achieved[p], desired[p], a, d, f)
        t_brute = (time.perf_counter() - t0) / len(probes)
        n_goals = f.sum() * T
        t_brute_batch = None
        if n_goals**2 <= BRUTE_BATCH_MAX_PAIRS:
            t0 = time.perf_counter()
            assert brute_batch(a, d, f) == len(true)
            t_brute_batch = (time.perf_counter() - t0) / n

        t0 = time.perf_counter()
        found = rounded_batch(a, d, f)
        t_round_batch = (time.perf_counter() - t0) / n
        dist = goal_distance(a[found[:, 0], found[:, 1]], d[found[:, 2], found[:, 3]])
        correct = int(is_success(dist, EPS).sum())
        same_cell = np.all(
            np.round(a[true[:, 0], true[:, 1]], 2) == np.round(d[true[:, 2], true[:, 3]], 2), axis=1
        )
        results.append(
            dict(
                n=n,
                true=len(true),
                stored=len(index),
                index_ms=1e3 * t_index / timed,
                find_ms=1e3 * t_find / n,
                brute_ms=1e3 * t_brute,
                brute_batch_ms=None if t_brute_batch is None else 1e3 * t_brute_batch,
                round_ms=1e3 * t_round / timed,
                round_batch_ms=1e3 * t_round_batch,
                round_found=len(found),
                missed=len(true) - correct,
                missed_border=int((~same_cell).sum()),
                wrong=len(found) - correct,
                new_per_add=(index.total_found - found0) / timed,
                examined_per_add=(index.candidates_examined - examined0) / timed,
            )
        )
        print(f"  N={n}: done ({time.perf_counter() - t_start:.0f} s)", flush=True)

    print()
    print("cost per episode in ms: 'add' = one more episode at N stored (mean of the last inserts);")
    print("'batch' = search over all N episodes / N. new/add, cand/add: matches and distance evaluations per add")
    head = (
        f"{'N':>6} {'true matches':>13} {'stored':>8} {'new/add':>8} {'cand/add':>8} | {'index add':>9} "
        f"{'find batch':>10} {'brute add':>9} {'brute batch':>11} | {'round add':>9} {'round batch':>11}"
    )
    print(head)
    print("-" * len(head))
    for r in results:
        bb = "-" if r["brute_batch_ms"] is None else f"{r['brute_batch_ms']:.2f}"
        print(
            f"{r['n']:>6} {r['true']:>13,} {r['stored']:>8,} {r['new_per_add']:>8.0f} {r['examined_per_add']:>8.0f} | "
            f"{r['index_ms']:>9.2f} {r['find_ms']:>10.2f} "
            f"{r['brute_ms']:>9.1f} {bb:>11} | {r['round_ms']:>9.3f} {r['round_batch_ms']:>11.3f}"
        )
    print()
    print("rounded-key hashing (companion code) vs the exact matches")
    head = (
        f"{'N':>6} {'true matches':>13} {'rounded found':>13} {'missed':>13} {'(border)':>12} "
        f"{'(last writer)':>13} {'wrongly acc.':>12}"
    )
    print(head)
    print("-" * len(head))
    for r in results:
        last = r["missed"] - r["missed_border"]
        print(
            f"{r['n']:>6} {r['true']:>13,} {r['round_found']:>13,} "
            f"{r['missed']:>13,} {r['missed_border']:>12,} {last:>13,} {r['wrong']:>12,}"
        )
    print(f"\ntotal {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()

"""DHER's match search: exact against a brute-force reference, incremental
index against the batch search, the bound, pickling and output-sensitive cost."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from dherbench.baselines.dher_search import MatchIndex, find_matches
from dherbench.environments.rewards import goal_distance, is_success


# -- references and helpers -----------------------------------------------------
def brute_force(achieved, desired, failed, eps, ids=None):
    """O(N^2) reference over lists of (T_i, d) arrays, with the project's rule."""
    ids = list(range(len(achieved))) if ids is None else list(ids)
    rows = []
    for i, a in enumerate(achieved):
        for j, g in enumerate(desired):
            if i == j or not (failed[i] and failed[j]):
                continue
            a_ = np.asarray(a, dtype=np.float64)
            g_ = np.asarray(g, dtype=np.float64)
            hit = is_success(goal_distance(a_[:, None, :], g_[None, :, :]), eps)
            for p, q in zip(*np.nonzero(hit)):
                rows.append((ids[i], p, ids[j], q))
    return sort_rows(np.array(rows, dtype=np.int64).reshape(-1, 4))


def sort_rows(rows):
    rows = np.asarray(rows, dtype=np.int64).reshape(-1, 4)
    return rows[np.lexsort(rows.T[::-1])]


def as_set(rows):
    return {tuple(r) for r in np.asarray(rows).tolist()}


def random_walks(rng, episodes, steps, dim, scale=1.0, step=0.05):
    start = rng.random((episodes, 1, dim)) * scale
    return start + np.cumsum(rng.normal(0.0, step, (episodes, steps, dim)), axis=1)


def index_all(index, achieved, desired, failed, ids=None):
    ids = range(len(achieved)) if ids is None else ids
    return [index.add_episode(e, a, g, f) for e, a, g, f in zip(ids, achieved, desired, failed)]


def lattice(n, dim, spacing, origin=0.0):
    axes = [origin + spacing * np.arange(n)] * dim
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)


# -- find_matches: random inputs ------------------------------------------------
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("eps", [0.01, 0.05, 0.2])
def test_find_matches_equals_brute_force_random(dim, eps):
    rng = np.random.default_rng(100 * dim + int(eps * 1000))
    achieved = random_walks(rng, 25, 15, dim, scale=10 * eps, step=eps)
    desired = random_walks(rng, 25, 15, dim, scale=10 * eps, step=eps)
    failed = rng.random(25) < 0.8
    got = find_matches(achieved, desired, failed, eps)
    want = brute_force(achieved, desired, failed, eps)
    assert got.dtype == np.int64 and got.shape[1] == 4
    np.testing.assert_array_equal(got, want)
    assert len(want) > 0


def test_find_matches_sorted_unique_and_valid():
    rng = np.random.default_rng(7)
    achieved = rng.integers(0, 3, (10, 8, 2)).astype(float)  # many coincident points
    desired = rng.integers(0, 3, (10, 8, 2)).astype(float)
    failed = np.ones(10, dtype=bool)
    got = find_matches(achieved, desired, failed, 1.0)
    assert len(np.unique(got, axis=0)) == len(got)
    np.testing.assert_array_equal(got, sort_rows(got))
    assert np.all(got[:, 0] != got[:, 2])
    dist = goal_distance(achieved[got[:, 0], got[:, 1]], desired[got[:, 2], got[:, 3]])
    assert np.all(dist <= 1.0)


# -- find_matches: adversarial inputs -------------------------------------------
def test_pairs_straddling_cell_and_rounding_borders():
    eps = 0.01
    # (achieved, desired) pairs 2e-4 apart on either side of an eps-cell border
    # (0.01, 0.02) and of a 2-decimal rounding border (0.015), in every
    # coordinate, plus pairs just over eps across a border.
    base = [(0.0099, 0.0101), (0.0149, 0.0151), (0.0199, 0.0201), (0.0051, 0.0149), (0.0049, 0.0151)]
    ach, des = [], []
    for k, (x, y) in enumerate(base):
        for axis in range(3):
            a = np.full(3, 0.5 + k)  # keep pairs of different k far apart
            g = a.copy()
            a[axis] += x
            g[axis] += y
            ach.append(a)
            des.append(g)
        # diagonal: straddles the border in all three coordinates at once
        ach.append(np.full(3, 0.5 + k + x))
        des.append(np.full(3, 0.5 + k + y))
    n = len(ach)
    achieved = np.array(ach)[:, None, :].repeat(2, axis=1)
    desired = np.array(des)[:, None, :].repeat(2, axis=1)
    # episode e holds pair e's achieved goal, episode e + n pair e's desired goal
    achieved = np.concatenate([achieved, achieved + 100.0])
    desired = np.concatenate([desired + 100.0, desired])
    failed = np.ones(2 * n, dtype=bool)
    got = find_matches(achieved, desired, failed, eps)
    want = brute_force(achieved, desired, failed, eps)
    np.testing.assert_array_equal(got, want)
    # the 2e-4 pairs all match; the 0.0098 ones (0.0051/0.0149) match only along one axis
    matched_pairs = {int(r[0]) for r in got}
    assert {e for e in range(n) if e // 4 in (0, 1, 2)} <= matched_pairs
    index = MatchIndex(3, eps)
    index_all(index, achieved, desired, failed)
    np.testing.assert_array_equal(sort_rows(index.matches), want)


def test_distance_exactly_eps_included_and_just_over_excluded():
    eps = 5 * 2.0**-4  # 3-4-5 triangle scaled by a power of two: every step is exact
    a = np.array([1.0, 2.0])
    exact = a + np.array([3, 4]) * 2.0**-4
    assert goal_distance(a, exact) == eps
    over = a + np.array([eps * (1 + 1e-12), 0.0])
    under = a + np.array([0.0, eps * (1 - 1e-12)])
    assert goal_distance(a, over) > eps and goal_distance(a, under) <= eps
    achieved = np.stack([np.stack([a, a, a]), np.full((3, 2), 50.0)])
    desired = np.stack([np.full((3, 2), -50.0), np.stack([exact, over, under])])
    failed = np.ones(2, dtype=bool)
    got = find_matches(achieved, desired, failed, eps)
    # achieved[0, p] (all = a) vs desired[1, 0] (exact) and desired[1, 2] (under)
    want = sorted((0, p, 1, q) for p in range(3) for q in (0, 2))
    assert as_set(got) == set(want)
    np.testing.assert_array_equal(got, brute_force(achieved, desired, failed, eps))
    index = MatchIndex(2, eps)
    index_all(index, achieved, desired, failed)
    assert as_set(index.matches) == set(want)


@pytest.mark.parametrize("dim", [2, 3])
def test_lattice_pairs_at_rounded_distance_eps_agree_with_the_rule(dim):
    # Lattice spacing eps: neighbour distances come out of the norm as eps
    # plus or minus an ulp; both searches must agree with the rule on each.
    eps = 0.01
    pts = lattice(6, dim, eps, origin=0.37)
    rng = np.random.default_rng(dim)
    steps = 6
    achieved = np.stack([pts[rng.permutation(len(pts))[:steps]] for _ in range(12)])
    desired = np.stack([pts[rng.permutation(len(pts))[:steps]] for _ in range(12)])
    failed = np.ones(12, dtype=bool)
    d = goal_distance(achieved[:, :, None, None, :], desired[None, None, :, :, :])
    near = np.abs(d - eps) < 1e-15
    assert (near & (d > eps)).any() and (near & (d <= eps)).any()  # the case is really exercised
    want = brute_force(achieved, desired, failed, eps)
    np.testing.assert_array_equal(find_matches(achieved, desired, failed, eps), want)
    index = MatchIndex(dim, eps)
    index_all(index, achieved, desired, failed)
    np.testing.assert_array_equal(sort_rows(index.matches), want)


def test_eps_zero_integer_grid():
    rng = np.random.default_rng(3)
    achieved = rng.integers(0, 4, (15, 10, 2)).astype(np.float64)
    desired = rng.integers(0, 4, (15, 10, 2)).astype(np.float64)
    achieved[0, 0] = [-0.0, 1.0]  # -0.0 == 0.0 under the rule
    desired[1, 0] = [0.0, 1.0]
    failed = rng.random(15) < 0.7
    failed[:2] = True
    got = find_matches(achieved, desired, failed, 0.0)
    want = brute_force(achieved, desired, failed, 0)
    np.testing.assert_array_equal(got, want)
    assert (0, 0, 1, 0) in as_set(got)
    assert np.all(achieved[got[:, 0], got[:, 1]] == desired[got[:, 2], got[:, 3]])
    index = MatchIndex(2, 0)
    index_all(index, achieved, desired, failed)
    np.testing.assert_array_equal(sort_rows(index.matches), want)


def test_eps_zero_follows_the_rule_for_underflowing_differences():
    # Differences below ~1e-162 square to 0, so the rule calls them distance 0.
    achieved = np.array([[[1e-170, 0.0]], [[5.0, 5.0]]])
    desired = np.array([[[7.0, 7.0]], [[0.0, -1e-171]]])
    failed = np.ones(2, dtype=bool)
    assert is_success(goal_distance(achieved[0, 0], desired[1, 0]), 0.0)
    want = brute_force(achieved, desired, failed, 0.0)
    assert as_set(want) == {(0, 0, 1, 0)}
    np.testing.assert_array_equal(find_matches(achieved, desired, failed, 0.0), want)
    index = MatchIndex(2, 0.0)
    index_all(index, achieved, desired, failed)
    np.testing.assert_array_equal(sort_rows(index.matches), want)


def test_same_episode_pairs_never_returned():
    traj = np.linspace(0, 1, 10)[:, None] * np.ones(3)
    achieved = np.stack([traj, traj + 5.0])
    desired = np.stack([traj, traj + 9.0])  # each episode's desired goals equal its own achieved ones
    failed = np.ones(2, dtype=bool)
    assert len(find_matches(achieved, desired, failed, 0.05)) == 0
    index = MatchIndex(3, 0.05)
    assert index_all(index, achieved, desired, failed) == [0, 0]
    assert len(index) == 0
    # A third episode sharing the goals matches the first in both directions.
    achieved3 = np.concatenate([achieved, traj[None]])
    desired3 = np.concatenate([desired, traj[None]])
    got = find_matches(achieved3, desired3, np.ones(3, dtype=bool), 0.05)
    assert np.all(got[:, 0] != got[:, 2]) and set(got[:, 0]) == {0, 2} and set(got[:, 2]) == {0, 2}


def test_successful_episodes_excluded_on_either_side():
    rng = np.random.default_rng(5)
    same = rng.random((1, 6, 3))
    achieved = np.repeat(same, 4, axis=0)  # every episode matches every other
    desired = np.repeat(same, 4, axis=0)
    failed = np.array([True, False, True, False])
    got = find_matches(achieved, desired, failed, 0.01)
    assert set(got[:, 0]) == {0, 2} and set(got[:, 2]) == {0, 2}
    np.testing.assert_array_equal(got, brute_force(achieved, desired, failed, 0.01))
    index = MatchIndex(3, 0.01)
    assert index_all(index, achieved, desired, failed)[1] == 0
    assert 1 not in index and 0 in index
    np.testing.assert_array_equal(sort_rows(index.matches), got)


def test_empty_and_single_episode():
    for shape in [(0, 5, 3), (4, 0, 3), (0, 0, 0)]:
        out = find_matches(np.zeros(shape), np.zeros(shape), np.ones(shape[0], dtype=bool), 0.1)
        assert out.shape == (0, 4) and out.dtype == np.int64
    one = np.zeros((1, 5, 2))
    assert find_matches(one, one, np.ones(1, dtype=bool), 0.1).shape == (0, 4)
    two = np.zeros((2, 5, 2))
    assert find_matches(two, two, np.zeros(2, dtype=bool), 0.1).shape == (0, 4)
    assert MatchIndex(2, 0.1).matches.shape == (0, 4)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(achieved=np.zeros((2, 3)), desired=np.zeros((2, 3)), failed=np.ones(2, bool), eps=0.1),
        dict(achieved=np.zeros((2, 3, 2)), desired=np.zeros((2, 4, 2)), failed=np.ones(2, bool), eps=0.1),
        dict(achieved=np.zeros((2, 3, 2)), desired=np.zeros((2, 3, 2)), failed=np.ones(3, bool), eps=0.1),
        dict(achieved=np.zeros((2, 3, 2)), desired=np.zeros((2, 3, 2)), failed=np.ones(2), eps=0.1),
        dict(achieved=np.zeros((2, 3, 2)), desired=np.zeros((2, 3, 2)), failed=np.ones(2, bool), eps=-0.1),
        dict(achieved=np.zeros((2, 3, 2)), desired=np.zeros((2, 3, 2)), failed=np.ones(2, bool), eps=np.nan),
        dict(achieved=np.zeros((2, 3, 2)), desired=np.zeros((2, 3, 2)), failed=np.ones(2, bool), eps=np.inf),
        dict(achieved=np.zeros((2, 3, 2)), desired=np.zeros((2, 3, 2)), failed=np.ones(2, bool), eps="x"),
        dict(achieved=np.full((2, 3, 2), np.nan), desired=np.zeros((2, 3, 2)), failed=np.ones(2, bool), eps=0.1),
        dict(achieved=np.zeros((2, 3, 0)), desired=np.zeros((2, 3, 0)), failed=np.ones(2, bool), eps=0.1),
    ],
)
def test_find_matches_validation(kwargs):
    with pytest.raises(ValueError) as err:
        find_matches(**kwargs)
    assert "\n" not in str(err.value)


def test_index_validation():
    with pytest.raises(ValueError):
        MatchIndex(0, 0.1)
    with pytest.raises(ValueError):
        MatchIndex(2, -1.0)
    with pytest.raises(ValueError):
        MatchIndex(2, 0.1, max_matches=-1)
    index = MatchIndex(2, 0.1)
    goals = np.zeros((3, 2))
    index.add_episode(0, goals, goals, True)
    for bad in [
        dict(episode_id=0, achieved=goals, desired=goals),  # already indexed
        dict(episode_id=-1, achieved=goals, desired=goals),
        dict(episode_id=1, achieved=np.zeros((3, 3)), desired=np.zeros((3, 3))),
        dict(episode_id=1, achieved=goals, desired=np.zeros((4, 2))),
        dict(episode_id=1, achieved=np.full((3, 2), np.inf), desired=goals),
        dict(episode_id=1, achieved=np.full((3, 2), 1e9), desired=goals),  # too far for eps cells
    ]:
        with pytest.raises(ValueError):
            index.add_episode(failed=True, **bad)
    assert list(index._episodes) == [0] and len(index._achieved.buckets) == 1  # rejected calls change nothing
    assert index.remove_episode(12345) == 0  # unknown id: no-op
    assert index.add_episode(7, np.zeros((0, 2)), np.zeros((0, 2)), True) == 0  # an empty episode
    assert index.add_episode(8, goals, goals + 0.05, True) == 18  # 3 x 3 rows each way with episode 0
    assert index.remove_episode(7) == 0 and index.remove_episode(8) == 18 and len(index) == 0


# -- MatchIndex -------------------------------------------------------------------
def make_episodes(rng, n, dim, min_len=3, max_len=12, p_failed=0.75, step=0.05):
    lengths = rng.integers(min_len, max_len + 1, n)
    achieved = [random_walks(rng, 1, t, dim, step=step)[0] for t in lengths]
    desired = [random_walks(rng, 1, t, dim, step=step)[0] for t in lengths]
    failed = rng.random(n) < p_failed
    return achieved, desired, failed


def padded(goals, steps, fill):
    """Stack ragged episodes, padding with far-away, mutually distinct points."""
    out = np.empty((len(goals), steps, goals[0].shape[1]))
    for e, g in enumerate(goals):
        out[e, : len(g)] = g
        out[e, len(g) :] = fill * (1.0 + e * steps + np.arange(len(g), steps))[:, None]
    return out


@pytest.mark.parametrize("dim,eps", [(2, 0.03), (3, 0.06)])
def test_index_equals_find_matches_with_varying_lengths(dim, eps):
    rng = np.random.default_rng(11 + dim)
    achieved, desired, failed = make_episodes(rng, 40, dim)
    ids = 1000 + 7 * np.arange(40)  # ids, not positions
    index = MatchIndex(dim, eps)
    found = index_all(index, achieved, desired, failed, ids)
    steps = max(len(a) for a in achieved)
    batch = find_matches(padded(achieved, steps, 1e3), padded(desired, steps, -1e3), failed, eps)
    batch[:, 0], batch[:, 2] = ids[batch[:, 0]], ids[batch[:, 2]]
    want = sort_rows(batch)
    got = index.matches
    assert got.dtype == np.int64 and got.shape == want.shape and len(want) > 50
    np.testing.assert_array_equal(sort_rows(got), want)
    np.testing.assert_array_equal(want, brute_force(achieved, desired, failed, eps, ids))
    assert sum(found) == len(index) == index.total_found and index.dropped_by_bound == 0
    assert all(found[e] == 0 for e in np.flatnonzero(~failed))


def test_remove_episode_drops_its_rows_and_goals():
    rng = np.random.default_rng(21)
    dim, eps = 2, 0.04
    achieved, desired, failed = make_episodes(rng, 40, dim)
    index = MatchIndex(dim, eps)
    index_all(index, achieved, desired, failed)
    gone = [0, 3, 4, 10, 17, 25, 39]
    before = index.matches.copy()
    dropped = [index.remove_episode(e) for e in gone]
    index.remove_episode(3)  # twice: no-op
    m = index.matches
    assert not np.isin(m[:, [0, 2]], gone).any()
    alive = [e for e in range(40) if e not in gone]
    want = brute_force([achieved[e] for e in alive], [desired[e] for e in alive], failed[alive], eps, alive)
    np.testing.assert_array_equal(sort_rows(m), want)
    assert sum(dropped) == len(before) - len(m) > 0
    # Re-adding more episodes after removals (slots reused) still matches the reference.
    more_a, more_d, more_f = make_episodes(rng, 15, dim)
    index_all(index, more_a, more_d, more_f, range(100, 115))
    all_a = [achieved[e] for e in alive] + more_a
    all_d = [desired[e] for e in alive] + more_d
    all_f = np.concatenate([failed[alive], more_f])
    want = brute_force(all_a, all_d, all_f, eps, alive + list(range(100, 115)))
    np.testing.assert_array_equal(sort_rows(index.matches), want)
    # Removing everything leaves an empty index.
    for e in alive + list(range(100, 115)):
        index.remove_episode(e)
    assert len(index) == 0 and not index._achieved.buckets and not index._desired.buckets


def test_bound_keeps_a_reproducible_sample_of_true_matches():
    rng = np.random.default_rng(31)
    dim, eps = 2, 0.05
    achieved, desired, failed = make_episodes(rng, 40, dim)
    full = MatchIndex(dim, eps)
    index_all(full, achieved, desired, failed)
    truth = as_set(full.matches)
    bound = len(truth) // 5
    runs = []
    for seed in (4, 4, 5):
        index = MatchIndex(dim, eps, max_matches=bound, seed=seed)
        for e in range(40):
            index.add_episode(e, achieved[e], desired[e], failed[e])
            assert len(index) <= bound
        assert bound - bound // 64 <= len(index) <= bound and bound >= 64  # headroom exercised
        assert index.total_found == len(truth)
        assert index.dropped_by_bound == len(truth) - len(index)
        assert as_set(index.matches) <= truth
        runs.append(index.matches.copy())
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])
    zero = MatchIndex(dim, eps, max_matches=0)
    index_all(zero, achieved, desired, failed)
    assert len(zero) == 0 and zero.dropped_by_bound == zero.total_found == len(truth)


def test_bound_under_fifo_overwrites_and_refill():
    # A ring buffer: add episode e, overwrite e - 12. The bounded index always
    # holds a subset of the current matches; once every episode that took part
    # in a dropped row is gone, it fills up to the bound again.
    rng = np.random.default_rng(35)
    dim, eps = 2, 0.05
    achieved, desired, failed = make_episodes(rng, 60, dim, p_failed=0.9)
    full = MatchIndex(dim, eps)
    bound = 25
    index = MatchIndex(dim, eps, max_matches=bound, seed=1)
    for e in range(60):
        for ix in (full, index):
            ix.add_episode(e, achieved[e], desired[e], failed[e])
            ix.remove_episode(e - 12)
        assert len(index) <= bound
        assert as_set(index.matches) <= as_set(full.matches)
    assert index.dropped_by_bound > 0
    for e in range(48, 60):
        index.remove_episode(e)
    assert len(index) == 0
    for e in range(10):  # few enough matches to keep them all
        index.add_episode(1000 + e, achieved[e], desired[e], True)
    small = brute_force(achieved[:10], desired[:10], [True] * 10, eps, range(1000, 1010))
    assert 0 < len(small) <= bound
    np.testing.assert_array_equal(sort_rows(index.matches), small)


def test_bound_sample_is_uniform_over_arrival_order():
    # Rows found early and late must be kept equally often (not first or last writer).
    dim, eps = 2, 0.05
    rng = np.random.default_rng(41)
    achieved, desired, failed = make_episodes(rng, 20, dim, p_failed=1.0)
    full = MatchIndex(dim, eps)
    order = []
    for e in range(20):
        full.add_episode(e, achieved[e], desired[e], True)
        order.append(len(full))
    rows = full.matches  # arrival order
    half = len(rows) // 2
    early, late = as_set(rows[:half]), as_set(rows[half:])
    bound = len(rows) // 4
    kept_early = kept_late = 0
    seeds = 60
    for seed in range(seeds):
        index = MatchIndex(dim, eps, max_matches=bound, seed=seed)
        index_all(index, achieved, desired, failed)
        kept = as_set(index.matches)
        kept_early += len(kept & early)
        kept_late += len(kept & late)
    frac_early = kept_early / (seeds * len(early))
    frac_late = kept_late / (seeds * len(late))
    assert abs(frac_early - 0.25) < 0.03 and abs(frac_late - 0.25) < 0.03


def test_pickle_round_trip_continues_identically():
    rng = np.random.default_rng(51)
    dim, eps = 3, 0.15
    achieved, desired, failed = make_episodes(rng, 50, dim)
    index = MatchIndex(dim, eps, max_matches=100, seed=9)
    index_all(index, achieved[:25], desired[:25], failed[:25])
    for e in (2, 5, 7):
        index.remove_episode(e)
    clone = pickle.loads(pickle.dumps(index))
    np.testing.assert_array_equal(clone.matches, index.matches)
    assert (clone.total_found, clone.dropped_by_bound) == (index.total_found, index.dropped_by_bound)
    for e in range(25, 50):
        for ix in (index, clone):
            ix.add_episode(e, achieved[e], desired[e], failed[e])
            ix.remove_episode(e - 20)
    np.testing.assert_array_equal(clone.matches, index.matches)
    assert clone.total_found == index.total_found and clone.dropped_by_bound == index.dropped_by_bound
    assert clone.candidates_examined == index.candidates_examined
    assert index.dropped_by_bound > 0


def test_cost_per_episode_does_not_grow_with_far_away_episodes():
    # Distance evaluations per add_episode count nearby goals only: 10x more
    # stored episodes elsewhere must not change them.
    dim, eps, steps = 3, 0.01, 50
    rng = np.random.default_rng(61)
    near_a = random_walks(rng, 20, steps, dim, scale=0.1, step=0.01)
    near_d = random_walks(rng, 20, steps, dim, scale=0.1, step=0.01)
    probe_a = random_walks(rng, 1, steps, dim, scale=0.1, step=0.01)[0]
    probe_d = random_walks(rng, 1, steps, dim, scale=0.1, step=0.01)[0]
    examined = []
    for far_episodes in (50, 500):
        index = MatchIndex(dim, eps)
        index_all(index, near_a, near_d, np.ones(20, bool))
        far_a = random_walks(rng, far_episodes, steps, dim, scale=1.0, step=0.01) + 5.0
        far_d = random_walks(rng, far_episodes, steps, dim, scale=1.0, step=0.01) + 5.0
        index_all(index, far_a, far_d, np.ones(far_episodes, bool), range(100, 100 + far_episodes))
        before = index.candidates_examined
        index.add_episode(10**6, probe_a, probe_d, True)
        examined.append(index.candidates_examined - before)
    assert examined[0] > 0
    assert examined[1] == examined[0]  # same nearby goals, 10x the stored points
    stored_points = 2 * steps * (20 + 500)
    assert examined[1] < stored_points / 20

"""DHER's match search as the companion ran it (``search="companion"``): the buffer's dicts equal a direct
reading of the companion's ``store_episode`` after the same episodes, the sampling after the search is the
default's, and the setting enters a run's id only off its default."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from oracles import CompanionStoreEpisode
from stable_baselines3.common.vec_env import DummyVecEnv
from typer.testing import CliRunner

from dherbench.baselines import DHERReplayBuffer
from dherbench.baselines.companion_search import CompanionMatchIndex, companion_keys
from dherbench.cli import app
from dherbench.environments import make_env
from dherbench.experiment.config import RunConfig

T = 10  # steps per recorded episode
EPISODES_PER_ENV = 8  # the buffer's capacity, in episodes of each of its two envs
N_BATCHES = 150  # 300 episodes: each slot is overwritten many times


def recorded_episodes(seed: int, n_batches: int):
    """Pairs of episodes (one per env) that end together: next-step achieved goals (a block nudged about near a
    common point) and desired goals (a goal sliding along +y at 0.011 m/step, as on Dy-Pushing), T + 1 points
    each in float32, and whether each succeeded. Close enough that 1 cm cells are shared, written over and
    matched across episodes and within a batch."""
    rng = np.random.default_rng(seed)
    centre = np.array([1.30, 0.75, 0.42])
    for _ in range(n_batches):
        pair = []
        for _ in range(2):
            start = centre + rng.uniform(-0.03, 0.03, 3) * (1, 1, 0.2)
            achieved = start + np.cumsum(rng.normal(0.0, 0.004, (T + 1, 3)) * (1, 1, 0.1), axis=0)
            goal = centre + rng.uniform(-0.04, 0.04, 3) * (1, 1, 0) + (0, -0.05, 0)
            desired = goal + np.outer(np.arange(T + 1), (0.0, 0.011, 0.0))
            pair.append((achieved.astype(np.float32), desired.astype(np.float32), bool(rng.random() < 0.25)))
        yield pair


@pytest.fixture(scope="module")
def venv():
    return DummyVecEnv([lambda: make_env("dy-reaching")] * 2)


def _buffer(venv, **kwargs):
    return DHERReplayBuffer(2 * EPISODES_PER_ENV * T, venv.observation_space, venv.action_space, env=venv, n_envs=2,
                            distance_threshold=0.01, **kwargs)


def _store(buffer, pair):
    """One step of both envs at a time; the goals of step t are the pair's point t, the next step's t + 1."""
    obs_dim = buffer.obs_shape["observation"][0]
    for t in range(T):
        obs = {"observation": np.zeros((2, obs_dim), np.float32),
               "achieved_goal": np.stack([a[t] for a, _, _ in pair]),
               "desired_goal": np.stack([d[t] for _, d, _ in pair])}
        nxt = {"observation": np.zeros((2, obs_dim), np.float32),
               "achieved_goal": np.stack([a[t + 1] for a, _, _ in pair]),
               "desired_goal": np.stack([d[t + 1] for _, d, _ in pair])}
        last = t == T - 1
        infos = [{"is_success": float(last and success)} for _, _, success in pair]
        buffer.add(obs, nxt, np.zeros((2, 4), np.float32), np.full(2, -1.0), np.full(2, last), infos)


def _slot(episode_id: int) -> int:
    """The companion's slot of an episode id: batch b's episodes (ids 2b, 2b + 1) fill slots 2 (b mod capacity)
    and the next, as its buffer fills consecutively and this one overwrites in order."""
    return 2 * ((episode_id // 2) % EPISODES_PER_ENV) + episode_id % 2


def test_the_companion_search_holds_what_store_episode_holds(venv):
    buffer = _buffer(venv, search="companion")
    oracle = CompanionStoreEpisode()
    index = buffer.index
    assert isinstance(index, CompanionMatchIndex)
    failed_of: dict[int, bool] = {}
    seen = {"stale": 0, "same batch": 0, "filtered": 0}
    for b, pair in enumerate(recorded_episodes(0, N_BATCHES)):
        _store(buffer, pair)
        slots = [2 * (b % EPISODES_PER_ENV), 2 * (b % EPISODES_PER_ENV) + 1]
        oracle.store(slots, [a[1:] for a, _, _ in pair], [d[1:] for _, d, _ in pair])
        failed_of.update({2 * b + e: not success for e, (_, _, success) in enumerate(pair)})
        # the three dicts, entry for entry and in the same order
        assert [(k, (_slot(i), t)) for k, (i, t) in index.achieved.items()] == list(oracle.achieve_hash.items())
        assert [(k, (_slot(i), t)) for k, (i, t) in index.desired.items()] == list(oracle.desire_hash.items())
        assert [(k, (_slot(i), p, _slot(j), q)) for k, (i, p, j, q) in index.cells.items()] == \
            list(oracle.inter_hash.items())
        # drawn: search_memory's filter (desired side failed), less matches naming an overwritten episode
        alive = set(buffer.episodes)
        held = list(index.cells.values())
        expected = [m for m in held if m[0] in alive and m[2] in alive and failed_of[m[2]]]
        assert [tuple(r) for r in index.matches.tolist()] == expected and len(index) == len(expected)
        failed_slots = {_slot(e) for e in alive if failed_of[e]}
        assert oracle.search_memory(failed_slots) == [m for m in oracle.inter_hash.values() if m[2] in failed_slots]
        assert [(_slot(i), p, _slot(j), q) for i, p, j, q in expected] == \
            [m for m, h in zip(oracle.inter_hash.values(), held) if m[2] in failed_slots and h[0] in alive
             and h[2] in alive]
        seen["stale"] += sum(m[0] not in alive or m[2] not in alive for m in held)
        seen["same batch"] += sum(m[0] // 2 == m[2] // 2 == b for m in held)
        seen["filtered"] += sum(m[0] in alive and m[2] in alive and not failed_of[m[2]] for m in held)
    # the fixture reaches every branch of the rule: overwrites, deletions, survivors, batches, the filter
    assert oracle.deleted > 0 and index.total_found > len(index.cells) > 0
    assert seen["stale"] > 0 and seen["same batch"] > 0 and seen["filtered"] > 0 and len(index) > 0


def test_the_rule_by_hand_last_writer_survivor_and_filter():
    """One batch matching itself; an episode taking over a cell without rewriting its match, so the match
    outlives its achieved side (held, not drawn); a later writer; a successful desired side (not drawn)."""
    k1, k2, k4 = "0.10,0.20,0.30", "0.90,0.90,0.90", "0.30,0.30,0.30"
    here, there = [[0.101, 0.2, 0.3]], [[0.9, 0.9, 0.9]]
    index = CompanionMatchIndex(3)
    index.add_episodes([(0, here, there, True), (1, there, here, True)])  # one batch: they match each other
    assert index.cells == {k1: (0, 0, 1, 0), k2: (1, 0, 0, 0)} and index.total_found == 4
    index.add_episodes([(2, [[0.104, 0.2, 0.3]], here, True)])  # k1 in both dicts is 2's now; 2 matches nothing
    assert index.achieved[k1] == index.desired[k1] == (2, 0) and index.cells[k1] == (0, 0, 1, 0)
    assert index.remove_episode(0) == 1  # k2's match goes with 0's desired entry; k1's stays: not 0's entry now
    assert index.cells == {k1: (0, 0, 1, 0)} and len(index) == 0  # held, but episode 0 is gone: not drawn
    index.add_episodes([(3, here, [[0.5, 0.5, 0.5]], True)])  # the last writer wins
    assert index.cells[k1] == (3, 0, 2, 0) and index.matches.tolist() == [[3, 0, 2, 0]]
    index.add_episodes([(4, [[0.7, 0.7, 0.7]], [[0.3, 0.3, 0.3]], False),
                        (5, [[0.3, 0.3, 0.3]], [[0.8, 0.8, 0.8]], True)])
    assert index.cells[k4] == (5, 0, 4, 0) and index.matches.tolist() == [[3, 0, 2, 0]]  # 4 succeeded
    # keys print the float32 value with two decimals, as the companion's float32 rollout arrays do
    assert companion_keys([[0.125, 1.0, -0.004]]) == ["0.12,1.00,-0.00"]
    assert companion_keys([[0.005, 0.0, 0.0]]) == ["0.00,0.00,0.00"]  # float32 0.0049999..., float64 prints 0.01


def test_sampling_after_the_search_is_the_same_for_both_searches(venv):
    """Given the same matches, an exact-search buffer and a companion-search one draw the same batch."""
    companion, exact = _buffer(venv, search="companion"), _buffer(venv)
    for pair in recorded_episodes(1, 6):
        _store(companion, pair)
        _store(exact, pair)
    assert len(companion.index) > 0
    exact.index = copy.deepcopy(companion.index)
    np.random.seed(3)
    a = companion.sample(64)
    np.random.seed(3)
    b = exact.sample(64)
    for x, y in zip(a, b):
        for u, v in (zip(x.values(), y.values()) if isinstance(x, dict) else [(x, y)]):
            assert (u is None and v is None) or np.array_equal(u.numpy(), v.numpy())
    assert companion.pop_assembled_fraction() == exact.pop_assembled_fraction() > 0


def test_the_search_enters_a_run_id_only_off_its_default():
    plain = RunConfig("dy-pushing", "dher", velocity=0.011, epochs=50)
    named = RunConfig("dy-pushing", "dher", velocity=0.011, epochs=50, hyperparameters=(("replay.search", "exact"),))
    other = RunConfig("dy-pushing", "dher", velocity=0.011, epochs=50,
                      hyperparameters=(("replay.search", "companion"),))
    assert named.run_id == plain.run_id != other.run_id
    assert dict(other.resolved().hyperparameters) == {"replay.search": "companion"}
    assert plain.resolved().effective()["replay"]["options"]["search"] == "exact"


def test_an_unknown_search_is_a_one_line_error_naming_the_choices(venv, tmp_path):
    result = CliRunner().invoke(app, ["train", "--task", "dy-pushing", "--method", "dher", "--hp",
                                      "replay.search=bogus", "--epochs", "1", "--results", str(tmp_path)])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and "replay.search 'bogus'" in lines[0] and "exact, companion" in lines[0]
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())
    with pytest.raises(ValueError, match="search must be one of exact, companion"):
        DHERReplayBuffer(100, venv.observation_space, venv.action_space, env=venv, search="bogus")

"""DHER and HER+ replay buffers: assembled transitions are what the definitions say."""

import numpy as np
import pytest
from stable_baselines3 import DDPG, DQN, SAC, TD3
from stable_baselines3.common.vec_env import DummyVecEnv

from dherbench.baselines import DHERReplayBuffer, HerPlusReplayBuffer, find_matches
from dherbench.environments import LineLaw, make_env

T = 5


def _vec(task="dy-reaching", **kwargs):
    return DummyVecEnv([lambda: make_env(task, **kwargs)])


def _buffer(cls, venv, size, **kwargs):
    return cls(size, venv.observation_space, venv.action_space, env=venv, n_envs=1, **kwargs)


def _episode(e, achieved, desired):
    """Transitions whose observation encodes (episode, step) so a sample can be traced back."""
    for t in range(len(achieved) - 1):
        obs = {"observation": np.full((1, 10), 1000.0 * e + t, np.float32),
               "achieved_goal": achieved[None, t].astype(np.float32),
               "desired_goal": desired[None, t].astype(np.float32)}
        nxt = {"observation": np.full((1, 10), 1000.0 * e + t + 1, np.float32),
               "achieved_goal": achieved[None, t + 1].astype(np.float32),
               "desired_goal": desired[None, t + 1].astype(np.float32)}
        action = np.full((1, 4), (1000.0 * e + t) / 1e5, np.float32)
        yield obs, nxt, action, np.array([-1.0]), np.array([t == len(achieved) - 2]), [
            {"is_success": 0.0, "goal_law": LineLaw((0, 1, 0), 0.011)}]


def _random_episodes(rng, n, hit_pairs=()):
    """Achieved and desired paths of T+1 points on a coarse lattice (so exact hits happen)."""
    eps = []
    for _ in range(n):
        achieved = rng.integers(0, 3, size=(T + 1, 3)) * 0.05
        desired = rng.integers(0, 3, size=(T + 1, 3)) * 0.05 + 1.0
        eps.append([achieved, desired])
    for (i, p), (j, q) in hit_pairs:  # achieved_i at step p+1 lands on desired_j at step q+1
        eps[i][0][p + 1] = eps[j][1][q + 1]
    return eps


def test_dher_assembles_exactly_the_definition():
    rng = np.random.default_rng(0)
    episodes = _random_episodes(rng, 4, hit_pairs=[((0, 3), (1, 2)), ((2, 4), (3, 1)), ((1, 0), (0, 4))])
    venv = _vec()
    buffer = _buffer(DHERReplayBuffer, venv, 100, distance_threshold=0.01)
    for e, (a, d) in enumerate(episodes):
        for transition in _episode(e, a, d):
            buffer.add(*transition)
    # the buffer's index equals the pure search over next-step goals
    achieved = np.stack([a[1:] for a, _ in episodes])
    desired = np.stack([d[1:] for _, d in episodes])
    expected = find_matches(achieved, desired, np.ones(4, bool), 0.01)
    got = buffer.index.matches
    ids = {eid: k for k, eid in enumerate(sorted(buffer.episodes))}
    got = got.copy()
    got[:, 0] = [ids[x] for x in got[:, 0]]
    got[:, 2] = [ids[x] for x in got[:, 2]]
    np.testing.assert_array_equal(np.unique(got, axis=0), expected)
    assert len(expected) >= 3

    np.random.seed(0)
    rows = buffer.index.matches[np.random.randint(len(buffer.index.matches), size=200)]
    obs, next_obs, actions, rewards, dones = buffer.assemble(rows)
    for k, (i, p, j, q) in enumerate(rows):
        i, j = ids[i], ids[j]
        code = obs["observation"][k, 0]
        assert code // 1000 == i
        step = int(code % 1000)
        s = p - step
        assert 0 <= s <= min(p, q)
        np.testing.assert_allclose(next_obs["observation"][k, 0], code + 1)
        np.testing.assert_allclose(actions[k], code / 1e5, rtol=1e-6)
        np.testing.assert_allclose(obs["desired_goal"][k], episodes[j][1][q - s], atol=1e-6)
        np.testing.assert_allclose(next_obs["desired_goal"][k], episodes[j][1][q - s + 1], atol=1e-6)
        np.testing.assert_allclose(next_obs["achieved_goal"][k], episodes[i][0][step + 1], atol=1e-6)
        d = np.linalg.norm(episodes[i][0][step + 1] - episodes[j][1][q - s + 1])
        assert rewards[k] == (0.0 if d <= 0.01 else -1.0)
        if s == 0:
            assert rewards[k] == 0.0  # the matched step itself is a success
    assert set(np.unique(rows[:, 1] - (obs["observation"][:, 0] % 1000).astype(int))) > {0}


def test_dher_overwritten_episodes_leave_no_stale_matches():
    rng = np.random.default_rng(1)
    n = 12
    hits = [((k, int(rng.integers(T))), ((k + 1) % n, int(rng.integers(T)))) for k in range(n)]
    episodes = _random_episodes(rng, n, hit_pairs=hits)
    venv = _vec()
    buffer = _buffer(DHERReplayBuffer, venv, 3 * T + 2, distance_threshold=0.01)  # holds ~3 episodes
    for e, (a, d) in enumerate(episodes):
        for transition in _episode(e, a, d):
            buffer.add(*transition)
        alive = set(buffer.episodes)
        assert len(alive) <= 3
        rows = buffer.index.matches
        assert set(rows[:, 0]) <= alive and set(rows[:, 2]) <= alive
        for i, p, j, q in rows:  # every stored match is still true on the stored data
            si, ei, _ = buffer.episodes[i]
            sj, ej, _ = buffer.episodes[j]
            a = buffer.next_observations["achieved_goal"][(si + p) % buffer.buffer_size, ei]
            g = buffer.next_observations["desired_goal"][(sj + q) % buffer.buffer_size, ej]
            assert np.linalg.norm(a.astype(np.float64) - g) <= 0.01
    assert buffer.index.total_found > len(buffer.index)


def test_dher_batch_share_follows_success_rate():
    rng = np.random.default_rng(2)
    episodes = _random_episodes(rng, 4, hit_pairs=[((0, 1), (1, 1))])
    venv = _vec()
    buffer = _buffer(DHERReplayBuffer, venv, 100, distance_threshold=0.01, future_p=0.8)
    for e, (a, d) in enumerate(episodes):
        for transition in _episode(e, a, d):
            buffer.add(*transition)
    batch = buffer.sample(100)
    assert buffer.pop_assembled_fraction() == pytest.approx(0.8)
    assert batch.rewards.shape == (100, 1)
    buffer.recent_success.extend([True] * 4)  # 50% of the last 8 succeeded
    buffer.sample(100)
    assert buffer.pop_assembled_fraction() == pytest.approx(0.4)


@pytest.mark.parametrize("task", ["dy-reaching", "dy-circling", "dy-snake"])
def test_herplus_goal_paths_follow_the_task_law(task):
    venv = _vec(task)
    buffer = _buffer(HerPlusReplayBuffer, venv, 2000)
    venv.seed(0)
    obs = venv.reset()
    venv.action_space.seed(0)
    for _ in range(300):
        action = np.array([venv.action_space.sample()])
        nxt, reward, done, infos = venv.step(action)
        stored_next = {k: v.copy() for k, v in nxt.items()}
        if done[0]:
            stored_next = {k: v[None] for k, v in infos[0]["terminal_observation"].items()}
        buffer.add(obs, stored_next, action, reward, done, infos)
        obs = nxt
    np.random.seed(1)
    valid = np.flatnonzero(buffer.ep_length[:, 0] > 0)
    idx = np.random.choice(valid, 200)
    env_idx = np.zeros_like(idx)
    goal, next_goal = buffer.relabelled_goals(idx, env_idx)
    laws = buffer.laws[idx, 0]
    for k in range(len(idx)):
        law = laws[k]
        np.testing.assert_allclose(law.forward(goal[k], 1), next_goal[k], atol=1e-6)
        # the path ends on an achieved goal of the same episode, at or after this step
        start, length = buffer.ep_start[idx[k], 0], buffer.ep_length[idx[k], 0]
        t = (idx[k] - start) % buffer.buffer_size
        futures = buffer.next_observations["achieved_goal"][(start + np.arange(t, length)) % buffer.buffer_size, 0]
        ends = [law.forward(next_goal[k], f - t) for f in range(t, length)]
        assert any(np.allclose(e, futures[f - t], atol=1e-5) for f, e in zip(range(t, length), ends))


@pytest.mark.parametrize("algo", [DDPG, TD3, SAC])
@pytest.mark.parametrize("buffer_cls", [DHERReplayBuffer, HerPlusReplayBuffer])
def test_buffers_plug_into_sb3_continuous_algorithms(algo, buffer_cls):
    venv = DummyVecEnv([lambda: make_env("dy-reaching")] * 2)
    model = algo("MultiInputPolicy", venv, replay_buffer_class=buffer_cls, learning_starts=100, batch_size=32,
                 policy_kwargs={"net_arch": [16]}, train_freq=(50, "step"), gradient_steps=2, seed=0, device="cpu")
    model.learn(300)
    assert model.replay_buffer.size() > 0 and model._n_updates > 0


@pytest.mark.parametrize("buffer_cls", [DHERReplayBuffer, HerPlusReplayBuffer])
def test_buffers_plug_into_sb3_dqn(buffer_cls):
    venv = DummyVecEnv([lambda: make_env("dy-snake", width=8, height=8)])
    kwargs = {"distance_threshold": 0.0} if buffer_cls is DHERReplayBuffer else {}
    model = DQN("MultiInputPolicy", venv, replay_buffer_class=buffer_cls, replay_buffer_kwargs=kwargs,
                learning_starts=100, batch_size=32, policy_kwargs={"net_arch": [16]}, seed=0, device="cpu")
    model.learn(600)
    assert model._n_updates > 0
    if buffer_cls is DHERReplayBuffer:
        assert len(model.replay_buffer.index) > 0

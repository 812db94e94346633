"""Dy-Snake as the companion code runs it (0.2.0), and relabelling that keeps observations consistent.

Step order; the task hook ``observation_for_goal`` on every relabelling path;
one done rule for relabelled successes; DQN's gamma and double Q-learning; the
companion's DQN assembly of DHER experience beside Algorithm 1.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch as th
import torch.nn.functional as F
from stable_baselines3 import DQN
from stable_baselines3.common.vec_env import DummyVecEnv

from dherbench.baselines.algorithms import CompanionDQN
from dherbench.baselines.dher import DHERReplayBuffer
from dherbench.baselines.fast_buffer import FastHerReplayBuffer
from dherbench.baselines.herplus import HerPlusReplayBuffer
from dherbench.environments import make_env
from dherbench.environments.base import check_task
from dherbench.environments.dy_snake import DySnakeEnv
from dherbench.experiment.config import RunConfig

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3
SNAKE_FACTS = dict(distance_threshold=0.0, terminal_on_success=True, handle_timeout_termination=False)


def place(env, snake, food):
    env._snake = np.array(snake, dtype=np.int64)
    env._food = np.array(food, dtype=np.int64)
    env._reached = False


# 1. step order -----------------------------------------------------------------------------------------------
def test_companion_order_catches_before_the_food_moves():
    """Snake at (2, 2), food at (3, 2) drifting down: stepping right lands on the food's cell."""
    env = DySnakeEnv(width=6, height=6)
    assert env.step_order == "snake_first"  # the companion's order is the default
    env.reset(seed=0)
    place(env, snake=(2, 2), food=(3, 2))
    obs, reward, terminated, _, info = env.step(RIGHT)
    assert terminated and reward == 0.0 and info["is_success"] == 1.0
    np.testing.assert_array_equal(obs["desired_goal"], (3, 2))  # caught before it moved
    # the catch is checked again after the food's move
    place(env, snake=(2, 2), food=(3, 1))
    obs, _, terminated, *_ = env.step(RIGHT)
    assert terminated
    np.testing.assert_array_equal(obs["desired_goal"], (3, 2))
    # the old order by name: the food moves away first, no catch
    old = DySnakeEnv(width=6, height=6, step_order="food_first")
    old.reset(seed=0)
    place(old, snake=(2, 2), food=(3, 2))
    obs, _, terminated, *_ = old.step(RIGHT)
    assert not terminated
    np.testing.assert_array_equal(obs["desired_goal"], (3, 3))


def test_food_first_never_closes_an_odd_distance_away_from_walls():
    """Why the old order matters: both pieces move one cell per step, so under food_first an odd
    snake-food distance stays odd (no catch) unless a wall stops the snake; snake_first checks the
    catch between the two moves, so a distance of 1 is caught at once."""
    rng = np.random.default_rng(0)
    old, new = DySnakeEnv(step_order="food_first"), DySnakeEnv(step_order="snake_first")
    for env in (old, new):
        env.reset(seed=0)
    for _ in range(100):
        snake = rng.integers(3, 25, size=2)
        food = snake + rng.integers(-2, 3, size=2)
        if int(np.abs(snake - food).sum()) % 2 == 0:
            food[0] += 1
        for action in range(4):
            place(old, snake, food)
            obs, _, terminated, *_ = old.step(action)
            assert not terminated and int(np.abs(obs["achieved_goal"] - obs["desired_goal"]).sum()) % 2 == 1
    caught = []
    for action in range(4):
        place(new, snake=(10, 10), food=(11, 10))
        caught.append(new.step(action)[2])
    assert any(caught)


def test_food_first_is_the_old_step():
    """The old order by name computes what the task computed before: food, then snake."""
    env = DySnakeEnv(step_order="food_first")
    rng = np.random.default_rng(2)
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        for _ in range(50):
            action = int(rng.integers(4))
            food = env.goal_law.forward(env._food, 1)
            snake = np.clip(env._snake + env._moves[action], 0, env._upper)
            obs, reward, terminated, truncated, _ = env.step(action)
            np.testing.assert_array_equal(obs["desired_goal"], food)
            np.testing.assert_array_equal(obs["achieved_goal"], snake)
            assert terminated == bool(np.array_equal(food, snake)) and reward == (0.0 if terminated else -1.0)
            if terminated or truncated:
                break


def test_bad_step_order_is_a_one_line_error():
    with pytest.raises(ValueError, match="step_order must be one of snake_first, food_first"):
        DySnakeEnv(step_order="snake")


# 2. observations for a new goal --------------------------------------------------------------------------------
def test_observation_for_goal_is_part_of_the_task_contract():
    snake = DySnakeEnv()
    obs = np.array([[1, 2, 5, 6, -4, -4], [3, 3, 0, 0, 3, 3]], np.float32)
    goal = np.array([[7, 1], [3, 9]], np.float32)
    out = snake.observation_for_goal(obs, goal)
    np.testing.assert_array_equal(out, [[1, 2, 7, 1, -6, 1], [3, 3, 3, 9, 0, -6]])
    np.testing.assert_array_equal(obs[0], [1, 2, 5, 6, -4, -4])  # the input is left alone
    reach = make_env("dy-reaching").unwrapped
    o = np.arange(20.0).reshape(2, 10)
    assert reach.observation_for_goal(o, np.zeros((2, 3))) is o  # the Fetch observation holds no goal
    check_task(snake)
    check_task(reach)


def _snake_venv():
    return DummyVecEnv([lambda: make_env("dy-snake", width=8, height=8)])


def _fill(buffer, venv, steps=600, seed=0):
    """Random-action Dy-Snake episodes, stored as SB3's collection stores them."""
    rng = np.random.default_rng(seed)
    venv.seed(seed)
    obs = venv.reset()
    for _ in range(steps):
        actions = rng.integers(4, size=1)
        new_obs, rewards, dones, infos = venv.step(actions)
        stored = {k: v.copy() for k, v in new_obs.items()}
        for k, done in enumerate(dones):
            if done:
                for key, value in infos[k]["terminal_observation"].items():
                    stored[key][k] = value
        buffer.add(obs, stored, actions.reshape(1, 1), rewards, dones, infos)
        obs = new_obs


RELABELLERS = {
    "her": (FastHerReplayBuffer, {}, lambda b, i, e: b._virtual_raw(i, e)),
    "herplus": (HerPlusReplayBuffer, {}, lambda b, i, e: b._virtual_raw(i, e)),
    "dher-algorithm1": (DHERReplayBuffer, {"assembly": "algorithm1"},
                        lambda b, i, e: b.assemble(b.index.matches[:len(i)])),
    "dher-companion": (DHERReplayBuffer, {"assembly": "companion"},
                       lambda b, i, e: b.assemble_segments(b.index.matches[:len(i)])),
}


@pytest.fixture(scope="module")
def filled():
    venv = _snake_venv()
    buffers = {}
    for name, (cls, options, _) in RELABELLERS.items():
        buffer = cls(2000, venv.observation_space, venv.action_space, env=venv, n_envs=1, **SNAKE_FACTS, **options)
        _fill(buffer, venv)
        buffers[name] = buffer
    return buffers


@pytest.mark.parametrize("name", list(RELABELLERS))
def test_relabelled_samples_agree_with_their_own_observation(filled, name):
    buffer, relabelled = filled[name], RELABELLERS[name][2]
    np.random.seed(0)
    idx = np.random.choice(np.flatnonzero(buffer.ep_length[:, 0] > 0), size=200)
    obs, next_obs, _, rewards, dones = relabelled(buffer, idx, np.zeros_like(idx))
    assert len(rewards) > 50
    for part in (obs, next_obs):
        np.testing.assert_array_equal(part["observation"][:, 2:4], part["desired_goal"])
        np.testing.assert_array_equal(part["observation"][:, 4:6],
                                      part["observation"][:, 0:2] - part["desired_goal"])
        np.testing.assert_array_equal(part["observation"][:, 0:2], part["achieved_goal"])


@pytest.mark.parametrize("name", list(RELABELLERS))
def test_a_relabelled_success_is_done_in_every_method(filled, name):
    """Done = success for the new goal, or a stored time-limit end (kept terminal on Dy-Snake)."""
    buffer, relabelled = filled[name], RELABELLERS[name][2]
    np.random.seed(1)
    idx = np.random.choice(np.flatnonzero(buffer.ep_length[:, 0] > 0), size=400)
    obs, next_obs, _, rewards, dones = relabelled(buffer, idx, np.zeros_like(idx))
    success = np.all(next_obs["achieved_goal"] == next_obs["desired_goal"], axis=1)
    assert success.any() and (~success).any()
    np.testing.assert_array_equal(rewards, np.where(success, 0.0, -1.0))
    assert np.all(dones[success] == 1)
    # a non-success is done only where its stored transition was the time limit's end
    rest = ~success & (dones == 1)
    if rest.any():
        step = np.abs(next_obs["observation"][rest, 0:2] - obs["observation"][rest, 0:2]).sum(axis=1)
        assert np.all(step <= 1)  # a real transition of the snake
    assert rest.mean() < 0.2


def test_fetch_relabelling_is_unchanged_by_the_hook_and_the_done_rule(monkeypatch):
    """On Dy-Reaching (goal not in the observation, episodes run to the horizon) every relabelled
    batch equals the one built with plain goal replacement and the stored done flags."""
    from stable_baselines3.common.vec_env import VecNormalize
    from test_exactness import assert_same_samples, feed, make

    env = VecNormalize(DummyVecEnv([lambda: make_env("dy-reaching") for _ in range(2)]), norm_obs=True,
                       norm_reward=False, clip_obs=5.0, epsilon=1e-4, gamma=0.98)
    env.seed(3)
    for cls, kwargs in ((FastHerReplayBuffer, {}), (HerPlusReplayBuffer, {}),
                        (DHERReplayBuffer, {"distance_threshold": 0.05})):
        buffer = make(cls, env, size=600, **kwargs)
        feed(env, [buffer], 500, seed=1)
        np.random.seed(5)
        now = buffer.sample(256, env=env)

        def plain_goals(buf, obs, next_obs, goal, next_goal):
            obs["desired_goal"], next_obs["desired_goal"] = goal, next_goal

        with monkeypatch.context() as m:
            for module in ("dherbench.baselines.fast_buffer", "dherbench.baselines.herplus",
                           "dherbench.baselines.dher"):
                m.setattr(f"{module}.with_goals", plain_goals)
                m.setattr(f"{module}.relabelled_dones", lambda buf, next_obs, dones, goal: dones)
            np.random.seed(5)
            before = buffer.sample(256, env=env)
        assert_same_samples(now, before)


# 3 / assembly: hand-built episodes -----------------------------------------------------------------------------
def _hand_episode(buffer, snake_path, food_path, success_at=None):
    """Store one Dy-Snake episode: cells per step (len T + 1); a time-limit end unless it succeeds."""
    steps = len(snake_path) - 1
    for t in range(steps):
        def obs_at(k):
            s, f = np.asarray(snake_path[k], np.float32), np.asarray(food_path[k], np.float32)
            return {"observation": np.concatenate([s, f, s - f])[None], "achieved_goal": s[None],
                    "desired_goal": f[None]}
        last = t == steps - 1
        success = success_at == t
        info = {"is_success": float(success)}
        if last and not success:
            info["TimeLimit.truncated"] = True
        buffer.add(obs_at(t), obs_at(t + 1), np.array([[t % 4]]), np.array([0.0 if success else -1.0]),
                   np.array([last or success]), [info])


def _hand_buffer(**options):
    venv = _snake_venv()
    buffer = DHERReplayBuffer(500, venv.observation_space, venv.action_space, env=venv, n_envs=1,
                              **SNAKE_FACTS, **options)
    # episode 0: the snake runs right along y = 5, its own food far off (failed)
    snake0 = [(x, 5) for x in range(12)]
    food0 = [(0, (t + 7) % 8) for t in range(12)]
    # episode 1: the snake idles in a corner; its food runs down column 4 (failed)
    snake1 = [(7, 0)] * 12
    food1 = [(4, t % 8) for t in range(12)]
    # they meet: episode 0's snake at step 4 (next cell (4, 5)) is where episode 1's food is at step 5
    _hand_episode(buffer, [(min(x, 7), y) for x, y in snake0], food0)
    _hand_episode(buffer, snake1, food1)
    return buffer, snake0, food1


def test_companion_segments_from_hand_built_episodes():
    buffer, snake0, food1 = _hand_buffer(assembly="companion")
    row = np.array([0, 3, 1, 4])  # achieved of 0 after step 3 = (4, 5) = desired of 1 after step 4
    assert any(np.array_equal(r, row) for r in buffer.index.matches)
    obs, next_obs, actions, rewards, dones = buffer.assemble_segments(row[None])
    k = 4  # min(segment_length 8, p + 1, q + 1)
    assert len(rewards) == k
    np.testing.assert_array_equal(obs["achieved_goal"], [snake0[t] for t in range(0, 4)])
    np.testing.assert_array_equal(obs["desired_goal"], [food1[t] for t in range(1, 5)])
    np.testing.assert_array_equal(next_obs["desired_goal"], [food1[t] for t in range(2, 6)])
    np.testing.assert_array_equal(obs["observation"][:, 2:4], obs["desired_goal"])
    np.testing.assert_array_equal(next_obs["observation"][:, 4:6],
                                  next_obs["achieved_goal"] - next_obs["desired_goal"])
    np.testing.assert_array_equal(actions[:, 0], [0, 1, 2, 3])
    np.testing.assert_array_equal(rewards, [-1, -1, -1, 0])
    np.testing.assert_array_equal(dones, [0, 0, 0, 1])
    # a long match is cut to segment_length steps ending at the match
    buffer, snake0, food1 = _hand_buffer(assembly="companion", segment_length=2)
    obs, _, _, rewards, dones = buffer.assemble_segments(row[None])
    np.testing.assert_array_equal(obs["achieved_goal"], [snake0[2], snake0[3]])
    np.testing.assert_array_equal(rewards, [-1, 0])
    np.testing.assert_array_equal(dones, [0, 1])


def test_companion_segments_are_appended_to_a_whole_real_batch():
    buffer, *_ = _hand_buffer(assembly="companion", segments_per_batch=3)
    np.random.seed(0)
    batch = buffer.sample(10)
    matches = buffer.index.matches
    np.random.seed(0)
    buffer._draw(10)
    rows = matches[np.random.randint(len(matches), size=3)]
    lengths = np.minimum(8, np.minimum(rows[:, 1], rows[:, 3]) + 1)
    assert batch.rewards.shape[0] == 10 + lengths.sum()
    assert float(batch.rewards[10:].max()) == 0.0 and int(batch.dones[10:].sum()) >= 3


def test_algorithm1_from_hand_built_episodes():
    buffer, snake0, food1 = _hand_buffer(assembly="algorithm1")
    row = np.array([[0, 3, 1, 4]])
    np.random.seed(3)
    s = int(np.random.randint(0, 4))
    np.random.seed(3)
    obs, next_obs, _, rewards, dones = buffer.assemble(row)
    np.testing.assert_array_equal(obs["achieved_goal"], [snake0[3 - s]])
    np.testing.assert_array_equal(obs["desired_goal"], [food1[4 - s]])
    np.testing.assert_array_equal(next_obs["desired_goal"], [food1[4 - s + 1]])
    np.testing.assert_array_equal(obs["observation"][:, 2:4], obs["desired_goal"])
    assert rewards[0] == (0.0 if s == 0 else -1.0) and dones[0] == (1.0 if s == 0 else 0.0)


def test_bad_assembly_is_a_one_line_error():
    with pytest.raises(ValueError, match="assembly must be one of algorithm1, companion"):
        _hand_buffer(assembly="paper")


def test_assembly_defaults_per_task_are_in_the_effective_configuration():
    snake = RunConfig("dy-snake", "dher").resolved().effective()
    reach = RunConfig("dy-reaching", "dher").resolved().effective()
    assert snake["replay"]["options"]["assembly"] == "companion"
    assert snake["replay"]["options"]["handle_timeout_termination"] is False
    assert reach["replay"]["options"]["assembly"] == "algorithm1"
    assert reach["replay"]["options"]["handle_timeout_termination"] is True
    algorithm1 = RunConfig("dy-snake", "dher", hyperparameters=(("replay.assembly", "algorithm1"),))
    assert algorithm1.run_id != RunConfig("dy-snake", "dher").run_id
    assert RunConfig("dy-snake", "dher", hyperparameters=(("replay.assembly", "companion"),)).run_id == \
        RunConfig("dy-snake", "dher").run_id


# 4. DQN settings -----------------------------------------------------------------------------------------------
def test_dqn_defaults_are_the_companions():
    arguments = RunConfig("dy-snake", "plain").resolved().effective()["algorithm"]["arguments"]
    assert arguments["gamma"] == 1.0 and arguments["double_q"] is True
    parameters = RunConfig("dy-snake", "plain").resolved().effective()["task"]["parameters"]
    assert parameters["step_order"] == "snake_first"


def _dqn(cls, **kwargs):
    env = DummyVecEnv([lambda: make_env("dy-snake", width=8, height=8)])
    return cls("MultiInputPolicy", env, learning_starts=50, target_update_interval=40, batch_size=16, gamma=0.9,
               policy_kwargs={"net_arch": [16]}, seed=0, device="cpu", **kwargs)


class _SB3Update(CompanionDQN):
    """CompanionDQN as it was before double_q: SB3's own ``train``."""

    train = DQN.train


def test_double_q_off_is_sb3s_own_update():
    ours = _dqn(CompanionDQN, double_q=False)
    ours.learn(400)  # each model seeds the global generators when built: build, then learn, one at a time
    stock = _dqn(_SB3Update)
    stock.learn(400)
    for a, b in zip(ours.policy.state_dict().values(), stock.policy.state_dict().values()):
        assert th.equal(a, b)
    for a, b in zip(ours.policy.optimizer.state_dict()["state"].values(),
                    stock.policy.optimizer.state_dict()["state"].values()):
        assert all(th.equal(a[k], b[k]) for k in a)


def test_double_q_target_uses_the_online_argmax_valued_by_the_target_net():
    model = _dqn(CompanionDQN, double_q=True)
    model.learn(200)
    np.random.seed(4)
    data = model.replay_buffer.sample(16, env=None)
    th.manual_seed(0)
    with th.no_grad():  # a target net unlike the online one, so the two targets differ on this batch
        for p in model.q_net_target.parameters():
            p.add_(th.randn_like(p))
    q_net, q_target = copy.deepcopy(model.q_net), copy.deepcopy(model.q_net_target)
    with th.no_grad():
        best = q_net(data.next_observations).argmax(dim=1, keepdim=True)
        target = data.rewards + (1 - data.dones) * 0.9 * q_target(data.next_observations).gather(1, best)
        expected = F.smooth_l1_loss(q_net(data.observations).gather(1, data.actions.long()), target).item()
    model.replay_buffer.sample = lambda batch_size, env=None: data
    model.train(1, 16)
    assert model.logger.name_to_value["train/loss"] == expected
    # and it is not SB3's target on this batch
    with th.no_grad():
        sb3_target = data.rewards + (1 - data.dones) * 0.9 * q_target(data.next_observations).max(1, keepdim=True)[0]
        sb3_loss = F.smooth_l1_loss(q_net(data.observations).gather(1, data.actions.long()), sb3_target).item()
    assert sb3_loss != expected


@pytest.mark.parametrize("double_q", [True, False])
def test_squared_td_loss_is_the_mean_squared_td_error_on_the_same_target(double_q):
    model = _dqn(CompanionDQN, double_q=double_q, td_loss="squared")
    model.learn(200)
    np.random.seed(5)
    data = model.replay_buffer.sample(16, env=None)
    th.manual_seed(1)
    with th.no_grad():  # a target net unlike the online one, so the double-Q and SB3 targets differ
        for p in model.q_net_target.parameters():
            p.add_(th.randn_like(p))
    q_net, q_target = copy.deepcopy(model.q_net), copy.deepcopy(model.q_net_target)
    with th.no_grad():
        values = q_target(data.next_observations)
        if double_q:
            next_q = values.gather(1, q_net(data.next_observations).argmax(dim=1, keepdim=True))
        else:
            next_q = values.max(1, keepdim=True)[0]
        target = data.rewards + (1 - data.dones) * 0.9 * next_q
        current = q_net(data.observations).gather(1, data.actions.long())
        expected = ((current - target) ** 2).mean().item()
        huber = F.smooth_l1_loss(current, target).item()
    model.replay_buffer.sample = lambda batch_size, env=None: data
    model.train(1, 16)
    assert model.logger.name_to_value["train/loss"] == pytest.approx(expected, rel=1e-6) and expected != huber


def test_huber_td_loss_is_the_update_of_before():
    """td_loss="huber" (the default) is bit for bit the update before the setting existed, with and without
    double Q: SB3's own ``train``, and the double-Q path that a test above checks by hand."""
    ours = _dqn(CompanionDQN, double_q=False, td_loss="huber")
    ours.learn(400)
    stock = _dqn(_SB3Update)
    stock.learn(400)
    assert all(th.equal(a, b) for a, b in zip(ours.policy.state_dict().values(), stock.policy.state_dict().values()))
    named = _dqn(CompanionDQN, double_q=True, td_loss="huber")  # build, then learn, one at a time (seeding)
    named.learn(400)
    default = _dqn(CompanionDQN, double_q=True)
    default.learn(400)
    assert all(th.equal(a, b) for a, b in zip(named.policy.state_dict().values(), default.policy.state_dict().values()))


def test_td_loss_is_recorded_and_in_the_run_id_only_where_it_departs_from_huber():
    from dherbench.experiment.config import config_hash

    plain = RunConfig("dy-snake", "plain").resolved()
    effective = plain.effective()
    assert effective["algorithm"]["arguments"]["td_loss"] == "huber"  # recorded in the effective configuration
    # the id is the one of before the setting existed (the configuration without it), pinned here
    del effective["algorithm"]["arguments"]["td_loss"]
    assert plain.run_id == config_hash(effective) == "791a32f3ebe0"
    assert RunConfig("dy-snake", "plain", hyperparameters=(("td_loss", "huber"),)).resolved() == plain
    squared = RunConfig("dy-snake", "plain", hyperparameters=(("td_loss", "squared"),)).resolved()
    assert squared.run_id != plain.run_id
    assert squared.effective()["algorithm"]["arguments"]["td_loss"] == "squared"
    # a run stored before the setting existed is reproduced under its own id
    saved = {"run_id": plain.run_id, **plain.to_dict(), "effective": effective}
    assert RunConfig.reproducing(saved).run_id == plain.run_id


def test_bad_td_loss_is_a_one_line_error():
    from dherbench.experiment import train

    with pytest.raises(ValueError, match="unknown td_loss 'l1'; choose one of huber, squared"):
        train.build_run(RunConfig("dy-snake", "plain", hyperparameters=(("td_loss", "l1"),)))


@pytest.mark.parametrize("grid", ["snake", "herplus"])
def test_snake_grids_run_every_cell_with_both_td_losses(grid):
    from dherbench.experiment.grid import expand, load_grid

    runs = expand(load_grid(grid))[0]
    losses = [dict(r.hyperparameters).get("td_loss", "huber") for r in runs]
    assert losses.count("huber") == losses.count("squared") == len(runs) // 2
    cells = {(r.method, tuple(sorted((k, v) for k, v in r.hyperparameters if k != "td_loss"))) for r in runs}
    for method, rest in cells:  # each cell in both readings, every seed
        for loss in ("huber", "squared"):
            seeds = {r.seed for r in runs if r.method == method and dict(r.hyperparameters).get("td_loss", "huber")
                     == loss and tuple(sorted((k, v) for k, v in r.hyperparameters if k != "td_loss")) == rest}
            assert seeds == set(range(5))
    both = {r.run_id for g in ("snake", "herplus") for r in expand(load_grid(g))[0]}
    # the snake and herplus grids: 7 cells x 2 losses x 5 seeds (DQN and DHER shared by the two grids)
    assert len(both) == 70


# schedule -------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("grid", ["snake", "herplus"])
def test_snake_grids_run_the_companions_budget_and_smoke_stays_short(grid):
    from dherbench.experiment.grid import expand, load_grid

    full = expand(load_grid(grid))[0][0]
    assert (full.epochs, full.episodes_per_epoch, full.test_episodes) == (200, 20, 10)
    effective = full.resolved().effective()
    assert effective["algorithm"]["arguments"]["planned_total_steps"] == 200_000
    smoke = expand(load_grid(grid), smoke=True)[0][0]
    assert smoke.epochs * smoke.episodes_per_epoch <= 20

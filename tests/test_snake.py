"""Dy-Snake: API conformance, dynamics, rewards, validation and rendering."""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils.env_checker import check_env

from dherbench.environments.dy_snake import CELL_PX, FOOD_COLOR, SNAKE_COLOR, SNAKE_PRESETS, DySnakeEnv
from dherbench.environments.laws import GridStepLaw

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3


def make_spec(**kwargs) -> EnvSpec:
    """A spec without registering, so check_env can test every render mode."""
    return EnvSpec(id="DySnakeTest-v0", entry_point=DySnakeEnv, max_episode_steps=50, kwargs=kwargs)


def place(env: DySnakeEnv, snake, food) -> None:
    env._snake = np.array(snake, dtype=np.int64)
    env._food = np.array(food, dtype=np.int64)
    env._reached = False


@pytest.mark.parametrize("preset", sorted(SNAKE_PRESETS))
def test_check_env_passes_without_warnings(preset):
    env = gym.make(make_spec(**SNAKE_PRESETS[preset], render_mode="rgb_array")).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=False)


def test_presets_and_spaces():
    env = DySnakeEnv(**SNAKE_PRESETS["companion"])
    assert env.action_space == gym.spaces.Discrete(5)
    obs_box = env.observation_space["observation"]
    np.testing.assert_array_equal(obs_box.low, [0, 0, 0, 0, -19, -19])
    np.testing.assert_array_equal(obs_box.high, [19, 19, 19, 19, 19, 19])
    paper = DySnakeEnv(**SNAKE_PRESETS["paper"])
    assert paper.action_space.n == 4
    np.testing.assert_array_equal(paper.observation_space["desired_goal"].high, [29, 39])
    np.testing.assert_array_equal(paper.observation_space["observation"].low[4:], [-29, -39])
    assert DySnakeEnv.terminates_on_success is True


def rollout(env, actions, seed=None):
    out = []
    if seed is not None:
        obs, info = env.reset(seed=seed)
        out.append((obs, None, None))
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append((obs, reward, terminated))
        assert not truncated
        if terminated:
            break
    return out


def assert_same(traj_a, traj_b):
    assert len(traj_a) == len(traj_b)
    for (oa, ra, ta), (ob, rb, tb) in zip(traj_a, traj_b):
        for key in oa:
            np.testing.assert_array_equal(oa[key], ob[key])
        assert ra == rb and ta == tb


def test_same_seed_same_trajectory_and_pickle_continues_identically():
    actions = np.random.default_rng(0).integers(0, 5, size=40)
    env_a, env_b = DySnakeEnv(n_actions=5), DySnakeEnv(n_actions=5)
    assert_same(rollout(env_a, actions, seed=7), rollout(env_b, actions, seed=7))

    env = DySnakeEnv(n_actions=5, width=6, height=5)
    env.reset(seed=3)
    rollout(env, actions[:3])
    clone = pickle.loads(pickle.dumps(env))
    assert clone.goal_law == env.goal_law
    assert_same(rollout(env, actions[3:]), rollout(clone, actions[3:]))
    # The generator travelled too: unseeded resets after the round trip agree.
    for _ in range(5):
        obs_env, obs_clone = env.reset()[0], clone.reset()[0]
        for key in obs_env:
            np.testing.assert_array_equal(obs_env[key], obs_clone[key])


def test_reset_starts_on_distinct_cells_within_the_grid():
    env = DySnakeEnv(width=2, height=2)
    for seed in range(30):
        obs, info = env.reset(seed=seed)
        assert not np.array_equal(obs["achieved_goal"], obs["desired_goal"])
        assert env.observation_space.contains(obs)
        assert info["is_success"] == 0.0 and info["goal_law"] == env.goal_law


@pytest.mark.parametrize("velocity", [1, 2, 3])
def test_food_wraps_by_velocity_cells_per_step(velocity):
    env = DySnakeEnv(width=5, height=7, velocity=velocity, n_actions=5)
    env.reset(seed=0)
    place(env, snake=(0, 0), food=(3, 5))
    y = 5
    for _ in range(6):
        obs, *_, info = env.step(0)  # no-op keeps the snake away from the food's column
        y = (y + velocity) % 7
        np.testing.assert_array_equal(obs["desired_goal"], [3, y])
        assert info["goal_law"] == GridStepLaw((0, 1), velocity, (5, 7))
    # Along another direction: left wraps onto the right edge.
    env = DySnakeEnv(width=5, height=7, velocity=velocity, direction=(-1, 0), n_actions=5)
    env.reset(seed=0)
    place(env, snake=(0, 6), food=(0, 2))
    obs, *_ = env.step(0)
    np.testing.assert_array_equal(obs["desired_goal"], [(0 - velocity) % 5, 2])


def test_snake_moves_and_is_clipped_at_borders():
    env = DySnakeEnv(width=4, height=3)
    env.reset(seed=0)
    place(env, snake=(0, 0), food=(3, 1))
    expectations = [(UP, (0, 0)), (LEFT, (0, 0)), (RIGHT, (1, 0)), (DOWN, (1, 1)), (DOWN, (1, 2)), (DOWN, (1, 2))]
    for action, cell in expectations:
        obs, *_ = env.step(action)
        np.testing.assert_array_equal(obs["achieved_goal"], cell)
        np.testing.assert_array_equal(obs["observation"][:2], cell)
        np.testing.assert_array_equal(obs["observation"][4:], obs["achieved_goal"] - obs["desired_goal"])
        assert env.observation_space.contains(obs)
    place(env, snake=(3, 2), food=(0, 0))
    obs, *_ = env.step(RIGHT)
    np.testing.assert_array_equal(obs["achieved_goal"], (3, 2))


def test_terminates_when_snake_steps_onto_food():
    env = DySnakeEnv(width=6, height=6)
    env.reset(seed=0)
    # Food at (2, 1) drifts to (2, 2); the snake at (1, 2) steps right onto it.
    place(env, snake=(1, 2), food=(2, 1))
    obs, reward, terminated, truncated, info = env.step(RIGHT)
    assert terminated and not truncated
    assert reward == 0.0 and info["is_success"] == 1.0
    np.testing.assert_array_equal(obs["achieved_goal"], obs["desired_goal"])
    # Frozen once reached: a further (undefined-by-gymnasium) step leaves the food.
    obs, *_ = env.step(UP)
    np.testing.assert_array_equal(obs["desired_goal"], (2, 2))
    # A miss is not terminal and costs -1 (sparse).
    place(env, snake=(1, 2), food=(2, 0))
    obs, reward, terminated, _, info = env.step(RIGHT)
    assert not terminated and reward == -1.0 and info["is_success"] == 0.0


def test_seeded_steering_reaches_food_within_time_limit():
    # Companion action set: align columns, then wait (no-op) for the food to drift in.
    env = gym.make(make_spec(**SNAKE_PRESETS["companion"]))
    noop, up, down, left, right = range(5)
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        for _ in range(50):
            (sx, sy), (fx, fy) = obs["achieved_goal"], obs["desired_goal"]
            next_fy = (fy + 1) % 20  # aim at its next cell (under either step order a catch is possible there)
            if sx != fx:
                action = right if fx > sx else left
            elif next_fy == sy + 1:
                action = down
            elif next_fy == sy - 1:
                action = up
            else:
                action = noop
            obs, reward, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        assert terminated and not truncated and info["is_success"] == 1.0 and reward == 0.0


@pytest.mark.parametrize("reward_type", ["sparse", "dense", "dense2"])
def test_rewards_match_formulas_on_batches(reward_type):
    env = DySnakeEnv(width=5, height=5, reward_type=reward_type)
    rng = np.random.default_rng(1)
    achieved = rng.integers(0, 5, size=(64, 3, 2)).astype(np.float32)
    desired = rng.integers(0, 5, size=(64, 3, 2)).astype(np.float32)
    desired[::4] = achieved[::4]  # plenty of successes
    d = np.abs(achieved - desired).sum(-1)
    expected = {"sparse": -(d != 0).astype(np.float64), "dense": -d, "dense2": -d + (d == 0)}[reward_type]
    reward = env.compute_reward(achieved, desired, {})
    assert reward.shape == (64, 3)
    np.testing.assert_allclose(reward, expected)
    sparse = DySnakeEnv(width=5, height=5).compute_reward(achieved, desired, {})
    np.testing.assert_array_equal(env.compute_terminated(achieved, desired, {}), sparse == 0)
    assert not env.compute_truncated(achieved, desired, {}).any()
    assert env.compute_truncated(achieved, desired, {}).shape == (64, 3)


def test_step_reward_and_is_success_agree_with_compute_reward():
    for reward_type in ("sparse", "dense", "dense2"):
        env = DySnakeEnv(width=4, height=4, n_actions=5, reward_type=reward_type)
        sparse = DySnakeEnv(width=4, height=4)
        env.reset(seed=5)
        for a in np.random.default_rng(2).integers(0, 5, size=30):
            obs, reward, terminated, _, info = env.step(a)
            ag, dg = obs["achieved_goal"], obs["desired_goal"]
            assert reward == float(env.compute_reward(ag, dg, info))
            assert info["is_success"] == float(sparse.compute_reward(ag, dg, info) == 0)
            assert terminated == bool(info["is_success"])
            if terminated:
                env.reset()


def test_law_backward_inverts_forward_with_wrap():
    law = DySnakeEnv(width=7, height=5, velocity=3, direction=(1, -2)).goal_law
    assert law == GridStepLaw((1, -2), 3, (7, 5))
    rng = np.random.default_rng(3)
    cells = np.stack([rng.integers(0, 7, 100), rng.integers(0, 5, 100)], axis=-1)
    k = rng.integers(0, 20, 100)
    moved = law.forward(cells, k)
    assert (moved >= 0).all() and (moved[:, 0] < 7).all() and (moved[:, 1] < 5).all()
    np.testing.assert_array_equal(law.backward(moved, k), cells)
    # A path of single steps ends where k steps at once do.
    point = cells[0]
    for _ in range(13):
        point = law.forward(point, 1)
    np.testing.assert_array_equal(point, law.forward(cells[0], 13))
    np.testing.assert_array_equal(law.backward(point, 13), cells[0])


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        (dict(width=0, height=0), ">= 2"),
        (dict(width=30, height=0), "height must be an integer >= 2"),
        (dict(width=1), "width must be an integer >= 2"),
        (dict(width=2.5), ">= 2"),
        (dict(n_actions=3), "4 "),
        (dict(velocity=0), "positive integer (>= 1)"),
        (dict(velocity=-1), "positive integer (>= 1)"),
        (dict(velocity=float("nan")), "positive integer (>= 1)"),
        (dict(velocity=0.5), "positive integer (>= 1)"),
        (dict(reward_type="shaped"), "sparse, dense, dense2"),
        (dict(direction=(0, 0)), "non-zero integer 2-vector"),
        (dict(direction=(0.5, 1)), "non-zero integer 2-vector"),
        (dict(direction=(0, 1, 0)), "non-zero integer 2-vector"),
        (dict(distance_threshold=-1), ">= 0"),
        (dict(render_mode="human"), "rgb_array"),
    ],
)
def test_bad_parameters_raise_one_line_value_error(kwargs, fragment):
    with pytest.raises(ValueError) as excinfo:
        DySnakeEnv(**kwargs)
    message = str(excinfo.value)
    assert fragment in message and "\n" not in message
    if "velocity" in kwargs:
        assert "velocity on Dy-Snake is cells per step, a positive integer" in message


def test_integral_floats_are_accepted():
    env = DySnakeEnv(width=10.0, height=12, velocity=2.0, direction=(0.0, 1.0))
    assert env.goal_law == GridStepLaw((0, 1), 2, (10, 12))


def test_render_draws_grid_snake_and_food():
    env = DySnakeEnv(width=6, height=4, render_mode="rgb_array")
    env.reset(seed=0)
    place(env, snake=(1, 2), food=(4, 0))
    img = env.render()
    assert img.dtype == np.uint8 and img.shape == (4 * CELL_PX, 6 * CELL_PX, 3)
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 1
    centre = CELL_PX // 2
    np.testing.assert_array_equal(img[0 * CELL_PX + centre, 4 * CELL_PX + centre], FOOD_COLOR)
    np.testing.assert_array_equal(img[2 * CELL_PX + centre, 1 * CELL_PX + centre], SNAKE_COLOR)
    r, g, b = (int(c) for c in FOOD_COLOR)
    assert r > 150 and g < 80 and b < 80
    # At success both stay visible.
    place(env, snake=(3, 3), food=(3, 3))
    img = env.render()
    np.testing.assert_array_equal(img[3 * CELL_PX + centre, 3 * CELL_PX + centre], FOOD_COLOR)
    np.testing.assert_array_equal(img[3 * CELL_PX + 1, 3 * CELL_PX + 1], SNAKE_COLOR)


def test_render_without_mode_returns_none():
    env = DySnakeEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning):
        assert env.render() is None

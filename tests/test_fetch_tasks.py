"""The three Fetch tasks: moving goals, the paper's rewards, workspace, API contracts."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import dherbench  # noqa: F401  (registers the tasks)
from dherbench.environments import TASKS, CircleLaw, LineLaw, make_env
from dherbench.environments.fetch_base import REACH_REGION, TABLE_REGION

FETCH = ["dy-reaching", "dy-circling", "dy-pushing"]
SWEEP = (0.001, 0.011, 0.016)


def _max_sweep_velocity(task):
    vmax = TASKS[task].velocity_limit({"goal_start": "ours"})
    return max(v for v in SWEEP if vmax is None or v <= vmax)


def _goal_path(env, seed, steps=50):
    """The goal's positions over an episode, with the gripper held still."""
    obs, _ = env.reset(seed=seed)
    goals = [obs["desired_goal"]]
    for _ in range(steps):
        obs, *_ = env.step(np.zeros(4, dtype=np.float32))
        goals.append(obs["desired_goal"])
    return np.array(goals)


@pytest.mark.parametrize("task", list(TASKS))
def test_env_checker_passes(task):
    env = make_env(task)
    check_env(env.unwrapped, skip_render_check=True)


def test_make_by_gymnasium_id_with_velocity():
    env = gym.make("dherbench/DyReaching-v0", velocity=0.016)
    assert env.unwrapped.velocity == 0.016 and env.unwrapped.horizon == 50
    env.reset(seed=0)
    truncated = [env.step(env.action_space.sample())[3] for _ in range(50)]
    assert truncated == [False] * 49 + [True]  # the task ends its own episodes at its horizon


@pytest.mark.parametrize("task", list(TASKS))
def test_same_seed_same_trajectory_and_pickle(task):
    def rollout(env):
        env.action_space.seed(3)
        obs, _ = env.reset(seed=7)
        out = [obs["observation"].copy(), obs["desired_goal"].copy()]
        for _ in range(10):
            obs, r, term, trunc, _ = env.step(env.action_space.sample())
            out += [obs["observation"].copy(), obs["desired_goal"].copy(), np.array([r, term])]
            if term:
                break
        return out

    a, b = rollout(make_env(task)), rollout(make_env(task))
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
    clone = pickle.loads(pickle.dumps(make_env(task)))
    c = rollout(clone)
    assert all(np.array_equal(x, y) for x, y in zip(a, c))


# Every constructor parameter off its default, and a keyword the task passes on to gymnasium-robotics' parent.
_OFF_DEFAULT = {
    "dy-reaching": dict(velocity=0.005, reward_type="dense", distance_threshold=0.02, freeze="off", goal_start="ours",
                        direction=(1.0, 1.0, 0.0), start_jitter=0.05, horizon=40),
    "dy-circling": dict(velocity=0.02, reward_type="dense2", distance_threshold=0.02, freeze="permanent",
                        goal_start="ours", radius=0.08, center_jitter=0.02, speed_unit="arc", horizon=40),
    "dy-pushing": dict(velocity=0.005, reward_type="dense", distance_threshold=0.02, freeze="off", goal_start="ours",
                       direction=(0.0, -1.0, 0.0), start_jitter=0.10, horizon=40),
}


@pytest.mark.parametrize("task", FETCH)
def test_a_fetch_task_unpickles_to_an_env_built_with_every_one_of_its_arguments(task):
    """Pickling rebuilds the env from its constructor's arguments by name (``EzPickle``): each one, and a keyword
    for the parent, comes back as given, and the clone runs the episode the original runs."""
    kwargs = _OFF_DEFAULT[task]
    assert set(kwargs) == set(TASKS[task].parameters()), "a new parameter: give it an off-default value here"
    env = make_env(task, **kwargs, width=64, height=48).unwrapped
    clone = pickle.loads(pickle.dumps(env))
    assert type(clone) is type(env) and clone is not env
    assert clone._ezpickle_kwargs == {**kwargs, "width": 64, "height": 48} and not clone._ezpickle_args
    for name, value in kwargs.items():
        assert getattr(clone, name) == getattr(env, name) == value, name
    assert (clone.width, clone.height) == (64, 48)
    paths = [_goal_path(e, seed=5, steps=10) for e in (env, clone)]
    assert np.array_equal(*paths)


@pytest.mark.parametrize("task", FETCH)
@pytest.mark.parametrize("velocity", [0.001, 0.011])
def test_goal_moves_exactly_velocity_per_step(task, velocity):
    env = make_env(task, velocity=velocity, freeze="off", **({"speed_unit": "arc"} if task == "dy-circling" else {})
                   ).unwrapped
    path = _goal_path(env, seed=0)
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    if task == "dy-circling":  # a chord of an arc of length v: 2 r sin(v / 2r)
        r = env.radius
        expected = 2 * r * np.sin(velocity / (2 * r))
    else:
        expected = velocity
    np.testing.assert_allclose(steps, expected, rtol=1e-5, atol=1e-7)
    # and follows its law exactly
    law = env.goal_law
    np.testing.assert_allclose(path[1:], law.forward(path[:-1], 1), atol=1e-6)


def test_circle_angle_unit_is_companion_radians():
    env = make_env("dy-circling", velocity=0.011, speed_unit="angle", freeze="off").unwrapped
    path = _goal_path(env, seed=0, steps=5)
    assert env.goal_law.angular_speed == pytest.approx(-0.011)  # the companion's circle turns clockwise
    chord = 2 * env.radius * np.sin(0.011 / 2)
    np.testing.assert_allclose(np.linalg.norm(np.diff(path, axis=0), axis=1), chord, rtol=1e-5)


@pytest.mark.parametrize("task", FETCH)
def test_permanent_freeze_keeps_the_goal_where_it_was_reached(task):
    env = make_env(task, velocity=0.011, freeze="permanent").unwrapped
    obs, _ = env.reset(seed=1)
    # put the goal one law step before the achieved goal, so the next move lands on it
    env.goal = env.goal_law.backward(obs["achieved_goal"], 1)
    obs, reward, _, _, info = env.step(np.zeros(4, dtype=np.float32))
    assert info["is_success"] == 1.0 and reward == 0.0
    caught = obs["desired_goal"].copy()
    for _ in range(5):
        obs, *_ = env.step(np.array([1.0, 1.0, 0.0, 0.0], dtype=np.float32))
        np.testing.assert_array_equal(obs["desired_goal"], caught)


def test_laws_backward_inverts_forward():
    rng = np.random.default_rng(0)
    points = rng.uniform(-1, 1, size=(100, 3))
    k = rng.integers(0, 60, size=100)
    for law in (LineLaw((0.0, 1.0, 0.0), 0.011), LineLaw((1.0, 2.0, 0.0), 0.016), CircleLaw((1.3, 0.75), 0.11)):
        np.testing.assert_allclose(law.backward(law.forward(points, k), k), points, atol=1e-12)
        np.testing.assert_allclose(law.forward(points, 3), law.forward(law.forward(points, 1), 2), atol=1e-12)


@pytest.mark.parametrize("task", FETCH)
@pytest.mark.parametrize("reward_type", ["sparse", "dense", "dense2"])
def test_rewards_match_paper_formulas_on_batches(task, reward_type):
    env = make_env(task, reward_type=reward_type).unwrapped
    rng = np.random.default_rng(1)
    achieved = rng.uniform(0, 0.03, size=(500, 3))
    desired = rng.uniform(0, 0.03, size=(500, 3))
    desired[:50] = achieved[:50]  # some exact hits
    d = np.linalg.norm(achieved - desired, axis=-1)
    expected = {"sparse": -(d > 0.01).astype(float), "dense": -d,
                "dense2": np.where(d <= 0.01, -d + 1.0, -d)}[reward_type]
    np.testing.assert_allclose(env.compute_reward(achieved, desired, {}), expected, rtol=1e-6, atol=1e-7)
    success = env._is_success(achieved, desired)
    sparse = make_env(task).unwrapped.compute_reward(achieved, desired, {})
    np.testing.assert_array_equal(success == 1.0, sparse == 0.0)


@pytest.mark.parametrize("task", FETCH)
def test_goal_path_stays_in_workspace_for_the_sweep(task):
    """Our goal start (``goal_start="ours"``) fits the whole path in the workspace."""
    velocity = _max_sweep_velocity(task)
    env = make_env(task, velocity=velocity, freeze="off", goal_start="ours").unwrapped
    region = TABLE_REGION if task == "dy-pushing" else REACH_REGION
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        path = env.goal_law.forward(obs["desired_goal"], np.arange(51))
        assert np.all(path >= region[0] - 1e-9) and np.all(path <= region[1] + 1e-9), (seed, path.min(0), path.max(0))


def test_pushing_rejects_a_velocity_whose_path_leaves_the_table():
    with pytest.raises(ValueError, match=r"valid range \(0, 0.0130\]"):
        make_env("dy-pushing", velocity=0.016, goal_start="ours")


def test_reach_region_is_reachable_by_the_gripper():
    """The measurement behind REACH_REGION: the gripper gets within eps of its corners."""
    env = make_env("dy-reaching").unwrapped
    z = env.initial_gripper_xpos[2]
    low, high = REACH_REGION
    for x in (low[0], high[0]):
        for y in (low[1], high[1]):
            env.reset(seed=0)
            target = np.array([x, y, z])
            for _ in range(100):
                grip = env._get_obs()["achieved_goal"]
                action = np.clip((target - grip) / 0.05 * 2, -1, 1)
                env.step(np.r_[action, 0.0].astype(np.float32))
            assert np.linalg.norm(env._get_obs()["achieved_goal"] - target) < env.distance_threshold, (x, y)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(velocity=-0.01), "velocity must be a finite number > 0"),
        (dict(velocity=float("nan")), "velocity must be a finite number > 0"),
        (dict(velocity=0.0), "velocity must be a finite number > 0"),
        (dict(reward_type="shaped"), "choose one of sparse, dense, dense2"),
        (dict(distance_threshold=-1), "distance_threshold must be a finite number >= 0"),
        (dict(velocity=0.05, goal_start="ours"), r"valid range \(0, 0.0200\]"),
        (dict(freeze="always"), "unknown freeze 'always'; choose one of recheck, permanent, off"),
        (dict(goal_start="random"), "unknown goal_start 'random'; choose one of companion, ours"),
    ],
)
def test_bad_parameters_raise_clear_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_env("dy-reaching", **kwargs)


def test_circling_rejects_unknown_speed_unit():
    with pytest.raises(ValueError, match="choose one of arc, angle"):
        make_env("dy-circling", speed_unit="degrees")


@pytest.mark.parametrize("task", FETCH)
def test_render_rgb_array_draws_the_target_at_the_goal(task):
    env = make_env(task, render_mode="rgb_array", width=96, height=96).unwrapped
    env.reset(seed=0)
    env.step(np.zeros(4, dtype=np.float32))
    frame = env.render()
    assert frame.shape == (96, 96, 3) and frame.dtype == np.uint8 and frame.std() > 1.0
    site = env.model.site("target0").id
    np.testing.assert_allclose(env.data.site_xpos[site], env.goal, atol=1e-6)


@pytest.mark.parametrize("task, plain", [("dy-reaching", "FetchReach-v4"), ("dy-pushing", "FetchPush-v4")])
def test_observations_equal_the_plain_fetch_env_bit_for_bit(task, plain):
    """The cached joint lookup changes speed, not values."""
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    ours, theirs = make_env(task).unwrapped, gym.make(plain).unwrapped
    ours.reset(seed=0)
    theirs.reset(seed=0)
    # same physical start (the goal and, for pushing, the object start differ by design)
    theirs.data.qpos[:] = ours.data.qpos
    theirs.data.qvel[:] = ours.data.qvel
    theirs._mujoco.mj_forward(theirs.model, theirs.data)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(30, 4)).astype(np.float32)
    for a in actions:
        o1, *_ = ours.step(a)
        o2, *_ = theirs.step(a)
        np.testing.assert_array_equal(o1["observation"], o2["observation"])
        np.testing.assert_array_equal(o1["achieved_goal"], o2["achieved_goal"])


@pytest.mark.parametrize("task", FETCH)
def test_envs_sharing_a_compiled_model_step_as_if_alone(task):
    """Two envs of one process share the compiled model; interleaved stepping (and a render
    between steps) gives each the trajectory an env with a model of its own gives."""
    from dherbench.environments import fetch_base as fetch

    def actions(seed):
        return np.random.default_rng(seed).uniform(-1, 1, size=(60, 4)).astype(np.float32)

    def observe(obs, reward):
        return [obs["observation"].copy(), obs["achieved_goal"].copy(), obs["desired_goal"].copy(), np.array([reward])]

    a = make_env(task, render_mode="rgb_array", width=64, height=64)
    b = make_env(task, render_mode="rgb_array", width=64, height=64)
    assert a.unwrapped.model is b.unwrapped.model
    trace = [observe(a.reset(seed=1)[0], 0.0)]
    b.reset(seed=2)
    for x, y in zip(actions(1), actions(2)):
        obs, reward, *_ = a.step(x)
        trace.append(observe(obs, reward))
        b.step(y)
        b.render()  # writes the shared model's target site
    saved = dict(fetch._COMPILED_MODELS)
    fetch._COMPILED_MODELS.clear()
    try:
        alone = make_env(task, render_mode="rgb_array", width=64, height=64)
        assert alone.unwrapped.model is not a.unwrapped.model
        expected = [observe(alone.reset(seed=1)[0], 0.0)]
        for x in actions(1):
            obs, reward, *_ = alone.step(x)
            expected.append(observe(obs, reward))
    finally:
        fetch._COMPILED_MODELS.clear()
        fetch._COMPILED_MODELS.update(saved)
    for got, want in zip(trace, expected):
        for g, w in zip(got, want):
            np.testing.assert_array_equal(g, w)

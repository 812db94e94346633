"""The companion code's task and learner semantics as settings (0.2.0), and ours one switch away.

Task settings (all three Fetch tasks): ``goal_start`` (companion / ours) and
``freeze`` (recheck / permanent / off). Learner settings: ``goal_view`` (live /
initial), ``normalizer`` (baselines / vecnormalize), and ``CompanionDDPG``'s
``next_goal`` (next / current). With the settings of before (ours, permanent,
vecnormalize, next) the code computes bit for bit what commit 94a65c1 computed.
"""

import hashlib

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.vec_env import DummyVecEnv

from dherbench.baselines.goal_view import InitialGoalView
from dherbench.baselines.normalizer import BaselinesNormalize, SumMeanStd
from dherbench.environments import TASKS, make_env
from dherbench.environments.fetch_base import COMPANION_GOAL_Z, REACH_REGION, TABLE_REGION
from dherbench.experiment import train
from dherbench.experiment.config import RunConfig

FETCH = ["dy-reaching", "dy-circling", "dy-pushing"]
N = 400  # resets per start-distribution test


def _starts(task, n=N, **kwargs):
    """(start goals, laws, env) over ``n`` seeded resets."""
    env = make_env(task, **kwargs).unwrapped
    goals, laws = [], []
    for seed in range(n):
        obs, _ = env.reset(seed=seed)
        goals.append(obs["desired_goal"].copy())
        laws.append(env.goal_law)
    return np.array(goals), laws, env


def _assert_uniform(x, low, high):
    """Samples of U(low, high): inside the range, mean and variance within 4 standard errors, both ends reached."""
    n, width = len(x), high - low
    assert np.all(x >= low - 1e-12) and np.all(x <= high + 1e-12), (x.min(), x.max())
    assert abs(x.mean() - (low + high) / 2) < 4 * width / np.sqrt(12 * n)
    # var of U is w^2/12; the sample variance's std is about w^2 / sqrt(180 n)
    assert abs(x.var() - width ** 2 / 12) < 4 * width ** 2 / np.sqrt(180 * n)
    # P(no sample in the outer 2% at one end) = 0.98^400 ~ 3e-4
    assert x.min() < low + 0.02 * width and x.max() > high - 0.02 * width


# start distributions -------------------------------------------------------------------------------------
@pytest.mark.parametrize("velocity", [0.011, 0.016])
def test_reaching_companion_start_is_gripper_plus_uniform_at_half_a_metre_moving_along_x(velocity):
    goals, laws, env = _starts("dy-reaching", velocity=velocity)
    grip = env.initial_gripper_xpos
    _assert_uniform(goals[:, 0] - grip[0], -0.1, 0.1)
    _assert_uniform(goals[:, 1] - grip[1], -0.1, 0.1)
    assert np.all(goals[:, 2] == COMPANION_GOAL_Z)
    assert all(law.direction == (1.0, 0.0, 0.0) and law.speed == velocity for law in laws)
    # the path leaves the reachable x range: the companion's task, not refitted
    assert np.all(goals[:, 0] + 50 * velocity > REACH_REGION[1][0])


def test_reaching_our_start_is_fitted_inside_the_reach_region():
    goals, laws, env = _starts("dy-reaching", velocity=0.011, goal_start="ours")
    grip = env.initial_gripper_xpos
    _assert_uniform(goals[:, 0] - grip[0], -0.1, 0.1)  # x keeps its window (the motion is along y)
    # y: the window slid back until the 0.55 m path fits below y = 1.25 (0.649..0.70 at 0.011)
    _assert_uniform(goals[:, 1], grip[1] - 0.1, REACH_REGION[1][1] - 0.55)
    np.testing.assert_allclose(goals[:, 2], grip[2])
    assert all(law.direction == (0.0, 1.0, 0.0) for law in laws)


def test_pushing_companion_start_is_gripper_plus_uniform_on_the_table_and_may_leave_it():
    goals, laws, env = _starts("dy-pushing", velocity=0.011)
    grip = env.initial_gripper_xpos
    _assert_uniform(goals[:, 0] - grip[0], -0.15, 0.15)
    _assert_uniform(goals[:, 1] - grip[1], -0.15, 0.15)
    assert np.all(goals[:, 2] == env.height_offset)
    assert all(law.direction == (0.0, 1.0, 0.0) for law in laws)
    assert np.mean(goals[:, 1] + 0.55 > TABLE_REGION[1][1]) > 0.5  # most paths run off the table


def test_pushing_our_start_keeps_the_path_on_the_table():
    goals, _, env = _starts("dy-pushing", velocity=0.011, goal_start="ours")
    ends = goals + np.array([0.0, 0.55, 0.0])
    assert np.all(goals[:, :2] >= TABLE_REGION[0][:2] - 1e-9) and np.all(ends[:, :2] <= TABLE_REGION[1][:2] + 1e-9)
    _assert_uniform(goals[:, 1], TABLE_REGION[0][1], TABLE_REGION[1][1] - 0.55)  # 0.425..0.525 at 0.011


@pytest.mark.parametrize("goal_start, z, sense", [("companion", COMPANION_GOAL_Z, -1), ("ours", None, 1)])
def test_circling_start_on_a_circle_round_the_jittered_gripper(goal_start, z, sense):
    goals, laws, env = _starts("dy-circling", goal_start=goal_start)
    grip = env.initial_gripper_xpos
    centres = np.array([law.center for law in laws])
    _assert_uniform(centres[:, 0] - grip[0], -0.05, 0.05)
    _assert_uniform(centres[:, 1] - grip[1], -0.05, 0.05)
    offset = goals[:, :2] - centres
    np.testing.assert_allclose(np.linalg.norm(offset, axis=1), 0.1, rtol=1e-9)
    angle = np.arctan2(offset[:, 1], offset[:, 0])
    _assert_uniform(np.mod(angle, 2 * np.pi), 0.0, 2 * np.pi)
    np.testing.assert_allclose(goals[:, 2], grip[2] if z is None else z)
    # companion: radians per step, clockwise (the default speed unit); ours turns anticlockwise
    assert all(np.sign(law.angular_speed) == sense and abs(law.angular_speed) == 0.011 for law in laws)


def test_velocity_limits_follow_the_goal_start():
    assert TASKS["dy-pushing"].velocity_limit() is None  # companion start: the path may leave the table
    assert TASKS["dy-pushing"].velocity_limit({"goal_start": "ours"}) == pytest.approx(0.013)
    make_env("dy-pushing", velocity=0.016)
    RunConfig("dy-pushing", "her", velocity=0.016).resolved()
    with pytest.raises(ValueError, match=r"valid range \(0, 0.0130\]"):
        RunConfig("dy-pushing", "her", velocity=0.016, env_kwargs=(("goal_start", "ours"),)).resolved()


def test_envs_lists_the_new_task_settings():
    for task in FETCH:
        parameters = TASKS[task].parameters()
        assert parameters["freeze"] == "recheck" and parameters["goal_start"] == "companion"
        assert "freeze_on_success" not in parameters
    assert TASKS["dy-circling"].parameters()["speed_unit"] == "angle"


# the freeze -----------------------------------------------------------------------------------------------
def _caught(task, freeze):
    """An env whose goal was just reached: it is placed one law step before the achieved goal."""
    env = make_env(task, velocity=0.011, freeze=freeze).unwrapped
    obs, _ = env.reset(seed=1)
    env.goal = env.goal_law.backward(obs["achieved_goal"], 1)
    obs, reward, _, _, info = env.step(np.zeros(4, dtype=np.float32))
    assert info["is_success"] == 1.0 and reward == 0.0
    return env, obs["desired_goal"].copy()


@pytest.mark.parametrize("task", ["dy-reaching", "dy-circling"])
def test_rechecked_freeze_holds_while_caught_and_moves_again_once_the_gripper_leaves(task):
    env, caught = _caught(task, "recheck")
    obs, *_ = env.step(np.zeros(4, dtype=np.float32))  # still within eps at the step's start: held
    np.testing.assert_array_equal(obs["desired_goal"], caught)
    left = False
    for _ in range(8):  # drive the gripper away; once it is out of eps the goal moves by its law again
        start_goal = env.goal.copy()
        far = np.linalg.norm(obs["achieved_goal"] - start_goal) > env.distance_threshold
        obs, *_ = env.step(np.array([0.0, 0.0, 1.0, 0.0], dtype=np.float32))
        if far:
            np.testing.assert_allclose(obs["desired_goal"], env.goal_law.forward(start_goal, 1), atol=1e-12)
            left = True
        else:
            np.testing.assert_array_equal(obs["desired_goal"], start_goal)
    assert left


def test_rechecked_freeze_on_pushing_follows_the_object():
    env, caught = _caught("dy-pushing", "recheck")
    obs, *_ = env.step(np.zeros(4, dtype=np.float32))
    np.testing.assert_array_equal(obs["desired_goal"], caught)  # the box rests on the goal: held
    env.goal = env.goal + np.array([0.0, 0.05, 0.0])  # now 5 cm away: the next step moves it
    before = env.goal.copy()
    obs, *_ = env.step(np.zeros(4, dtype=np.float32))
    np.testing.assert_allclose(obs["desired_goal"], before + np.array([0.0, 0.011, 0.0]), atol=1e-12)


@pytest.mark.parametrize("task", FETCH)
def test_no_freeze_moves_the_goal_even_when_caught(task):
    env, caught = _caught(task, "off")
    obs, *_ = env.step(np.zeros(4, dtype=np.float32))
    np.testing.assert_allclose(obs["desired_goal"], env.goal_law.forward(caught, 1), atol=1e-12)


# the learner's view of the goal ---------------------------------------------------------------------------
def test_initial_goal_view_shows_the_reset_goal_and_rewards_against_it_while_success_is_the_real_goals():
    env = InitialGoalView(make_env("dy-reaching", velocity=0.005, freeze="off"))
    obs, _ = env.reset(seed=0)
    first = obs["desired_goal"].copy()
    hits = 0
    for _ in range(50):  # lead the real (moving) goal by a step
        real = env.unwrapped.goal_law.forward(env.unwrapped.goal, 1)
        a = np.r_[np.clip((real - obs["achieved_goal"]) / 0.05 * 1.5, -1, 1), 0].astype(np.float32)
        obs, reward, _, _, info = env.step(a)
        np.testing.assert_array_equal(obs["desired_goal"], first)
        d_initial = np.linalg.norm(obs["achieved_goal"] - first)
        assert reward == (0.0 if d_initial <= 0.01 else -1.0)
        d_real = np.linalg.norm(obs["achieved_goal"] - env.unwrapped.goal)
        assert info["is_success"] == float(d_real <= 0.01)
        hits += info["is_success"] == 1.0 and d_initial > 0.01
    assert hits > 0  # caught the real goal where the reset goal no longer is


def _record_predict(run):
    seen = []

    def predict(obs, state=None, episode_start=None, deterministic=False):
        seen.append({k: np.array(v) for k, v in obs.items()})
        return np.zeros((len(obs["observation"]), 4), dtype=np.float32), state

    run.model.predict = predict
    return seen


@pytest.mark.parametrize("view", ["live", "initial"])
def test_evaluation_feeds_the_view_but_measures_success_on_the_moving_goal(view):
    config = RunConfig("dy-reaching", "plain", epochs=1, episodes_per_epoch=2, test_episodes=2,
                       hyperparameters=(("goal_view", view), ("normalizer", "vecnormalize")))
    run = train.build_run(config)
    run.train_env.training = False  # identity statistics: the policy input is the raw observation
    seen = _record_predict(run)
    result = train.evaluate(run, 2, seed=5)
    goals = np.array([s["desired_goal"] for s in seen[:50]])  # the first episode's 50 policy inputs
    if view == "initial":
        assert np.all(goals == goals[0])
    else:
        assert np.all(np.abs(goals[-1] - goals[0]).max() > 0.1)
    # zero actions in both views: the same episodes, so the same distance to the real goal at the end
    live = train.build_run(RunConfig("dy-reaching", "plain", epochs=1, episodes_per_epoch=2, test_episodes=2,
                                     hyperparameters=(("normalizer", "vecnormalize"),)))
    live.train_env.training = False
    _record_predict(live)
    assert result == train.evaluate(live, 2, seed=5)


def test_initial_goal_view_stores_the_reset_goal_and_its_rewards():
    config = RunConfig("dy-reaching", "plain", epochs=1, episodes_per_epoch=2, test_episodes=2,
                       hyperparameters=(("goal_view", "initial"), ("gradient_steps", 1)))
    run = train.build_run(config)
    train.begin_epoch(run, 0)
    run.model.learn(total_timesteps=50, log_interval=None)
    buffer = run.model.replay_buffer
    for e in range(2):
        g = buffer.observations["desired_goal"][:50, e]
        assert np.all(g == g[0]) and np.all(buffer.next_observations["desired_goal"][:50, e] == g[0])
        d = np.linalg.norm(buffer.next_observations["achieved_goal"][:50, e] - g[0], axis=-1)
        np.testing.assert_array_equal(buffer.rewards[:50, e], -(d > 0.01).astype(np.float32))


# Baselines HER's normaliser --------------------------------------------------------------------------------
def test_sum_statistics_by_hand_on_a_tiny_batch():
    stats = SumMeanStd((2,), eps=0.01)
    np.testing.assert_array_equal(stats.mean, [0, 0])
    np.testing.assert_array_equal(stats.var, [1, 1])  # std 1 before any update
    stats.update(np.array([[1.0, 2.0], [3.0, 2.0]]))
    # count starts at 1 (Baselines): count 3, sums (4, 4), sums of squares (10, 8)
    np.testing.assert_allclose(stats.mean, [4 / 3, 4 / 3])
    np.testing.assert_allclose(stats.var, [10 / 3 - 16 / 9, 8 / 3 - 16 / 9])
    stats.update(np.array([[0.0, 0.0]]))
    np.testing.assert_allclose(stats.mean, [1.0, 1.0])
    np.testing.assert_allclose(stats.var, [10 / 4 - 1, 8 / 4 - 1])
    flat = SumMeanStd((1,), eps=0.01)
    flat.update(np.zeros((5, 1)))
    np.testing.assert_array_equal(flat.var, [1e-4])  # std floored at eps


def test_baselines_normalize_clips_at_200_then_normalises_and_clips_at_5():
    venv = DummyVecEnv([lambda: make_env("dy-reaching")])
    norm = BaselinesNormalize(venv)
    assert norm.obs_rms["achieved_goal"] is norm.obs_rms["desired_goal"]
    norm.update_from({"observation": np.ones((3, 10)),
                      "desired_goal": np.array([[1.0, 2.0, 0.5]] * 2 + [[1.0, 2.0, 0.6]]),
                      "achieved_goal": np.full((3, 3), 99.0)})  # achieved goals do not update the statistics
    g = norm.obs_rms["desired_goal"]
    mean = np.array([3.0, 6.0, 1.6]) / 4
    var = np.maximum(1e-4, np.array([3.0, 12.0, 0.86]) / 4 - mean ** 2)
    np.testing.assert_allclose(g.mean, mean)
    np.testing.assert_allclose(g.var, var)
    value = np.array([[1.0, 1e6, -1e6]])
    expected = np.clip((np.clip(value, -200, 200) - mean) / np.sqrt(var), -5, 5)
    np.testing.assert_allclose(norm.normalize_obs({"observation": np.zeros((1, 10)), "desired_goal": value,
                                                   "achieved_goal": value})["desired_goal"], expected)
    np.testing.assert_allclose(norm.obs_rms["observation"].mean, np.full(10, 0.75))


@pytest.mark.parametrize("method, relabelled", [("plain", False), ("her", True)])
def test_normaliser_updates_once_per_episode_batch_from_the_methods_own_sampling(method, relabelled):
    config = RunConfig("dy-reaching", method, epochs=1, episodes_per_epoch=2, test_episodes=2,
                       hyperparameters=(("learning_starts", 10_000), ("train_freq", (10, "step"))))
    run = train.build_run(config)
    norm = run.train_env
    assert isinstance(norm, BaselinesNormalize)
    train.begin_epoch(run, 0)
    run.model.learn(total_timesteps=80, log_interval=None)  # 40 steps of 2 envs: episodes not finished, no update
    assert norm.obs_rms["desired_goal"].count == 1.0 and np.all(norm.obs_rms["observation"].var == 1.0)
    run.model.learn(total_timesteps=20, log_interval=None, reset_num_timesteps=False)
    g = norm.obs_rms["desired_goal"]
    assert g.count == 1 + 100  # T x 2 episodes
    # the moving goal's height never varies (z = 0.5): stored goals alone give, with Baselines' count of 1
    # at zero sum, mean 50/101 and variance 25/101 - (50/101)^2; HER's relabelled achieved goals add more
    only_stored = 100 * 0.25 / 101 - (50 / 101) ** 2
    if relabelled:
        assert g.var[2] > 1.5 * only_stored
    else:
        assert g.mean[2] == pytest.approx(50 / 101, rel=1e-12) and g.var[2] == pytest.approx(only_stored, rel=1e-9)


# the next state's goal in the critic's target ---------------------------------------------------------------
@pytest.mark.parametrize("next_goal", ["next", "current"])
def test_next_goal_picks_the_goal_the_target_network_sees(next_goal):
    config = RunConfig("dy-reaching", "plain", epochs=1, episodes_per_epoch=2, test_episodes=2,
                       hyperparameters=(("next_goal", next_goal), ("gradient_steps", 1)))
    run = train.build_run(config)
    model = run.model
    train.begin_epoch(run, 0)
    model.learn(total_timesteps=50, log_interval=None)  # fills one cycle (and trains on it once)
    batches, inputs = [], []
    sample = model.replay_buffer.sample
    model.replay_buffer.sample = lambda *a, **k: batches.append(sample(*a, **k)) or batches[-1]
    extract = model.actor_target.extract_features
    model.actor_target.extract_features = lambda obs, ext: inputs.append(obs) or extract(obs, ext)
    model.train(gradient_steps=1, batch_size=64)
    data, seen = batches[0], inputs[0]
    assert not th.equal(data.observations["desired_goal"], data.next_observations["desired_goal"])
    expected = data.observations["desired_goal"] if next_goal == "current" else data.next_observations["desired_goal"]
    assert th.equal(seen["desired_goal"], expected)
    assert th.equal(seen["observation"], data.next_observations["observation"])


# bad input, and the settings' reach --------------------------------------------------------------------------
@pytest.mark.parametrize("hyper, message", [
    (("goal_view", "reset"), "unknown goal_view 'reset'; choose one of live, initial"),
    (("normalizer", "none"), "unknown normalizer 'none'; choose one of baselines, vecnormalize"),
])
def test_bad_learner_settings_are_one_line_errors(hyper, message):
    with pytest.raises(ValueError, match=message):
        RunConfig("dy-reaching", "her", hyperparameters=(hyper,)).resolved()


def test_bad_next_goal_is_a_one_line_error():
    with pytest.raises(ValueError, match="unknown next_goal 'later'; choose one of next, current"):
        train.build_run(RunConfig("dy-reaching", "her", hyperparameters=(("next_goal", "later"),)))


def test_learner_settings_do_not_apply_to_dqn_and_leave_its_configuration_alone():
    with pytest.raises(ValueError, match="goal_view does not apply to algo dqn"):
        RunConfig("dy-snake", "her", hyperparameters=(("goal_view", "initial"),)).resolved()
    assert "learner" not in RunConfig("dy-snake", "her").resolved().effective()


def test_each_setting_is_in_the_run_id():
    base = RunConfig("dy-reaching", "her").run_id
    variants = [dict(env_kwargs=(("freeze", "permanent"),)), dict(env_kwargs=(("goal_start", "ours"),)),
                dict(hyperparameters=(("goal_view", "initial"),)),
                dict(hyperparameters=(("normalizer", "vecnormalize"),)),
                dict(hyperparameters=(("next_goal", "current"),))]
    ids = {RunConfig("dy-reaching", "her", **v).run_id for v in variants}
    assert len(ids) == len(variants) and base not in ids


# the settings of before compute what the code before computed -------------------------------------------------
OLD_ENV = {"dy-reaching": {"freeze": "permanent", "goal_start": "ours", "direction": (0.0, 1.0, 0.0)},
           "dy-circling": {"freeze": "permanent", "goal_start": "ours", "speed_unit": "arc"},
           "dy-pushing": {"freeze": "permanent", "goal_start": "ours"}}
OLD_HP = {"normalizer": "vecnormalize"}
# digests of the same computations at commit 94a65c1 (defaults then), by the functions below
BEFORE = {
    "env dy-reaching 0.011": "6325377285ede741", "env dy-reaching 0.001": "12cdbc5489f2a442",
    "env dy-circling 0.011": "bd7c74a4df5b9888", "env dy-circling 0.001": "7ba1f8aebcd8875a",
    "env dy-pushing 0.011": "807d7597e47935f5", "env dy-pushing 0.001": "3a119cd416f75129",
}
# training runs torch's float kernels, which differ by CPU type (same CPU, same bits; another CPU, other
# bits), so each CPU type the suite runs on has the digests 94a65c1 gives there (benchmarks/old_train_digests.py
# makes them): first the machine the test was written on, then an AMD EPYC (torch CPU capability AVX2)
BEFORE_TRAIN = {
    "train dy-reaching her": ("f19d13e4acb4bcd2", "ec15c561077e2f76"),
    "train dy-reaching dher": ("1dbe0369c73025d0", "d7988d018e441747"),
    "train dy-circling plain": ("ac2aa95c5d72f4ba", "3f4cd2d5afcb9083"),
    "train dy-pushing her": ("caa04119dda077e1", "e140345c57b31711"),
}


def _env_digest(task, kwargs):
    env = make_env(task, **kwargs)
    h = hashlib.sha256()
    rng = np.random.default_rng(0)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        for _ in range(50):
            a = rng.uniform(-1, 1, 4).astype(np.float32)
            if seed == 2:  # chase the goal, so it gets caught and the freeze acts
                toward = (obs["desired_goal"] - obs["achieved_goal"]) / 0.05 * 1.5
                a = np.r_[np.clip(toward, -1, 1), 0].astype(np.float32)
            obs, r, term, trunc, info = env.step(a)
            for k in sorted(obs):
                h.update(np.ascontiguousarray(obs[k]).tobytes())
            h.update(np.float64(r).tobytes())
            h.update(np.float64(info["is_success"]).tobytes())
    return h.hexdigest()[:16]


def _train_digest(task, method, env_kwargs, hyper):
    """The digest benchmarks/old_train_digests.py takes of 94a65c1's code: one function, so both hash alike."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "old_train_digests.py"
    spec = importlib.util.spec_from_file_location("old_train_digests", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.train_digest(task, method, env_kwargs, hyper)


@pytest.mark.parametrize("task", FETCH)
@pytest.mark.parametrize("velocity", [0.011, 0.001])
def test_old_task_settings_give_the_old_trajectories_bit_for_bit(task, velocity):
    assert _env_digest(task, {"velocity": velocity, **OLD_ENV[task]}) == BEFORE[f"env {task} {velocity}"]


@pytest.mark.parametrize("task, method", [("dy-reaching", "her"), ("dy-reaching", "dher"), ("dy-circling", "plain"),
                                          ("dy-pushing", "her")])
def test_old_settings_train_bit_for_bit_as_before(task, method):
    digest = _train_digest(task, method, OLD_ENV[task], OLD_HP)
    assert digest in BEFORE_TRAIN[f"train {task} {method}"], (
        f"{digest} is none of 94a65c1's digests; on a CPU type not yet recorded (torch CPU capability "
        f"{th.backends.cpu.get_cpu_capability()}), add 94a65c1's there: benchmarks/old_train_digests.py")

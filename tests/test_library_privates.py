"""Every private of SB3 and gymnasium-robotics that dherbench relies on exists in the installed versions,
and a missing one is a one-line error naming the installed and the supported version."""

import re

import pytest

from dherbench.environments import TASKS, check_task, make_env
from dherbench.experiment.config import RunConfig
from dherbench.experiment.train import build_run
from dherbench.seam import SeamError, check, robotics, sb3


@pytest.mark.parametrize("method, algo", [("her", "ddpg"), ("dher", "td3"), ("plain", "sac"), ("dher", "dqn")])
def test_every_sb3_instance_attribute_we_use_exists(method, algo):
    task = "dy-snake" if algo == "dqn" else "dy-reaching"
    run = build_run(RunConfig(task, method, algo=algo, hyperparameters=(("buffer_size", 500),)))
    model = run.model
    model.learn(total_timesteps=100 if algo != "dqn" else 60, log_interval=None)  # creates _last_obs etc.
    for name in sb3.MODEL_STATE:
        assert hasattr(model, name), name
    expected = {"num_timesteps", "_n_updates", "_episode_num"} | ({"_n_calls", "exploration_rate"} if algo == "dqn"
                                                                  else set())
    assert set(sb3.counters(model)) == expected
    assert "train/n_updates" in sb3.logged_values(model.logger) or algo == "dqn"
    if method != "plain":
        for name in sb3.HER_BUFFER_STATE:
            assert hasattr(model.replay_buffer, name), name


@pytest.mark.parametrize("task", [t for t in TASKS if t != "dy-snake"])
def test_every_robotics_attribute_we_use_exists(task):
    robotics.check_instance(make_env(task).unwrapped)


def test_a_missing_private_is_a_one_line_error_naming_both_versions():
    class Renamed:
        pass

    with pytest.raises(SeamError) as error:
        check("stable-baselines3", "9.9.9", "2.9.x", Renamed, ("_sample_goals", "_normalize_obs"))
    message = str(error.value)
    assert "\n" not in message and "stable-baselines3 9.9.9" in message
    assert "supported: stable-baselines3 2.9.x" in message
    assert "Renamed._sample_goals" in message
    with pytest.raises(SeamError, match="has no attribute '_n_updates'"):
        sb3.n_updates(object())


def test_no_module_outside_the_seam_spells_an_sb3_private():
    """The private state and private calls the seam owns appear nowhere else in the product
    (overridden hooks are spelled where they are overridden; the seam checks they exist)."""
    from pathlib import Path

    package = Path(sb3.__file__).resolve().parents[1]
    owned = [n for n in (*sb3.MODEL_COUNTERS, *sb3.DQN_COUNTERS, *sb3.MODEL_STATE, *sb3.ALGORITHM_CALLS,
                         *sb3.HER_BUFFER_CALLS, "_current_ep_start",
                         "name_to_value") if n.startswith("_") or n == "name_to_value"]
    owned += [n for n in robotics.FETCH_STATE if n.startswith("_")] + ["_env_setup"]
    for path in package.rglob("*.py"):
        if path.parent.name == "seam":
            continue
        text = path.read_text()
        for name in owned:  # an override may call its parent's version (super()._hook)
            assert not re.search(rf"(?<!super\(\))\.{name}\b", text), f"{path.relative_to(package)} spells {name}"


@pytest.mark.parametrize("task", list(TASKS))
def test_every_registered_task_keeps_the_task_contract(task):
    env = make_env(task)
    check_task(env)
    env.reset(seed=0)
    _, _, _, _, info = env.step(env.action_space.sample())
    assert info["goal_law"] is env.unwrapped.goal_law
    assert env.unwrapped.horizon >= 1 and isinstance(env.unwrapped.terminates_on_success, bool)


def test_every_replay_buffer_keeps_the_constructor_contract():
    import inspect

    from dherbench.baselines.contract import TASK_FACTS
    from dherbench.baselines.methods import REPLAYS, init_defaults

    for name, replay in REPLAYS.items():
        defaults = init_defaults(replay.cls)
        assert set(TASK_FACTS) <= set(defaults), name
        assert callable(replay.cls.epoch_metrics), name
        assert all(defaults[f] is not inspect.Parameter.empty for f in TASK_FACTS), name


def test_the_command_line_reports_a_seam_error_in_one_line(tmp_path):
    """A library release without a private we rely on: one line on stderr, exit status 2."""
    import subprocess
    import sys

    code = ("import stable_baselines3, sys\n"
            "from stable_baselines3 import HerReplayBuffer\n"
            "del HerReplayBuffer._sample_goals\n"  # as if a release renamed it
            "stable_baselines3.__version__ = '2.99.0'\n"
            "from dherbench.cli import main\n"
            f"sys.argv = ['dherbench', 'train', '--epochs', '1', '--results', {str(tmp_path)!r}]\n"
            "main()\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "stable-baselines3 2.99.0 lacks HerReplayBuffer._sample_goals" in lines[0]
    assert "supported: stable-baselines3 2.9.x" in lines[0]


@pytest.mark.parametrize("task, strategy", [("dy-reaching", "future"), ("dy-snake", "final")])
def test_the_her_buffer_is_built_as_sb3_builds_it_less_the_info_dicts(task, strategy):
    """``init_her_buffer_without_infos`` sets every attribute SB3's constructor sets, to the same values."""
    import numpy as np
    from stable_baselines3 import HerReplayBuffer
    from stable_baselines3.common.vec_env import DummyVecEnv

    from dherbench.baselines.fast_buffer import DiscardedInfos, FastHerReplayBuffer

    env = DummyVecEnv([lambda: make_env(task)] * 2)
    arguments = dict(buffer_size=300, observation_space=env.observation_space, action_space=env.action_space,
                     env=env, device="cpu", n_envs=2, n_sampled_goal=3, goal_selection_strategy=strategy)
    stock, ours = HerReplayBuffer(**arguments), FastHerReplayBuffer(**arguments)
    assert isinstance(ours.infos, DiscardedInfos) and stock.infos.shape == (150, 2)
    def same(a, b) -> bool:
        if isinstance(a, dict):
            return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
        if isinstance(a, np.ndarray):
            return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b)
        return type(a) is type(b) and (a is b or a == b)

    for name, value in vars(stock).items():
        if name != "infos":
            assert same(value, getattr(ours, name)), name
    with pytest.raises(KeyError):
        FastHerReplayBuffer(**{**arguments, "goal_selection_strategy": "sometimes"})


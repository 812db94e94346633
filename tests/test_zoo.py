"""rl-baselines3-zoo with dherbench.zoo: the entries are dherbench's own configuration, and the zoo trains with them.

The zoo runs are the README's own commands, shortened (a few hundred steps, a
small buffer). rl_zoo3 comes with the ``zoo`` extra, which the README's test
command installs.
"""

import importlib
import importlib.util
import inspect
import json
import pickle
import shlex
import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import yaml

import dherbench
from dherbench import zoo
from dherbench.baselines.methods import ALGOS, REPLAYS, get_method
from dherbench.environments import HORIZON, TASKS, get_task
from dherbench.experiment.config import RunConfig

README = Path(__file__).resolve().parents[1] / "README.md"

# what our algorithm classes take that SB3's own do not, and how the zoo docstring names each
NOT_EXPRESSED = {
    "ddpg": {"random_eps": "random_eps", "action_l2": "action L2 penalty", "clip_return": "target clipped",
             "next_goal": "next_goal"},
    "td3": {},
    "sac": {},
    "dqn": {"double_q": "double Q-learning", "planned_total_steps": "planned_total_steps", "td_loss": "td_loss"},
}
for _arguments in NOT_EXPRESSED.values():  # an option of every dherbench algorithm class, off by default
    _arguments["flush_subnormals"] = "flush_subnormals"


def readme_commands(script: str) -> list[list[str]]:
    """The README zoo section's ``python -m rl_zoo3.<script>`` commands, as argv lists."""
    section = README.read_text().split("## In rl-baselines3-zoo", 1)[1].split("\n## ", 1)[0]
    return [shlex.split(line) for line in section.splitlines() if line.startswith(f"python -m rl_zoo3.{script} ")]


def option(argv: list[str], name: str) -> str:
    return argv[argv.index(name) + 1]


def load_class(expression: str) -> type:
    """A zoo entry's ``replay_buffer_class`` (an expression the zoo evaluates), without the zoo."""
    def get_class_by_name(name):
        module, _, cls = name.rpartition(".")
        return getattr(importlib.import_module(module), cls)

    return eval(expression, {"get_class_by_name": get_class_by_name})


def served(module: str, task) -> list[str]:
    return [a for a in zoo.CONFS[module][1] if ALGOS[a].discrete == ALGOS[task.default_algo].discrete]


@pytest.mark.parametrize("module", list(zoo.CONFS))
def test_each_entry_is_what_dherbench_train_runs_where_sb3_can_take_it(module):
    """Hyperparameters, schedule, noise, normaliser and replay buffer come from dherbench's own configuration."""
    method, _ = zoo.CONFS[module]
    hyperparams = importlib.import_module(module).hyperparams
    tasks = [t for t in TASKS.values() if served(module, t)]
    assert list(hyperparams) == [t.env_id for t in tasks]
    for task in tasks:
        algo = served(module, task)[0]
        spec = ALGOS[algo]
        entry = hyperparams[task.env_id]
        effective = RunConfig(task.name, method, algo=algo).resolved().effective()
        stock = inspect.signature(zoo.stock_class(algo).__init__).parameters
        arguments = effective["algorithm"]["arguments"]
        taken = set(arguments) & set(stock)
        for name in taken:  # every argument SB3's class takes is the effective one: in the entry, or SB3's default
            assert entry.get(name, stock[name].default) == arguments[name], (task.name, name)
        assert set(arguments) - taken == set(NOT_EXPRESSED[algo]) == set(zoo.not_expressed(algo))
        assert all(phrase in zoo.__doc__ for phrase in NOT_EXPRESSED[algo].values())
        assert entry["n_timesteps"] == spec.epochs * spec.episodes_per_epoch * HORIZON
        assert entry["n_envs"] == spec.n_envs and entry["policy"] == "MultiInputPolicy"
        assert entry.get("noise_std") == spec.noise_std and ("noise_type" in entry) == (spec.noise_std is not None)
        assert entry.get("normalize") == spec.normalizer  # SB3's VecNormalize: dherbench's normalizer=vecnormalize
        replay = dherbench.sb3_replay(method, gym.make(task.env_id))  # the task facts read from the env itself
        assert load_class(entry["replay_buffer_class"]) is replay["replay_buffer_class"]
        assert entry["replay_buffer_kwargs"] == replay["replay_buffer_kwargs"]
        assert entry["callback"] == [{"dherbench.zoo.AlgorithmCheck": {"algos": served(module, task),
                                                                        "conf": module}}]
        entry["n_timesteps"] = 0
        assert hyperparams[task.env_id]["n_timesteps"] > 0  # the zoo deletes keys of what it reads: a fresh copy


def test_one_file_serves_ddpg_and_td3():
    """TD3 differs from DDPG only in what SB3's own defaults give it, so their entries are the same."""
    for method in ("dher", "herplus"):
        assert zoo.hyperparameters(method, "td3") == zoo.hyperparameters(method, "ddpg")
    assert zoo.hyperparameters("dher", "sac") != zoo.hyperparameters("dher", "ddpg")  # SAC has no action noise
    assert list(zoo.hyperparameters("her", "dqn")) == ["dherbench/DySnake-v0"]
    with pytest.raises(ValueError, match="unknown zoo conf 'dherbench.zoo.ppo'; choose one of dherbench.zoo, "):
        zoo.Entries("dherbench.zoo.ppo")


@pytest.mark.parametrize("algo, module", [("td3", "dherbench.zoo"), ("sac", "dherbench.zoo.sac")])
def test_the_zoo_files_for_td3_and_sac_give_the_learners_grids_settings(algo, module):
    """learners.toml's DHER cell of TD3 (served by ``dherbench.zoo``, which DDPG and TD3 share) and of SAC
    (``dherbench.zoo.sac``) against the zoo entry for Dy-Pushing: every argument SB3's class takes, the action
    noise, the schedule, the task parameters and the replay buffer. Different on purpose, as the zoo's module
    docstring says: the normaliser (the zoo's VecNormalize over raw steps; the grid runs the companion's, Baselines
    HER's). The grid's HER cells have no dherbench zoo file: the zoo's own HerReplayBuffer is SB3's sampling."""
    from dherbench.experiment.config import canonical
    from dherbench.experiment.grid import expand_cells, load_grid

    cells, _ = expand_cells(load_grid("learners"))
    config = next(c for cell, c in cells if c.algo == algo and c.method == "dher" and c.seed == 0)
    effective, task = config.effective(), get_task(config.task)
    assert algo in served(module, task)
    entry = importlib.import_module(module).hyperparams[task.env_id]
    stock = inspect.signature(zoo.stock_class(algo).__init__).parameters
    arguments = effective["algorithm"]["arguments"]
    for name in set(arguments) & set(stock):
        assert canonical(entry.get(name, stock[name].default)) == canonical(arguments[name]), name
    assert set(arguments) - set(stock) == {"flush_subnormals"}  # off, as SB3's classes run
    assert entry["n_envs"] == effective["algorithm"]["n_envs"]
    assert entry.get("noise_std") == effective["algorithm"]["noise_std"]
    schedule = effective["schedule"]
    assert entry["n_timesteps"] == schedule["epochs"] * schedule["episodes_per_epoch"] * schedule["horizon"]
    assert "env_kwargs" not in entry and effective["task"]["parameters"] == {
        **task.parameters(), "velocity": 0.011, "reward_type": "sparse"}  # every task parameter at its default
    assert load_class(entry["replay_buffer_class"]) is REPLAYS["dher"].cls
    assert entry["replay_buffer_kwargs"] == {**effective["replay"]["options"], "seed": None}
    assert effective["algorithm"]["normalizer"]["kind"] == "baselines" and entry["normalize"] == ALGOS[algo].normalizer


def test_a_wrong_algo_stops_naming_the_file_that_serves_it():
    from stable_baselines3 import DDPG, SAC

    env = gym.make("dherbench/DyReaching-v0")
    sac = SAC("MultiInputPolicy", env, buffer_size=10, **dherbench.sb3_replay("dher", env))
    with pytest.raises(ValueError) as error:
        zoo.AlgorithmCheck(["ddpg", "td3"], "dherbench.zoo").init_callback(sac)
    assert str(error.value) == ("dherbench.zoo holds settings for --algo ddpg or td3, not SAC; "
                                "for --algo sac use --conf-file dherbench.zoo.sac")
    zoo.AlgorithmCheck(["sac"], "dherbench.zoo.sac").init_callback(sac)
    ddpg = DDPG("MultiInputPolicy", env, buffer_size=10, **dherbench.sb3_replay("herplus", env))
    with pytest.raises(ValueError, match="dherbench.zoo.sac_herplus holds settings for --algo sac, not DDPG; "
                                         "for --algo ddpg use --conf-file dherbench.zoo.herplus"):
        zoo.AlgorithmCheck(["sac"], "dherbench.zoo.sac_herplus").init_callback(ddpg)


def test_readme_trains_each_method_and_tests_once_per_dherbench_epoch():
    commands = readme_commands("train")
    assert {zoo.CONFS[option(c, "--conf-file")][0] for c in commands} == {"dher", "herplus"}
    for argv in commands:
        spec = ALGOS[option(argv, "--algo")]
        assert option(argv, "--gym-packages") == "dherbench"
        assert int(option(argv, "--eval-freq")) == spec.episodes_per_epoch * HORIZON
        assert int(option(argv, "--eval-episodes")) == spec.test_episodes
    assert readme_commands("enjoy") and readme_commands("cli")


@pytest.fixture(scope="module")
def rl_zoo3():
    """rl_zoo3 must be installed; it runs in subprocesses only (importing it patches Gymnasium's TimeLimit)."""
    if importlib.util.find_spec("rl_zoo3") is None:
        pytest.fail("rl_zoo3 is not installed: pip install -e '.[test,ray,slurm,zoo]' (the README's test command)")


def run_zoo(commands: list[list[str]], cwd: Path) -> str:
    """Each ``python -m rl_zoo3.SCRIPT ARGS`` command run as ``python -m`` runs it, in turn in one interpreter
    (a fresh one per command would import torch and the zoo again: seconds each); their stdout."""
    assert all(c[:2] == ["python", "-m"] for c in commands)
    calls = [(c[2], c[3:]) for c in commands]
    script = ("import runpy, sys\n"
              f"for module, args in {calls!r}:\n"
              "    sys.argv = [module, *args]\n"
              "    runpy.run_module(module, run_name='__main__', alter_sys=True)\n")
    result = subprocess.run([sys.executable, "-c", script], cwd=cwd, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return result.stdout


@pytest.mark.parametrize("argv", readme_commands("train"), ids=lambda argv: option(argv, "--conf-file"))
def test_the_zoo_trains_and_enjoys_with_the_shipped_file(rl_zoo3, argv, tmp_path):
    """The README's train command for a few hundred steps (its model, replay buffer, monitor and eval logs), then
    enjoy."""
    algo, env_id, conf = option(argv, "--algo"), option(argv, "--env"), option(argv, "--conf-file")
    method, _ = zoo.CONFS[conf]
    entry = importlib.import_module(conf).hyperparams[env_id]
    steps = 300 if entry["n_envs"] > 1 else 400
    overrides = {"buffer_size": 1000, **({"learning_starts": 100} if entry["learning_starts"] >= steps else {})}
    train = [*argv, "-n", str(steps), "--eval-freq", "200", "--eval-episodes", "2", "--seed", "0", "--num-threads", "1",
             "--save-replay-buffer", "-f", "logs", "-params", *(f"{k}:{v}" for k, v in overrides.items())]
    (enjoy,) = readme_commands("enjoy")
    enjoy = [*enjoy, "--algo", algo, "--env", env_id, "-f", "logs", "-n", "60", "--num-threads", "1"]
    output = run_zoo([train, enjoy], tmp_path)
    assert "Success rate:" in output.split("Loading logs/")[-1]  # enjoy rebuilt the model's buffer with its env

    name = env_id.replace("/", "-")
    folder = tmp_path / "logs" / algo / f"{name}_1"
    with open(folder / name / "config.yml") as f:
        saved = dict(yaml.load(f, Loader=yaml.UnsafeLoader))
    expected = {**entry, **overrides}
    assert saved.pop("policy_kwargs")["net_arch"] == expected.pop("policy_kwargs")["net_arch"]  # SB3 adds n_critics
    assert saved == expected

    with zipfile.ZipFile(folder / f"{name}.zip") as archive:
        data = json.loads(archive.read("data"))
    assert data["num_timesteps"] == steps and data["_n_updates"] > 0
    for key in ("gamma", "tau", "batch_size", "gradient_steps", "learning_starts", "buffer_size"):
        if key in expected:
            assert data[key] == expected[key], key
    with open(folder / "replay_buffer.pkl", "rb") as f:
        buffer = pickle.load(f)
    assert type(buffer) is REPLAYS[get_method(method).replay].cls
    assert buffer.size() == steps // entry["n_envs"]
    assert buffer.distance_threshold == get_task(env_id).parameters()["distance_threshold"]
    if method == "dher":
        assert buffer.samples_drawn > 0 and buffer.assembled_drawn > 0  # DHER assembled experience for the updates
    else:
        assert all(law is not None for law in buffer.laws[:buffer.size()].ravel())  # HER+ kept each step's law

    monitors = [pd.read_csv(p, skiprows=1) for p in sorted(folder.glob("*.monitor.csv"))]
    assert len(monitors) == entry["n_envs"]
    episodes = pd.concat(monitors)
    assert len(episodes) > 0 and set(episodes["is_success"].astype(float).unique()) <= {0.0, 1.0}
    evaluations = np.load(folder / "evaluations.npz")
    assert evaluations["successes"].shape == (len(evaluations["timesteps"]), 2) and len(evaluations["timesteps"]) > 0
    assert (folder / name / "vecnormalize.pkl").exists() == ("normalize" in entry)


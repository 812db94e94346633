"""dherbench as an installed package: the wheel, its grids, its version, its public API."""

import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import gymnasium as gym
import pytest
from typer.testing import CliRunner

import dherbench
from dherbench.cli import app
from dherbench.experiment import grid

ROOT = Path(__file__).resolve().parents[1]
PAPER_GRIDS = ("arc", "fig3", "freeze", "full", "goalview", "herplus", "learners", "long", "nextgoal", "search",
               "snake", "velocity")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel a user gets from `pip wheel .` (built once for this module)."""
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(out), str(ROOT)],
                   check=True, capture_output=True, text=True)
    (found,) = out.glob("dherbench-*.whl")
    return found


def test_wheel_ships_the_paper_grids_and_the_one_version(wheel):
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
        (metadata,) = [n for n in names if n.endswith(".dist-info/METADATA")]
        version = next(line.split(": ", 1)[1] for line in archive.read(metadata).decode().splitlines()
                       if line.startswith("Version: "))
    assert {f"dherbench/sweeps/{name}.toml" for name in PAPER_GRIDS} <= names
    assert version == dherbench.__version__


def test_installed_wheel_runs_the_cli_from_another_directory(wheel, tmp_path):
    """The wheel alone (no checkout on the path) finds its grids and writes ./results of the cwd."""
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--quiet", "--target", str(site),
                    str(wheel)], check=True, capture_output=True, text=True)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site)}

    def dherbench_cli(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "dherbench", *args], cwd=elsewhere, env=env,
                              capture_output=True, text=True, timeout=300)

    where = subprocess.run([sys.executable, "-c", "import dherbench; print(dherbench.__file__)"], cwd=elsewhere,
                           env=env, capture_output=True, text=True, check=True).stdout
    assert Path(where.strip()).is_relative_to(site)
    version = dherbench_cli("--version")
    assert (version.returncode, version.stdout.strip()) == (0, f"dherbench {dherbench.__version__}")
    plan = dherbench_cli("run", "fig3", "--dry-run")
    assert plan.returncode == 0, plan.stderr
    assert "fig3: 135 runs" in plan.stdout
    unknown = dherbench_cli("run", "fig9")
    assert unknown.returncode == 2
    assert f"choose one of {', '.join(PAPER_GRIDS)} or give a path" in unknown.stderr


def test_version_is_single_sourced():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in project["project"] and "version" in project["project"]["dynamic"]
    assert project["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "dherbench.__version__"}
    result = CliRunner().invoke(app, ["--version"])
    assert (result.exit_code, result.output.strip()) == (0, f"dherbench {dherbench.__version__}")


def test_an_unknown_grid_never_lists_an_empty_choice(tmp_path, monkeypatch):
    monkeypatch.setattr(grid, "SWEEPS_DIR", tmp_path)  # an install that lost its grids
    with pytest.raises(ValueError) as error:
        grid.load_grid("fig3")
    assert "choose one of" not in str(error.value)
    assert str(error.value) == "unknown grid 'fig3'; no grids are installed; give a path to a .toml file"
    result = CliRunner().invoke(app, ["run", "fig3", "--dry-run"])
    assert result.exit_code == 2 and "no grids are installed" in result.output


def test_grids_are_found_through_the_package_and_by_path(tmp_path):
    assert grid.available_grids() == sorted(PAPER_GRIDS)
    assert Path(str(grid.SWEEPS_DIR)).resolve() == (ROOT / "dherbench" / "sweeps").resolve()
    assert (ROOT / "sweeps").resolve() == (ROOT / "dherbench" / "sweeps").resolve()  # the checkout's pointer
    mine = tmp_path / "mine.toml"
    mine.write_text('tasks = ["dy-snake"]\nmethods = ["dher"]\nseeds = 1\n')
    assert grid.load_grid(mine).name == "mine"
    assert grid.load_grid(str(mine)).tasks == ("dy-snake",)


def test_import_stays_light_and_the_api_is_lazy():
    """`import dherbench` registers the tasks without torch; the buffers load torch on first use."""
    script = ("import sys, dherbench, gymnasium as gym; "
              "assert 'torch' not in sys.modules and 'stable_baselines3' not in sys.modules; "
              "assert all(i in gym.registry for i in dherbench.TASK_IDS.values()); "
              "from dherbench import DHERReplayBuffer; assert 'torch' in sys.modules")
    subprocess.run([sys.executable, "-c", script], check=True, cwd=ROOT)


def test_public_api():
    from stable_baselines3 import HerReplayBuffer

    from dherbench.baselines.dher import DHERReplayBuffer
    from dherbench.baselines.herplus import HerPlusReplayBuffer

    assert set(dherbench.__all__) >= {"__version__", "TASK_IDS", "DHERReplayBuffer", "HerPlusReplayBuffer",
                                      "METHOD_NAMES", "reward_type", "sb3_replay"}
    assert all(hasattr(dherbench, name) for name in dherbench.__all__)
    assert set(dherbench.__all__) <= set(dir(dherbench))
    assert dherbench.DHERReplayBuffer is DHERReplayBuffer and issubclass(DHERReplayBuffer, HerReplayBuffer)
    assert dherbench.HerPlusReplayBuffer is HerPlusReplayBuffer and issubclass(HerPlusReplayBuffer, HerReplayBuffer)
    assert dherbench.TASK_IDS == {"dy-reaching": "dherbench/DyReaching-v0", "dy-circling": "dherbench/DyCircling-v0",
                                  "dy-pushing": "dherbench/DyPushing-v0", "dy-snake": "dherbench/DySnake-v0"}
    assert dherbench.METHOD_NAMES == ("plain", "her", "dense", "dense2", "herplus", "dher")
    assert [dherbench.reward_type(m) for m in ("dher", "dense", "dense2")] == ["sparse", "dense", "dense2"]
    with pytest.raises(ValueError, match="unknown method 'ppo'; choose one of plain, her"):
        dherbench.sb3_replay("ppo", None)
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        dherbench.nothing  # noqa: B018


def test_sb3_replay_reads_the_task_facts_from_the_env():
    from stable_baselines3.common.env_util import make_vec_env

    snake = dherbench.sb3_replay("dher", gym.make("dherbench/DySnake-v0"), future_p=0.5)
    assert snake["replay_buffer_class"] is dherbench.DHERReplayBuffer
    kwargs = snake["replay_buffer_kwargs"]
    assert (kwargs["distance_threshold"], kwargs["terminal_on_success"], kwargs["future_p"]) == (0.0, True, 0.5)
    reaching = dherbench.sb3_replay("herplus", make_vec_env("dherbench/DyReaching-v0"))
    assert reaching["replay_buffer_class"] is dherbench.HerPlusReplayBuffer
    assert reaching["replay_buffer_kwargs"]["terminal_on_success"] is False
    assert dherbench.sb3_replay("dher", make_vec_env("dherbench/DyReaching-v0"))["replay_buffer_kwargs"][
        "distance_threshold"] == 0.01


def test_the_report_names_every_package_a_run_records():
    """REPORT.md's package table starts from provenance's list, so a package a run records is never left out."""
    from dherbench.analysis import report_provenance as report
    from dherbench.experiment import provenance

    assert list(report.versions())[:len(provenance.PACKAGES)] == list(provenance.PACKAGES)
    assert {"scipy", "pandas", "matplotlib"} <= set(report.versions())


def test_report_provenance_of_an_installed_package(tmp_path, monkeypatch):
    """An installed dherbench inside some git repository reports no commit of that repository."""
    from dherbench.analysis import report_provenance as report

    repo = tmp_path / "somebody-elses-repo"
    site_packages = repo / "venv" / "lib" / "python3.11" / "site-packages"
    installed = site_packages / "dherbench" / "analysis" / "report_provenance.py"
    installed.parent.mkdir(parents=True)
    installed.write_text("")
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-C", str(repo)]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "commit", "-q", "--allow-empty", "-m", "x"], check=True)
    monkeypatch.setattr(report, "__file__", str(installed))
    assert report.git_commit() == "unknown (an installed package, not a checkout)"
    monkeypatch.setattr(dherbench, "__version__", "9.9.9")
    assert report.versions()["dherbench"] == "9.9.9"


def test_gymnasium_imports_dherbench_from_a_module_qualified_id():
    script = ("import gymnasium as gym; env = gym.make('dherbench:dherbench/DySnake-v0'); "
              "assert env.spec.id == 'dherbench/DySnake-v0'")
    subprocess.run([sys.executable, "-c", script], check=True, cwd=ROOT)


def test_sb3_replay_without_an_env_takes_the_contract_defaults():
    kwargs = dherbench.sb3_replay("dher", None)["replay_buffer_kwargs"]
    assert (kwargs["distance_threshold"], kwargs["terminal_on_success"]) == (0.01, False)


@pytest.mark.parametrize("algo, task, method", [("DQN", "dy-snake", "dher"), ("SAC", "dy-circling", "herplus")])
def test_sb3_replay_plugs_into_stock_sb3_algorithms(algo, task, method):
    """The README's claim beyond its two examples: DQN on the grid task, SAC with HER+."""
    import stable_baselines3

    env = gym.make(dherbench.TASK_IDS[task])
    model = getattr(stable_baselines3, algo)("MultiInputPolicy", env, learning_starts=100, seed=0,
                                             **dherbench.sb3_replay(method, env, seed=0))
    model.learn(total_timesteps=200)
    assert type(model.replay_buffer).__name__ == {"dher": "DHERReplayBuffer", "herplus": "HerPlusReplayBuffer"}[method]
    assert model.replay_buffer.size() > 0


def test_sb3_replay_takes_the_tasks_own_replay_defaults():
    """On Dy-Snake the buffer is built as `dherbench train` builds it: the companion's DQN assembly."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    import dherbench
    from dherbench.environments import make_env

    env = make_env("dy-snake")
    for given in (env, DummyVecEnv([lambda: make_env("dy-snake")])):
        kwargs = dherbench.sb3_replay("dher", given)["replay_buffer_kwargs"]
        assert kwargs["assembly"] == "companion" and kwargs["handle_timeout_termination"] is False
    assert dherbench.sb3_replay("dher", make_env("dy-reaching"))["replay_buffer_kwargs"]["assembly"] == "algorithm1"

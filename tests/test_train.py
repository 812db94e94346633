"""One run end to end: every method on every task, metrics schema, determinism, CLI errors."""

import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from dherbench.baselines.methods import METHODS
from dherbench.cli import app
from dherbench.environments import TASKS
from dherbench.experiment import store
from dherbench.experiment.config import RunConfig
from dherbench.experiment.train import train

COLUMNS = [
    "run_id", "task", "method", "algo", "velocity", "seed", "epoch", "episodes", "env_steps", "updates",
    "test_success_rate", "train_success_rate", "test_final_distance", "critic_loss", "actor_loss", "q_mean",
    "dher_matches", "dher_assembled_fraction", "wall_s", "cpu_s",
]


def _tiny(task, method, seed=0, epochs=1):
    # Dy-Snake: let DQN start learning inside the tiny schedule
    hp = (("learning_starts", 60),) if task == "dy-snake" else ()
    return RunConfig(task, method, seed=seed, epochs=epochs, episodes_per_epoch=4 if task == "dy-snake" else 2,
                     test_episodes=2, hyperparameters=hp)


@pytest.mark.parametrize("task", list(TASKS))
@pytest.mark.parametrize("method", list(METHODS))
def test_every_method_runs_on_every_task(task, method, tmp_path):
    config = _tiny(task, method)
    rows = train(config, out=tmp_path)
    frame = pd.read_parquet(tmp_path / "runs" / config.run_id / store.METRICS)
    assert list(frame["epoch"]) == [0] and set(COLUMNS) <= set(frame.columns)
    assert rows[0]["updates"] > 0 and frame["env_steps"].iloc[0] > 0
    saved = json.loads((tmp_path / "runs" / config.run_id / store.CONFIG).read_text())
    assert saved["run_id"] == config.run_id and saved["algo"] == ("dqn" if task == "dy-snake" else "ddpg")


@pytest.mark.parametrize("task, method", [("dy-reaching", "dher"), ("dy-snake", "dher"), ("dy-circling", "herplus")])
def test_same_seed_same_metrics(task, method, tmp_path):
    timing = set(store.TIMING_COLUMNS)
    a = [{k: v for k, v in r.items() if k not in timing} for r in train(_tiny(task, method, epochs=2), tmp_path / "a")]
    b = [{k: v for k, v in r.items() if k not in timing} for r in train(_tiny(task, method, epochs=2), tmp_path / "b")]
    assert pd.DataFrame(a).equals(pd.DataFrame(b))
    c = train(_tiny(task, method, seed=1, epochs=2), tmp_path / "c")
    assert [r["q_mean"] for r in c] != [r["q_mean"] for r in a]


def test_run_id_ignores_spelled_out_defaults():
    assert RunConfig("dy-reaching", "her").run_id == RunConfig("dy-reaching", "her", velocity=0.011, epochs=50,
                                                                algo="ddpg").run_id
    assert RunConfig("dy-reaching", "her").run_id != RunConfig("dy-reaching", "her", seed=1).run_id


@pytest.mark.parametrize(
    "args, message",
    [
        (["--task", "dy-walking"], "unknown task 'dy-walking'; choose one of dy-reaching"),
        (["--method", "ppo"], "unknown method 'ppo'; choose one of plain, her, dense, dense2, herplus, dher"),
        (["--velocity", "nan"], "velocity must be a finite number > 0"),
        (["--velocity", "0"], "velocity must be a finite number > 0"),
        (["--task", "dy-pushing", "--velocity", "0.016", "--env", "goal_start=ours"], r"valid range (0, 0.0130]"),
        (["--algo", "dqn"], "algo 'dqn' needs discrete actions, which dy-reaching does not have; use ddpg"),
        (["--test-episodes", "0"], "test_episodes must be an integer >= 1, got 0"),
        (["--episodes-per-epoch", "0"], "episodes_per_epoch must be an integer >= 1, got 0"),
        (["--episodes-per-epoch", "3"], "episodes_per_epoch must be a multiple of 2 for ddpg"),
        (["--task", "dy-snake", "--velocity", "0.5"], "velocity on dy-snake is whole cells per step"),
        (["--task", "dy-snake", "--velocity", "1.7"], "velocity on dy-snake is whole cells per step"),
        (["--epochs", "0"], "epochs must be an integer >= 1"),
    ],
)
def test_cli_train_rejects_bad_input_in_one_line(args, message, tmp_path):
    tiny = ["--epochs", "1", "--episodes-per-epoch", "2", "--test-episodes", "1"]  # the case's own flags win
    result = CliRunner().invoke(app, ["train", *tiny, *args, "--results", str(tmp_path)])
    assert result.exit_code == 2
    assert message in result.output
    assert not (tmp_path / "runs").exists()


def test_replay_options_reach_the_buffer_and_bad_names_are_one_line_errors():
    from dherbench.experiment.train import build_run

    run = build_run(RunConfig("dy-reaching", "dher", hyperparameters=(("buffer_size", 1000),
                                                                      ("replay.float32_storage", True))))
    assert run.model.replay_buffer.float32_storage
    assert run.model.replay_buffer.observations["observation"].dtype == np.float32
    with pytest.raises(ValueError, match=r"unknown replay option replay\.bogus for method her .*choose from .*"
                                         r"replay\.n_sampled_goal"):
        RunConfig("dy-reaching", "her", hyperparameters=(("replay.bogus", 1),)).resolved()


def test_metrics_round_trip_with_a_column_missing_from_early_rows(tmp_path):
    from dherbench.experiment import store

    rows = [{"epoch": 0, "test_success_rate": 0.5, "method": "her", "extra_metric": 3},
            {"epoch": 1, "test_success_rate": 1.0, "method": "her", "checkpoint_s": 0.02}]
    store.write_metrics(tmp_path / "m.parquet", rows)
    frame = store.read_metrics(tmp_path / "m.parquet")
    assert list(frame.columns) == [f.name for f in store.METRICS_SCHEMA] + ["extra_metric"]
    assert str(frame["epoch"].dtype) == "int64" and str(frame["velocity"].dtype) == "float64"
    assert frame["epoch"].tolist() == [0, 1] and np.isnan(frame["checkpoint_s"][0])
    assert frame["checkpoint_s"][1] == 0.02 and frame["method"].tolist() == ["her", "her"]
    assert frame["dher_matches"].tolist() == [0, 0] and frame["extra_metric"].tolist()[0] == 3
    assert store.metrics_summary(tmp_path / "m.parquet") == (2, 0.0)


def test_every_run_writes_the_declared_schema(tmp_path):
    import pyarrow.parquet as pq

    from dherbench.experiment import store

    for method in ("her", "dher"):
        config = _tiny("dy-reaching", method)
        train(config, out=tmp_path)
        schema = pq.read_schema(store.run_dir(tmp_path, config.run_id) / store.METRICS)
        assert schema.names == store.METRICS_SCHEMA.names
        assert [f.type for f in schema] == [f.type for f in store.METRICS_SCHEMA]


def test_unknown_hyperparameter_is_a_one_line_cli_error_naming_the_valid_ones(tmp_path):
    result = CliRunner().invoke(app, ["train", "--hp", "bogus=1", "--results", str(tmp_path)])
    assert result.exit_code == 2
    assert "unknown hyperparameter bogus for algo ddpg; choose from action_l2" in result.output
    assert "batch_size" in result.output and not any(tmp_path.iterdir())

"""A run's id is the hash of its effective configuration; config.json says how to compute it again."""

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from dherbench.baselines import methods
from dherbench.cli import app
from dherbench.environments import TASKS, make_env
from dherbench.experiment import store
from dherbench.experiment.config import RunConfig, canonical, config_hash
from dherbench.experiment.grid import expand, load_grid
from dherbench.experiment.migrate import legacy_run_id, migrate_folder
from dherbench.experiment.train import build_run, train

BASE = RunConfig("dy-reaching", "dher", velocity=0.011)


@pytest.mark.parametrize("spelled", [
    dict(hyperparameters=(("batch_size", 256),)),
    dict(hyperparameters=(("replay.future_p", 0.8),)),
    dict(hyperparameters=(("replay.distance_threshold", 0.01), ("gamma", 0.98))),
    dict(env_kwargs=(("start_jitter", 0.1),)),
    dict(env_kwargs=(("freeze", "recheck"), ("goal_start", "companion"))),
    dict(hyperparameters=(("goal_view", "live"), ("normalizer", "baselines"), ("next_goal", "next"))),
    dict(algo="ddpg", epochs=50, episodes_per_epoch=100, test_episodes=20),
])
def test_naming_a_default_gives_the_same_id(spelled):
    config = RunConfig("dy-reaching", "dher", velocity=0.011, **spelled)
    assert config.run_id == BASE.run_id
    assert config.resolved().hyperparameters == () and config.resolved().env_kwargs == ()


@pytest.mark.parametrize("task, method, one, other", [
    ("dy-snake", "plain", dict(env_kwargs=(("width", 20.0),)), dict(env_kwargs=(("width", 20),))),
    ("dy-snake", "plain", dict(env_kwargs=(("direction", (1.0, 0.0)),)), dict(env_kwargs=(("direction", [1, 0]),))),
    ("dy-snake", "plain", dict(hyperparameters=(("gamma", 0),)), dict(hyperparameters=(("gamma", 0.0),))),
    ("dy-reaching", "her", dict(env_kwargs=(("horizon", 40.0),)), dict(env_kwargs=(("horizon", 40),))),
    ("dy-reaching", "her", dict(env_kwargs=(("direction", (1, 0, 0)),)),
     dict(env_kwargs=(("direction", [1.0, 0.0, 0.0]),))),
    ("dy-reaching", "dher", dict(hyperparameters=(("replay.future_p", 1),)),
     dict(hyperparameters=(("replay.future_p", 1.0),))),
    ("dy-reaching", "her", dict(hyperparameters=(("batch_size", 128.0),)),
     dict(hyperparameters=(("batch_size", 128),))),
    ("dy-pushing", "her", dict(env_kwargs=(("direction", [0, 1, 0]),)), {}),  # its default, spelled in ints
    ("dy-reaching", "her", dict(hyperparameters=(("train_freq", 50),)), {}),  # SB3: 50 is (50, "step")
    ("dy-reaching", "her", dict(hyperparameters=(("train_freq", 20.0),)),
     dict(hyperparameters=(("train_freq", [20, "step"]),))),
    ("dy-snake", "plain", dict(hyperparameters=(("train_freq", (1, "step")),)), {}),  # DQN's default is 1
])
def test_two_spellings_of_one_value_give_one_id(task, method, one, other):
    a, b = RunConfig(task, method, **one).resolved(), RunConfig(task, method, **other).resolved()
    assert a.run_id == b.run_id and canonical(a.to_dict()) == canonical(b.to_dict())


def test_a_value_of_another_meaning_is_left_for_its_checker():
    assert RunConfig("dy-reaching", "her", hyperparameters=(("batch_size", 128.5),)).resolved().hyperparameters \
        == (("batch_size", 128.5),)
    assert RunConfig("dy-reaching", "her", hyperparameters=(("train_freq", (1, "episode")),)).resolved() \
        .hyperparameters == (("train_freq", (1, "episode")),)
    with pytest.raises(ValueError, match="direction must be a finite non-zero 3-vector"):
        RunConfig("dy-reaching", "her", env_kwargs=(("direction", (0, 0, 0)),)).resolved()


def test_changing_a_default_in_code_gives_a_new_id(monkeypatch):
    before = BASE.run_id
    ddpg = methods.ALGOS["ddpg"]
    monkeypatch.setitem(methods.ALGOS, "ddpg", dataclasses.replace(
        ddpg, hyperparameters={**ddpg.hyperparameters, "batch_size": 512}))
    assert BASE.run_id != before
    monkeypatch.setitem(methods.ALGOS, "ddpg", ddpg)
    assert BASE.run_id == before
    monkeypatch.setitem(methods.REPLAYS, "dher", methods.Replay(methods.REPLAYS["dher"].path, {"future_p": 0.5}))
    assert BASE.run_id != before


def test_changing_a_task_default_or_an_sb3_default_gives_a_new_id(monkeypatch):
    from dherbench.environments.registry import TaskSpec

    before = BASE.run_id
    parameters = TaskSpec.parameters
    monkeypatch.setattr(TaskSpec, "parameters", lambda self: {**parameters(self), "start_jitter": 0.05})
    assert BASE.run_id != before
    monkeypatch.undo()
    assert BASE.run_id == before
    real = methods.init_defaults  # as if SB3 changed DDPG's default n_steps
    monkeypatch.setattr(methods, "init_defaults", lambda cls, exclude=frozenset(): {
        **real(cls, exclude), **({"n_steps": 3} if "n_steps" in real(cls, exclude) else {})})
    assert BASE.run_id != before


def test_other_values_give_other_ids():
    ids = {RunConfig("dy-reaching", "dher", **kw).run_id for kw in (
        {}, {"seed": 1}, {"velocity": 0.001}, {"hyperparameters": (("batch_size", 128),)},
        {"hyperparameters": (("replay.future_p", 0.5),)}, {"env_kwargs": (("start_jitter", 0.05),)},
        {"epochs": 10}, {"env_kwargs": (("horizon", 40),)})}
    assert len(ids) == 8


def test_the_model_is_built_from_the_effective_configuration():
    config = RunConfig("dy-reaching", "dher", hyperparameters=(("buffer_size", 1000), ("replay.future_p", 0.5)))
    run = build_run(config)
    effective = config.resolved().effective()
    arguments = effective["algorithm"]["arguments"]
    assert run.model.buffer_size == arguments["buffer_size"] == 1000
    assert run.model.batch_size == arguments["batch_size"] and run.model.gamma == arguments["gamma"]
    assert run.model.replay_buffer.future_p == 0.5 and run.model.replay_buffer.seed == config.seed
    env = run.train_env.venv.envs[0].unwrapped
    for name, value in effective["task"]["parameters"].items():
        assert canonical(getattr(env, name)) == canonical(value), name
    # building a model must not write into the shared specs (SB3's DDPG adds n_critics to policy_kwargs)
    assert config.run_id == config_hash(effective) == config_hash(config.resolved().effective())
    assert "n_critics" not in methods.ALGOS["ddpg"].hyperparameters["policy_kwargs"]


def test_td3_keeps_two_critics_after_a_ddpg_run_in_the_same_process():
    """Regression: the specs shared one policy_kwargs dict, which DDPG's constructor wrote n_critics=1
    into, so TD3 and SAC built later in the same process silently had one critic."""
    build_run(RunConfig("dy-reaching", "her", hyperparameters=(("buffer_size", 1000),)))
    td3 = build_run(RunConfig("dy-reaching", "her", algo="td3", hyperparameters=(("buffer_size", 1000),)))
    assert len(td3.model.critic.q_networks) == 2


def test_config_json_holds_the_effective_configuration_and_provenance(tmp_path):
    config = RunConfig("dy-snake", "dher", epochs=1, episodes_per_epoch=2, test_episodes=1,
                       hyperparameters=(("learning_starts", 60),))
    train(config, out=tmp_path)
    saved = store.read_json(store.run_dir(tmp_path, config.run_id) / store.CONFIG)
    assert config_hash(saved["effective"]) == saved["run_id"] == config.run_id
    assert saved["effective"] == canonical(config.resolved().effective())
    # DQN on Dy-Snake: Baselines deepq's gamma (0.2.0)
    assert saved["effective"]["algorithm"]["arguments"]["gamma"] == 1.0
    provenance = saved["provenance"]
    import dherbench

    assert provenance["dherbench_version"] == provenance["packages"]["dherbench"] == dherbench.__version__
    assert provenance["packages"]["stable-baselines3"] and provenance["packages"]["torch"]
    assert provenance["cpu"]["model"] and provenance["cpu"]["torch_capability"]  # a run's bits depend on them
    assert "git_commit" in provenance and "git_dirty" in provenance
    assert provenance["classes"]["replay"] == "dherbench.baselines.dher.DHERReplayBuffer"
    # the stored request re-creates the run: same id from the folder's own file
    assert RunConfig.from_dict(saved).run_id == config.run_id


def test_provenance_names_the_dherbench_code_that_runs_not_the_installed_metadata(monkeypatch):
    """A checkout on PYTHONPATH can run beside another install of dherbench: the runs of one grid recorded
    "dherbench": "0.3.0" (the install) while 0.2.0's code trained them."""
    import dherbench
    from dherbench.experiment import provenance

    monkeypatch.setattr(provenance, "installed_version", lambda name: "0.0.1-installed")
    recorded = provenance.provenance()
    assert recorded["packages"]["dherbench"] == recorded["dherbench_version"] == dherbench.__version__
    assert recorded["packages"]["torch"] == "0.0.1-installed"  # the others still come from the metadata


@pytest.mark.parametrize("task", list(TASKS))
def test_horizon_is_honoured_by_episodes_and_schedule(task, tmp_path):
    env = make_env(task, horizon=7)
    env.reset(seed=0)
    steps, done = 0, False
    while not done:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        done = terminated or truncated
    assert steps <= 7 and (steps == 7 or terminated)
    if task == "dy-snake":
        return
    config = RunConfig(task, "her", epochs=1, episodes_per_epoch=4, test_episodes=2, velocity=0.005,
                       env_kwargs=(("horizon", 20),), hyperparameters=(("buffer_size", 500),))
    rows = train(config, out=tmp_path)
    assert rows[0]["epoch_env_steps"] == 4 * 20


def test_dqn_exploration_is_planned_over_the_task_horizon():
    config = RunConfig("dy-snake", "plain", epochs=3, episodes_per_epoch=10, env_kwargs=(("horizon", 30),))
    assert config.resolved().effective()["algorithm"]["arguments"]["planned_total_steps"] == 3 * 10 * 30


@pytest.mark.parametrize("kwargs, message", [
    (dict(test_episodes=0), "test_episodes must be an integer >= 1, got 0"),
    (dict(episodes_per_epoch=0), "episodes_per_epoch must be an integer >= 1, got 0"),
    (dict(episodes_per_epoch=5), "episodes_per_epoch must be a multiple of 2 for ddpg"),
    (dict(epochs=2.5), "epochs must be an integer >= 1, got 2.5"),
    (dict(env_kwargs=(("velocity", 0.02),)), "task parameter velocity is set by --velocity"),
    (dict(env_kwargs=(("bogus", 1),)), "unknown task parameter bogus for dy-reaching; choose from"),
])
def test_bad_schedules_and_task_parameters_are_one_line_errors(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        RunConfig("dy-reaching", "her", **kwargs).resolved()


@pytest.mark.parametrize("velocity", [0.5, 1.7, 0])
def test_snake_velocity_must_be_whole_cells(velocity):
    with pytest.raises(ValueError, match="velocity"):
        RunConfig("dy-snake", "plain", velocity=velocity).resolved()
    assert RunConfig("dy-snake", "plain", velocity=2.0).resolved().velocity == 2


# migration -------------------------------------------------------------------------------------------------
def _legacy_run(out, **request):
    """A run folder as the old rule stored it: request fields + run_id (hash of the request), metrics."""
    fields = dict(task="dy-reaching", method="her", seed=0, velocity=0.011, algo="ddpg", epochs=2,
                  episodes_per_epoch=10, test_episodes=2, hyperparameters={}, env_kwargs={})
    fields.update(request)
    run_id = legacy_run_id(fields)
    folder = store.run_dir(out, run_id)
    store.write_json(folder / store.CONFIG, {"run_id": run_id, **fields})
    store.write_metrics(folder / store.METRICS, [{"run_id": run_id, "epoch": e, "test_success_rate": 0.5,
                                                  "task": fields["task"], "method": fields["method"]}
                                                 for e in range(2)])
    return run_id, fields


def test_migration_rekeys_stored_runs_from_their_own_config(tmp_path):
    old, fields = _legacy_run(tmp_path)
    bad, _ = _legacy_run(tmp_path, method="ppo")
    tampered, _ = _legacy_run(tmp_path, seed=5)
    config = store.read_json(store.run_dir(tmp_path, tampered) / store.CONFIG)
    store.write_json(store.run_dir(tmp_path, tampered) / store.CONFIG, {**config, "seed": 6})

    dry = {m.old_id: m.action for m in migrate_folder(tmp_path, dry_run=True)}
    assert dry[old] == "would move" and (store.run_dir(tmp_path, old) / store.CONFIG).exists()
    result = {m.old_id: m for m in migrate_folder(tmp_path)}
    assert result[bad].action == "refused" and "unknown method 'ppo'" in result[bad].detail
    assert result[tampered].action == "refused" and "not to the folder's name" in result[tampered].detail
    moved = result[old]
    expected = RunConfig.from_dict(fields).run_id
    assert moved.action == "moved" and moved.new_id == expected != old
    folder = store.run_dir(tmp_path, expected)
    assert not store.run_dir(tmp_path, old).exists()
    assert set(pq.read_table(folder / store.METRICS).column("run_id").to_pylist()) == {expected}
    saved = store.read_json(folder / store.CONFIG)
    assert saved["run_id"] == expected == config_hash(saved["effective"])
    assert saved["provenance"]["migrated_from"] == old
    # refused runs are left exactly as they were; a second migration has nothing to do
    assert store.run_dir(tmp_path, bad).exists() and store.run_dir(tmp_path, tampered).exists()
    again = {m.old_id: m.action for m in migrate_folder(tmp_path)}
    assert again[expected] == "current"


def test_migration_completes_an_interrupted_move_and_refuses_duplicates(tmp_path):
    old, fields = _legacy_run(tmp_path)
    new_id = RunConfig.from_dict(fields).run_id
    # killed after rewriting config.json, before the rename
    config = RunConfig.from_dict(fields).resolved()
    store.write_json(store.run_dir(tmp_path, old) / store.CONFIG,
                     {"run_id": new_id, **config.to_dict(), "effective": canonical(config.effective())})
    (m,) = migrate_folder(tmp_path)
    assert m.action == "moved" and store.run_dir(tmp_path, new_id).is_dir()
    # the same run stored under its old id too: refused by name, nothing moved over it
    old2, _ = _legacy_run(tmp_path)
    result = {m.old_id: m for m in migrate_folder(tmp_path)}
    assert result[old2].action == "refused" and "stored twice" in result[old2].detail


def test_migrate_command_reports_per_run_and_fails_on_refusals(tmp_path):
    old, _ = _legacy_run(tmp_path)
    _legacy_run(tmp_path, method="ppo")
    result = CliRunner().invoke(app, ["migrate", "--results", str(tmp_path)])
    assert result.exit_code == 1
    assert f"{old} -> " in result.output and "moved" in result.output and "refused" in result.output
    assert "1 moved, 1 refused" in result.output


def test_committed_results_are_all_keyed_by_the_current_rule():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    folders = [p for base in (root / "results", *sorted((root / "benchmarks" / "results").glob("*")))
               for p in store.run_folders(base)]
    assert folders
    for folder in folders:
        saved = store.read_json(folder / store.CONFIG)
        assert "effective" in saved and config_hash(saved["effective"]) == saved["run_id"] == folder.name, folder


def test_every_committed_run_resolves_from_its_request_to_its_id():
    """Today's resolution (defaults, the form each value is stored in) moves no committed run's id."""
    from pathlib import Path

    folders = store.run_folders(Path(__file__).resolve().parents[1] / "results")
    assert folders
    for folder in folders:
        saved = store.read_json(folder / store.CONFIG)
        assert RunConfig.from_dict(saved).run_id == saved["run_id"], folder


# status, plot and report stay light -------------------------------------------------------------------------
@pytest.mark.parametrize("command", [["status"], ["report"], ["plot", "3a"]])
def test_analysis_commands_do_not_import_torch_or_sb3(command, tmp_path):
    results = tmp_path / "results"
    results.mkdir()
    code = ("import sys\nfrom dherbench.cli import app\n"
            f"try:\n    app({[*command, '--results', str(results)]!r})\n"
            "except SystemExit:\n    pass\n"
            "print('LOADED', 'torch' in sys.modules, 'stable_baselines3' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout
    assert "LOADED False False" in out, out


def test_status_of_a_grid_loads_no_torch_once_its_run_ids_are_recorded_and_they_are_the_resolved_ones(tmp_path):
    grid, options = "velocity", {"seeds": 2, "epochs": 3, "smoke": True}
    flags = [f"--{k}" if v is True else f"--{k}={v}" for k, v in options.items()]
    code = ("import sys\nfrom dherbench.cli import app\n"
            "try:\n    app(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
            "print('LOADED', 'torch' in sys.modules, 'stable_baselines3' in sys.modules, file=sys.stderr)")

    def status():
        return subprocess.run([sys.executable, "-c", code, "status", grid, *flags, "--results", str(tmp_path / "r"),
                               "--json"], env={**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")},
                              capture_output=True, text=True)

    first, again = status(), status()  # the first resolves the ids (and records them), the second reads them
    assert "LOADED False False" in again.stderr, again.stderr
    resolved = [c.run_id for c in expand(load_grid(grid), **options)[0]]  # with the training stack
    assert [r["run_id"] for r in json.loads(again.stdout)["runs"]] == resolved
    assert [r["run_id"] for r in json.loads(first.stdout)["runs"]] == resolved


def test_a_run_id_record_is_another_for_another_library_version_and_an_unreadable_one_is_resolved_again(
        tmp_path, monkeypatch):
    from dherbench.experiment import run_ids

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    key = run_ids.resolver()["key"]
    with monkeypatch.context() as patched:
        patched.setattr(run_ids.provenance, "installed_version",
                        lambda name: "9.9" if name == "stable-baselines3" else "1")
        run_ids.resolver.cache_clear()
        assert run_ids.resolver()["key"] != key
    run_ids.resolver.cache_clear()
    assert run_ids.resolver()["key"] == key
    grid = load_grid("herplus")
    runs = [run for _, run in run_ids.expand_recorded_cells(grid, smoke=True)[0]]
    record = run_ids.records_folder() / f"{key}.json"
    assert record.exists()
    record.write_text("{not json")
    again = [run for _, run in run_ids.expand_recorded_cells(grid, smoke=True)[0]]
    assert [r.run_id for r in again] == [r.run_id for r in runs] == [c.run_id for c in expand(grid, smoke=True)[0]]
    assert json.loads(record.read_text())["runs"]


def test_observation_arrays_are_not_shared_between_effective_configs():
    a = RunConfig("dy-reaching", "her").resolved().effective()
    a["algorithm"]["arguments"]["policy_kwargs"]["net_arch"].append(1)
    assert RunConfig("dy-reaching", "her").resolved().effective()["algorithm"]["arguments"]["policy_kwargs"] == {
        "net_arch": [256, 256, 256]}
    assert np.isfinite(a["algorithm"]["arguments"]["learning_rate"])


@pytest.mark.parametrize("args, message", [
    (["--env", "start_jitter=-1"], "dy-reaching / her (ddpg) cannot be built: ValueError: start_jitter"),
    (["--hp", "learning_rate='fast'"], "dy-reaching / her (ddpg) cannot be built"),
    (["--hp", "replay.goal_selection_strategy='sideways'", "--method", "herplus"],
     "dy-reaching / herplus (ddpg) cannot be built: KeyError"),
])
def test_bad_values_are_one_line_errors_before_anything_is_written(args, message, tmp_path):
    argv = ["train", "--method", "her", *args, "--epochs", "1", "--episodes-per-epoch", "2", "--test-episodes", "1",
            "--results", str(tmp_path)]
    result = CliRunner().invoke(app, argv)
    assert result.exit_code == 2, result.output
    assert message in result.output and len([ln for ln in result.output.splitlines() if ln.strip()]) == 1
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_a_stored_run_is_reproduced_from_its_folder_after_a_default_changed(monkeypatch, tmp_path):
    config = RunConfig("dy-reaching", "dher", velocity=0.011, hyperparameters=(("batch_size", 128),),
                       env_kwargs=(("start_jitter", 0.05),)).resolved()
    saved = {"run_id": config.run_id, **config.to_dict(), "effective": canonical(config.effective())}
    assert RunConfig.reproducing(saved).run_id == config.run_id
    ddpg = methods.ALGOS["ddpg"]  # a default changes later: the request alone would now be another run
    monkeypatch.setitem(methods.ALGOS, "ddpg", dataclasses.replace(ddpg, hyperparameters={**ddpg.hyperparameters,
                                                                                          "tau": 0.01}))
    assert RunConfig.from_dict(saved).run_id != saved["run_id"]
    again = RunConfig.reproducing(saved)
    assert again.run_id == saved["run_id"] and dict(again.hyperparameters)["tau"] == 0.05
    from dherbench.experiment.recipe import train_command

    assert "--hp tau=0.05" in train_command(saved, tmp_path)
    # a setting today's code no longer has cannot be reproduced, and says which
    broken = json.loads(json.dumps(saved))
    broken["effective"]["replay"]["options"]["retired_option"] = 1
    with pytest.raises(ValueError, match="cannot express replay.retired_option"):
        RunConfig.reproducing(broken)


def test_only_the_store_spells_the_run_folder_layout():
    """File names of a run folder live in experiment/store.py; everyone else asks it."""
    from pathlib import Path

    package = Path(store.__file__).resolve().parents[1]
    names = [store.CONFIG, store.METRICS, store.CHECKPOINT, store.MODEL, store.NORMALIZER, store.FAILED, store.LOCK]
    for path in package.rglob("*.py"):
        if path == Path(store.__file__).resolve():
            continue
        code = "\n".join(line for line in path.read_text().splitlines() if not line.lstrip().startswith("#"))
        for name in names:
            assert f'"{name}"' not in code and f"'{name}'" not in code, f"{path.relative_to(package)} spells {name}"


@pytest.mark.parametrize("task, method", [("dy-reaching", "dher"), ("dy-circling", "her"), ("dy-snake", "plain")])
def test_a_configuration_stored_before_settings_were_added_translates_to_todays(task, method, tmp_path):
    """0.2.0 added settings; a run stored before them is re-keyed at their earlier values."""
    from dherbench.experiment.migrate import migrate_folder, translate

    earlier = {"dy-snake": dict(env_kwargs=(("step_order", "food_first"),), hyperparameters=(("double_q", False),))
               }.get(task, dict(env_kwargs=(("freeze", "permanent"), ("goal_start", "ours")),
                                hyperparameters=(("normalizer", "vecnormalize"),)))
    today = RunConfig(task, method, epochs=2, **earlier).resolved()
    legacy = json.loads(json.dumps(canonical(today.effective())))  # as the code before the settings wrote it
    if task == "dy-snake":
        del legacy["task"]["parameters"]["step_order"], legacy["algorithm"]["arguments"]["double_q"]
    else:
        del legacy["learner"], legacy["algorithm"]["arguments"]["next_goal"], legacy["task"]["parameters"]["goal_start"]
        legacy["task"]["parameters"]["freeze_on_success"] = legacy["task"]["parameters"].pop("freeze") == "permanent"
        for key in ("assembly", "segment_length", "segments_per_batch"):
            legacy["replay"]["options"].pop(key, None)
    assert translate(legacy) == canonical(today.effective())
    old_id = config_hash(legacy)
    folder = store.run_dir(tmp_path, old_id)
    store.write_json(folder / store.CONFIG, {"run_id": old_id, **today.to_dict(), "effective": legacy})
    store.write_metrics(folder / store.METRICS, [{"run_id": old_id, "epoch": 0}])
    (m,) = migrate_folder(tmp_path)
    assert m.action == "moved" and m.new_id == today.run_id
    saved = store.read_json(store.run_dir(tmp_path, today.run_id) / store.CONFIG)
    assert saved["provenance"]["translated_from"]["run_id"] == old_id
    assert RunConfig.reproducing(saved).run_id == today.run_id

"""Grids, the runner and the store: de-duplication, resume after SIGKILL, failures, locks, bad input."""

import hashlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from dherbench.cli import app
from dherbench.experiment import store
from dherbench.experiment.config import RunConfig
from dherbench.experiment.grid import available_grids, expand, expand_cells, load_grid
from dherbench.experiment.launchers import launch
from dherbench.experiment.runner import run_one, run_state

TIMING = list(store.TIMING_COLUMNS)


def tiny(method="her", seed=0, epochs=3, **kwargs):
    return RunConfig("dy-reaching", method, seed=seed, epochs=epochs, episodes_per_epoch=2, test_episodes=2,
                     **kwargs).resolved()


def _metrics(out, config):
    return pd.read_parquet(Path(out) / "runs" / config.run_id / store.METRICS)


def _digest(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and not p.name.endswith(".lock")}


def test_grids_expand_and_share_runs():
    assert {"fig3", "velocity", "snake", "herplus", "full"} <= set(available_grids())
    fig3, _ = expand(load_grid("fig3"))
    velocity, _ = expand(load_grid("velocity"))
    assert len(fig3) == 3 * (5 + 4) * 5  # fig3: 5 methods, 4 of them as published too
    assert len(velocity) == (4 + 2) * 3 * 5  # 4 methods, DDPG and DDPG+HER as published too
    shared = {r.run_id for r in fig3} & {r.run_id for r in velocity}
    assert len(shared) == 5 * 5  # Dy-Reaching at 0.011 x DDPG and DDPG+HER (both views), DHER x 5 seeds
    assert all(r.epochs == 50 and r.episodes_per_epoch == 100 for r in fig3)
    full, skipped = expand(load_grid("full"))
    assert len({r.run_id for r in full}) == len(full)
    # the companion's goal start lets a path leave the table, so Dy-Pushing runs at 0.016 too ...
    assert not skipped and any(r.task == "dy-pushing" and r.velocity == 0.016 for r in full)
    # ... while our fitted start cannot fit it
    from dataclasses import replace

    _, skipped = expand(replace(load_grid("full"), env_kwargs={"goal_start": "ours"}))
    assert any("dy-pushing at velocity 0.016" in s for s in skipped)
    snake, _ = expand(load_grid("snake"))
    assert all(r.algo == "dqn" and r.epochs == 200 for r in snake)


def test_the_goal_view_grid_is_nine_cells_per_task_at_three_seeds_in_seed_major_order():
    cells, skipped = expand_cells(load_grid("goalview"))
    assert not skipped and len(cells) == 81 and len({c.run_id for _, c in cells}) == 81
    assert all(c.epochs == 50 and c.episodes_per_epoch == 100 and c.test_episodes == 20 and c.velocity == 0.011
               for _, c in cells)
    # seed 0 of every cell, then seed 1, then seed 2; within a seed the hypothesis cells first, every task in each
    assert [c.seed for _, c in cells] == [0] * 27 + [1] * 27 + [2] * 27
    order = [(cell.method, cell.variant) for cell, _ in cells[:27:3]]
    assert order == [("her", None), ("her", "published"), ("dher", None), ("plain", None), ("plain", "published"),
                     ("dense", None), ("dense", "published"), ("dense2", None), ("dense2", "published")]
    assert [cell.task for cell, _ in cells[:3]] == ["dy-reaching", "dy-circling", "dy-pushing"]
    published = [c for cell, c in cells if cell.variant == "published"]
    assert len(published) == 36 and all(dict(c.hyperparameters) == {"goal_view": "initial"} for c in published)
    assert all(dict(c.hyperparameters) == {} for cell, c in cells if cell.variant is None)
    # a run's id does not depend on how it was launched: `dherbench train --hp goal_view=initial` is the same run
    assert RunConfig("dy-reaching", "her", hyperparameters=(("goal_view", "initial"),)).run_id == published[0].run_id
    # fig3 holds these cells, with 5 seeds, and the dense baselines after them
    fig3 = {c.run_id for c in expand(load_grid("fig3"))[0]}
    assert {c.run_id for _, c in cells} <= fig3


def test_dherbench_run_starts_runs_seed_major(tmp_path):
    grid = tmp_path / "two.toml"
    grid.write_text('tasks = ["dy-reaching", "dy-pushing"]\nmethods = ["her", "dher"]\nseeds = 2\n'
                    '[variants.seen]\nmethods = ["her"]\nhyperparameters = { goal_view = "initial" }\n')
    runs, _ = expand(load_grid(grid))
    assert [(r.seed, r.method, dict(r.hyperparameters).get("goal_view", "live"), r.task) for r in runs[:6]] == [
        (0, "her", "live", "dy-reaching"), (0, "her", "live", "dy-pushing"),
        (0, "her", "initial", "dy-reaching"), (0, "her", "initial", "dy-pushing"),
        (0, "dher", "live", "dy-reaching"), (0, "dher", "live", "dy-pushing")]
    assert {r.seed for r in runs[6:]} == {1}


def test_variants_last_runs_every_method_before_any_variant_and_changes_no_run(tmp_path):
    base = ('tasks = ["dy-reaching"]\nmethods = ["dense", "dense2", "her"]\nseeds = 2\n{order}'
            '[variants.seen]\nmethods = ["dense2", "dense"]\nhyperparameters = {{ goal_view = "initial" }}\n')
    (tmp_path / "by_method.toml").write_text(base.format(order=""))
    (tmp_path / "last.toml").write_text(base.format(order='cell_order = "variants_last"\n'))
    last, _ = expand_cells(load_grid(tmp_path / "last.toml"))
    assert [(c.method, c.variant, r.seed) for c, r in last] == [
        ("dense", None, 0), ("dense2", None, 0), ("her", None, 0), ("dense", "seen", 0), ("dense2", "seen", 0),
        ("dense", None, 1), ("dense2", None, 1), ("her", None, 1), ("dense", "seen", 1), ("dense2", "seen", 1)]
    by_method, _ = expand_cells(load_grid(tmp_path / "by_method.toml"))
    assert [(c.method, c.variant) for c, _ in by_method[:5]] == [
        ("dense", None), ("dense", "seen"), ("dense2", None), ("dense2", "seen"), ("her", None)]
    assert {r.run_id for _, r in last} == {r.run_id for _, r in by_method}  # the order, not the runs
    (tmp_path / "bad.toml").write_text(base.format(order='cell_order = "random"\n'))
    with pytest.raises(ValueError, match="'cell_order' must be one of 'by_method', 'variants_last'"):
        load_grid(tmp_path / "bad.toml")


def test_smoke_shrinks_every_grid_to_one_seed_and_tiny_epochs():
    for name in available_grids():
        runs, _ = expand(load_grid(name), smoke=True)
        assert {r.seed for r in runs} == {0}
        assert all(r.epochs == 2 and r.episodes_per_epoch <= 10 for r in runs)
        full, _ = expand(load_grid(name))
        assert {(r.task, r.method, r.velocity) for r in runs} == {(r.task, r.method, r.velocity) for r in full}


def test_sigkill_mid_epoch_then_resume_equals_uninterrupted(tmp_path):
    config = tiny("dher", epochs=3)
    run_one(config.to_dict(), str(tmp_path / "clean"))
    clean = _metrics(tmp_path / "clean", config)

    out = tmp_path / "killed"
    script = textwrap.dedent(f"""
        from dherbench.experiment.runner import run_one
        run_one({config.to_dict()!r}, {str(out)!r})
    """)
    child = subprocess.Popen([sys.executable, "-c", script])
    metrics = out / "runs" / config.run_id / store.METRICS
    deadline = time.time() + 300
    while not metrics.exists() and time.time() < deadline and child.poll() is None:
        time.sleep(0.05)
    assert child.poll() is None, "the run finished before it could be killed"
    os.kill(child.pid, signal.SIGKILL)  # mid epoch 1: epoch 0 is stored
    child.wait()
    state = run_state(config, out)
    assert state.state == "partial" and state.epochs_done < 3
    assert run_one(config.to_dict(), str(out))["status"] == "done"
    resumed = _metrics(out, config)
    pd.testing.assert_frame_equal(resumed.drop(columns=TIMING), clean.drop(columns=TIMING))
    assert not (out / "runs" / config.run_id / store.CHECKPOINT).exists()


def test_a_failing_run_is_recorded_and_the_grid_goes_on(tmp_path):
    good = tiny("plain", epochs=1)
    bad = tiny("plain", epochs=1, hyperparameters=(("train_freq", (50, "fortnight")),))  # SB3 raises on it
    results = launch([bad, good], tmp_path, jobs=2)
    status = {r["run_id"]: r["status"] for r in results}
    assert status == {bad.run_id: "failed", good.run_id: "done"}
    failed = json.loads((tmp_path / "runs" / bad.run_id / store.FAILED).read_text())
    assert "fortnight" in failed["traceback"]
    assert run_state(bad, tmp_path).state == "failed"
    # running again skips the finished run and retries the failed one
    again = {r["run_id"]: r["status"] for r in launch([bad, good], tmp_path, jobs=1)}
    assert again == {bad.run_id: "failed", good.run_id: "skipped"}


def test_two_processes_on_one_folder_train_each_run_once(tmp_path):
    config = tiny("her", epochs=2)
    script = textwrap.dedent(f"""
        import json
        from dherbench.experiment.runner import run_one
        print(json.dumps(run_one({config.to_dict()!r}, {str(tmp_path)!r})))
    """)
    children = [subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True) for _ in range(2)]
    statuses = sorted(json.loads(c.communicate()[0].strip().splitlines()[-1])["status"] for c in children)
    assert statuses in (["done", "running elsewhere"], ["done", "skipped"])
    assert len(_metrics(tmp_path, config)) == 2


def test_corrupt_metrics_are_reported_by_name_and_left_in_place(tmp_path):
    config = tiny("plain", epochs=1)
    folder = tmp_path / "runs" / config.run_id
    folder.mkdir(parents=True)
    (folder / store.METRICS).write_bytes(b"PAR1 this is not a parquet file")
    before = _digest(folder)
    state = run_state(config, tmp_path)
    assert state.state == "corrupt" and str(folder / store.METRICS) in state.detail
    assert run_one(config.to_dict(), str(tmp_path))["status"] == "corrupt"
    assert _digest(folder) == before


@pytest.fixture()
def stored_run(tmp_path):
    """A results folder holding one finished run, to check bad input leaves it alone."""
    config = tiny("plain", epochs=1)
    run_one(config.to_dict(), str(tmp_path))
    return tmp_path, _digest(tmp_path)


@pytest.mark.parametrize(
    "args, message",
    [
        (["run", "fig9"], "unknown grid 'fig9'; choose one of"),
        (["run", "fig3", "--seeds", "0"], "seeds must be an integer >= 1"),
        (["run", "fig3", "--epochs", "0"], "epochs must be an integer >= 1"),
        (["run", "fig3", "--launcher", "k8s"], "unknown launcher 'k8s'; choose one of local, ray, slurm"),
        (["sweep", "gravity"], "unknown factor 'gravity'; choose one of velocity"),
        (["sweep", "velocity", "--task", "dy-flying"], "unknown task 'dy-flying'; choose one of dy-reaching"),
        (["sweep", "velocity", "--methods", "her,ppo"], "unknown method 'ppo'; choose one of plain, her"),
        (["sweep", "velocity", "--values", "0.011,-1"], "velocity must be a finite number > 0"),
        (["sweep", "velocity", "--values", "nan"], "velocity must be a finite number > 0"),
        (["sweep", "velocity", "--values", "0.011,abc"], "values must be comma-separated numbers"),
    ],
)
def test_bad_input_gets_one_line_and_touches_nothing(stored_run, args, message):
    out, before = stored_run
    result = CliRunner().invoke(app, [*args, "--results", str(out), "--smoke"] if args[0] != "status" else args)
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert len([line for line in result.output.strip().splitlines() if line.strip()]) <= 2
    assert _digest(out) == before


def test_unwritable_out_is_a_one_line_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    result = CliRunner().invoke(app, ["run", "fig3", "--smoke", "--results", str(blocker / "results")])
    assert result.exit_code == 2 and "not writable" in result.output


def test_run_smoke_twice_then_status_all_done(tmp_path):
    grid = tmp_path / "mini.toml"
    grid.write_text('tasks = ["dy-reaching", "dy-snake"]\nmethods = ["her", "dher"]\nvelocities = [0.011]\n')
    runner = CliRunner()
    first = runner.invoke(app, ["run", str(grid), "--smoke", "--jobs", "2", "--results", str(tmp_path / "r")])
    assert first.exit_code == 0, first.output
    assert "4 of 4 runs finished; 0 failed" in first.output
    # not a terminal (as in a log or CI): a line per finished run, and the summary set apart
    progress = [line for line in first.output.splitlines() if line.startswith("[")]
    assert [line.split()[0] for line in progress] == ["[1/4]", "[2/4]", "[3/4]", "[4/4]"], first.output
    assert all(" done " in line and "dy-" in line for line in progress)
    assert "\n\nmini (smoke): 4 of 4 runs finished" in first.output
    second = runner.invoke(app, ["run", str(grid), "--smoke", "--results", str(tmp_path / "r")])
    assert "0 to run" in second.output
    status = runner.invoke(app, ["status", str(grid), "--smoke", "--results", str(tmp_path / "r")])
    assert "4 done" in status.output
    dry = runner.invoke(app, ["run", str(grid), "--seeds", "1", "--results", str(tmp_path / "r"), "--dry-run"])
    assert "4 runs (4 missing)" in dry.output and "CPU-hours left" in dry.output
    listed = [line for line in dry.output.splitlines() if line.startswith("  ")]  # each run it would train
    assert len({line.split()[0] for line in listed}) == 4, dry.output
    assert all(" seed 0  missing 0/" in line and line.endswith(" CPU-min") for line in listed), dry.output


@pytest.mark.parametrize("line, key, allowed", [
    ("seeds = [1, 2]", "'seeds'", "an integer >= 1"),
    ("seeds = 2.5", "'seeds'", "an integer >= 1"),
    ("seeds = true", "'seeds'", "an integer >= 1"),
    ("velocities = 0.011", "'velocities'", "a list of numbers > 0"),
    ('velocities = ["fast"]', "'velocities'", "a list of numbers > 0"),
    ("schedule = 5", "'schedule'", "a table with epochs"),
    ('schedule = { epochs = "5" }', "'schedule.epochs'", "an integer >= 1"),
    ("schedule = { epochs = 2.5 }", "'schedule.epochs'", "an integer >= 1"),
    ("hyperparameters = 3", "'hyperparameters'", "a table of NAME = VALUE"),
    ("env_kwargs = [1]", "'env_kwargs'", "a table of task parameters"),
    ("algo = 5", "'algo'", "an algorithm name"),
    ('algo = "ppo"', "unknown algo 'ppo'", "choose one of ddpg, td3, sac, dqn"),
    ("figures = '3a'", "'figures'", "a list of figure ids"),
    ("description = 1", "'description'", "a string"),
])
def test_grid_file_with_a_wrong_type_names_file_key_and_allowed_values(stored_run, tmp_path_factory, line, key,
                                                                       allowed):
    out, before = stored_run
    grid = tmp_path_factory.mktemp("grids") / "bad.toml"
    grid.write_text(f'tasks = ["dy-reaching"]\nmethods = ["her"]\n{line}\n')
    result = CliRunner().invoke(app, ["run", str(grid), "--dry-run", "--results", str(out)])
    assert result.exit_code == 2, result.output
    assert result.output.startswith(f"error: grid {grid}: ") and key in result.output and allowed in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert _digest(out) == before


@pytest.mark.parametrize("text, message", [
    ('tasks = "dy-reaching"\nmethods = ["her"]\n', "'tasks' must be a non-empty list of task names"),
    ('tasks = ["dy-reaching"]\nmethods = []\n', "'methods' must be a non-empty list of method names"),
    ('tasks = ["dy-reaching"]\n', "'methods' must list at least one entry"),
    ('tasks = ["dy-reaching"]\nmethods = ["her"]\n[hyperparameters]\nbogus = 1\n', "unknown hyperparameter bogus"),
    ('tasks = ["dy-reaching"]\nmethods = ["her"]\n[variants.p]\nmethods = ["dher"]\n'
     'hyperparameters = { goal_view = "initial" }\n',
     "'variants.p.methods' names dher, not among the grid's methods (her)"),
    ('tasks = ["dy-reaching"]\nmethods = ["her"]\n[variants.p]\nmethods = ["her"]\nlabel = 3\n'
     'hyperparameters = { goal_view = "initial" }\n', "'variants.p.label' must be a string"),
    ('tasks = ["dy-reaching"]\nmethods = ["her"]\n[variants.p]\nmethods = ["her"]\n', "'variants.p' sets nothing"),
    ('tasks = ["dy-reaching"]\nmethods = ["her"]\n[variants.p]\nmethods = ["her"]\ncolour = "red"\n',
     "unknown keys ['colour'] in 'variants.p'; valid keys: algo, description, env_kwargs, hyperparameters, label, "
     "methods"),
    ('tasks = ["dy-reaching"]\nmethods = ["her"]\nvariants = 3\n', "'variants' must be a table of [variants.NAME]"),
    ('tasks = ["dy-reaching"]\nmethods = ["her"]\n[variants.p]\nmethods = ["her"]\n'
     'hyperparameters = { goal_view = "peek" }\n',
     "unknown goal_view 'peek'; choose one of live, initial"),
])
def test_grid_errors_from_expansion_name_the_file_too(tmp_path, text, message):
    grid = tmp_path / "bad.toml"
    grid.write_text(text)
    result = CliRunner().invoke(app, ["run", str(grid), "--dry-run", "--results", str(tmp_path / "r")])
    assert result.exit_code == 2 and f"grid {grid}: " in result.output and message in result.output, result.output


def test_a_directory_as_the_grid_path_is_a_one_line_error(tmp_path):
    folder = tmp_path / "grids.toml"
    folder.mkdir()
    result = CliRunner().invoke(app, ["run", str(folder), "--dry-run", "--results", str(tmp_path / "r")])
    assert result.exit_code == 2 and f"grid {folder} is a directory" in result.output, result.output


def test_a_cells_reading_is_its_variants_label_or_the_base_label_where_the_method_has_variants():
    grid = load_grid("goalview")
    assert grid.reading("her", "published") == "as published, goal at reset"
    assert grid.reading("her", None) == "live goal"
    assert grid.reading("dher", None) == ""  # DHER runs in one reading only


def test_every_shipped_grid_names_real_figures_and_every_figure_names_its_grid():
    """A grid's `figures` and a figure's `grid` are two ends of one link: neither may point at nothing."""
    from dherbench.analysis.figures import FIGURES
    from dherbench.experiment.grid import available_grids, load_grid

    grids = {name: load_grid(name) for name in available_grids()}
    for name, grid in grids.items():
        unknown = set(grid.figures) - set(FIGURES)
        assert not unknown, f"{name}.toml names figures {sorted(unknown)} that FIGURES lacks"
    for figure_id, spec in FIGURES.items():
        assert spec.grid in grids, f"figure {figure_id} reads grid {spec.grid!r}, which is not shipped"
        assert figure_id in grids[spec.grid].figures, f"{spec.grid}.toml does not list figure {figure_id}"

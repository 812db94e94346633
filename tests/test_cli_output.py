"""The command line reads well at 80 columns and in a pipe, names its folder one way, fails on output in one line."""

import errno
import json
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dherbench.cli import app
from dherbench.environments import TASKS
from dherbench.experiment import store
from dherbench.experiment.train import stored_config

COMMITTED = Path(__file__).resolve().parents[1] / "results" / "runs"
COMMANDS = ("envs", "algos", "train", "run", "sweep", "status", "plot", "report", "render", "verify")
RESULTS_COMMANDS = ("train", "run", "sweep", "status", "plot", "report", "render", "verify")


def _invoke(*args, **kwargs):
    return CliRunner().invoke(app, list(args), terminal_width=80, **kwargs)


@pytest.fixture()
def results(tmp_path):
    """A results folder with two committed (finished) runs copied in, both at their method's and task's defaults
    (no variant): their committed files only, so a model or checkpoint that training left in this checkout does
    not change what the tests see."""
    def plain(folder):
        config = json.loads((folder / store.CONFIG).read_text())
        return not config["hyperparameters"] and not config["env_kwargs"]

    for run in [p for p in sorted(COMMITTED.iterdir()) if (p / store.METRICS).exists() and plain(p)][:2]:
        (tmp_path / "runs" / run.name).mkdir(parents=True)
        for name in (store.CONFIG, store.METRICS):
            shutil.copy2(run / name, tmp_path / "runs" / run.name / name)
    return tmp_path


# --- reading the output ---------------------------------------------------------------------------------------


def test_envs_in_a_pipe_keeps_every_name_and_parameter_whole_within_80_columns():
    result = _invoke("envs")
    assert result.exit_code == 0
    lines = result.output.splitlines()
    assert max(len(line) for line in lines) <= 80
    for spec in TASKS.values():
        assert any(line.startswith(spec.name + " ") and spec.env_id in line for line in lines)
        for name, value in spec.parameters().items():
            assert any(f"{name}={value!r}" in line for line in lines), (name, value)


def test_envs_json_is_machine_readable():
    rows = json.loads(_invoke("envs", "--json").output)
    assert [r["name"] for r in rows] == list(TASKS)
    assert rows[0]["parameters"]["velocity"] == TASKS["dy-reaching"].parameters()["velocity"]


def test_algos_lists_every_hyperparameter_its_default_and_each_choice_within_80_columns():
    from dherbench.baselines.methods import ALGOS, algorithm_arguments

    result = _invoke("algos")
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert max(len(line) for line in lines) <= 80
    for algo in ALGOS.values():
        assert any(line.startswith(algo.name + " ") for line in lines)
        for name, value in algorithm_arguments(algo, {}).items():
            assert f"{name}={value!r}" in result.output, (algo.name, name)
    text = " ".join(result.output.split())
    assert "td_loss: huber | squared (first: the default)" in text and "Dy-Snake's Q drifts" in text
    assert "next_goal: next | current" in text and "goal_view=live | initial (default live)" in text


def test_algos_json_is_machine_readable():
    rows = {r["name"]: r for r in json.loads(_invoke("algos", "--json").output)}
    assert rows["dqn"]["hyperparameters"]["td_loss"] == "huber"
    assert rows["dqn"]["choices"]["td_loss"]["values"] == ["huber", "squared"] and not rows["dqn"]["learner_settings"]
    assert rows["ddpg"]["learner_settings"]["goal_view"]["default"] == "live"


def test_status_in_a_pipe_shows_whole_run_ids_and_task_names_within_80_columns(results):
    result = _invoke("status", "--results", str(results))
    assert result.exit_code == 0, result.output
    head, *lines = result.output.splitlines()
    assert head == f"{results}: 2 runs"  # the folder whole, however long the temporary folder's path is
    assert max(len(line) for line in lines) <= 80, result.output
    for folder in (results / "runs").iterdir():
        config = json.loads((folder / store.CONFIG).read_text())
        assert any(folder.name in line and f" {config['task']} " in line and " done " in line for line in lines)


def test_status_of_a_grid_with_variants_names_each_runs_variant_whole_in_a_pipe(tmp_path):
    """A variant's runs share task, method, velocity and seed with the grid's own: the variant tells them apart."""
    from dherbench.experiment.grid import expand_cells, load_grid

    grid = load_grid("goalview")
    args = ("status", "goalview", "--smoke", "--results", str(tmp_path))
    rows = json.loads(_invoke(*args, "--json").output)["runs"]
    pairs, _ = expand_cells(grid, smoke=True)
    assert [r["run_id"] for r in rows] == [config.run_id for _, config in pairs]
    assert [r["variant"] for r in rows] == [cell.variant for cell, _ in pairs]
    assert {r["reading"] for r in rows} == {"live goal", "as published, goal at reset", ""}  # dher: no variant
    result = _invoke(*args)
    assert result.exit_code == 0 and "…" not in result.output, result.output
    header = result.output.splitlines()[1].split()
    assert header[:4] == ["run_id", "task", "method", "variant"]
    for row in rows:
        [line] = [line for line in result.output.splitlines() if line.startswith(row["run_id"])]
        assert line.split()[3] == (row["variant"] or "0.011"), line  # the grid's own cell: an empty variant


def test_a_grid_in_a_log_gets_a_line_per_finished_run_and_a_heartbeat(tmp_path, monkeypatch):
    """Outside a terminal the progress display prints plain lines: each finished run by its cell, then, every
    HEARTBEAT_S, the headline with what is running."""
    import io

    from rich.console import Console

    from dherbench.experiment.grid import expand_cells, load_grid
    from dherbench.progress import GridProgress, cell_name

    grid = load_grid("goalview")
    cells, _ = expand_cells(grid, smoke=True)
    todo = [run for _, run in cells][:3]
    readings = {run.run_id: grid.reading(cell.method, cell.variant) for cell, run in cells}
    log = io.StringIO()
    monkeypatch.setattr(GridProgress, "HEARTBEAT_S", 0.0)
    with GridProgress(Console(file=log, width=200), "goalview (smoke)", todo, tmp_path, 2, readings) as progress:
        progress.update({"finished": [{"run_id": todo[0].run_id, "status": "done", "seconds": 90.0}], "pending": 2})
    first, beat = log.getvalue().splitlines()
    assert first == f"[1/3] done     {todo[0].run_id}  {cell_name(todo[0], readings)}  1.5 min wall"
    assert readings[todo[0].run_id] and f" {todo[0].method} ({readings[todo[0].run_id]}) " in first
    assert beat.startswith("goalview (smoke): done 1/3, running 0, failed 0, ETA ") and beat.endswith("; running: ")


def test_runs_of_one_task_method_velocity_and_seed_are_told_apart_as_they_finish(tmp_path):
    """A grid with a variant: each finished run's line says which of its method's cells it is, as the legend does."""
    (tmp_path / "two.toml").write_text('tasks = ["dy-snake"]\nmethods = ["plain"]\nbase_label = "Huber loss"\n'
                                       '[variants.squared]\nlabel = "squared loss"\nmethods = ["plain"]\n'
                                       'hyperparameters = { td_loss = "squared" }\n')
    result = _invoke("run", str(tmp_path / "two.toml"), "--smoke", "--jobs", "1", "--results", str(tmp_path))
    assert result.exit_code == 0, result.output
    finished = [line for line in result.output.splitlines() if line.startswith("[")]
    assert len(finished) == 2 and len({line.split()[2] for line in finished}) == 2, result.output  # two run ids
    assert any(" plain (Huber loss) v=" in line for line in finished), result.output
    assert any(" plain (squared loss) v=" in line for line in finished), result.output


def test_status_without_variants_has_no_variant_column(results):
    header = _invoke("status", "--results", str(results)).output.splitlines()[1]
    assert header.split() == ["run_id", "task", "method", "velocity", "seed", "state", "epochs", "CPU", "time"]


def test_status_prints_the_status_that_inventory_builds(results):
    """The command lays out ``inventory.Status`` as it is: its JSON, a table row per ``StatusRow``, its tally."""
    from dherbench.experiment.inventory import stored_status

    built = stored_status(results)
    assert json.loads(_invoke("status", "--results", str(results), "--json").output) == json.loads(
        json.dumps(built.json()))
    lines = _invoke("status", "--results", str(results)).output.splitlines()
    assert lines[0] == f"{built.name}: {len(built.rows)} runs" and lines[-1] == built.tally()
    assert built.tally().startswith("2 done; ") and not built.has_variants
    assert lines[1].split() == " ".join(built.columns()).split()
    for row, line in zip(built.rows, lines[2:]):
        assert line.split()[:3] == list(row.cells(built.has_variants)[:3]) and f" {row.state.state} " in line


def _committed(task, method, seed, hyperparameters=None, env_kwargs=None):
    """The folder of the committed finished run of that cell made with exactly these overrides."""
    for folder in sorted(COMMITTED.iterdir()):
        config = json.loads((folder / store.CONFIG).read_text())
        if ((config["task"], config["method"], config["seed"], config["velocity"]) == (task, method, seed, 0.011)
                and config["hyperparameters"] == (hyperparameters or {}) and config["env_kwargs"] == (env_kwargs or {})
                and config["epochs"] == 50 and (folder / store.METRICS).exists()):
            return folder
    raise LookupError((task, method, seed, hyperparameters, env_kwargs))


def _copy_run(folder, results, env_kwargs=None):
    """A committed run copied into ``results``; ``env_kwargs``: as if made with those task parameters too (its
    effective configuration, and so its id, changed to match)."""
    from dherbench.experiment.config import config_hash

    config = json.loads((folder / store.CONFIG).read_text())
    if env_kwargs:
        config["env_kwargs"] = {**config["env_kwargs"], **env_kwargs}
        config["effective"]["task"]["parameters"].update(env_kwargs)
        config["run_id"] = config_hash(config["effective"])
    target = results / "runs" / config["run_id"]
    target.mkdir(parents=True)
    (target / store.CONFIG).write_text(json.dumps(config))
    shutil.copy2(folder / store.METRICS, target / store.METRICS)
    return config["run_id"]


def test_status_without_a_grid_names_each_runs_variant_and_orders_by_cell_variant_and_seed(tmp_path):
    """Live and as-published DDPG, or the angle and arc speed units, are different rows of one cell."""
    live = _committed("dy-circling", "plain", 0)
    ids = {"reaching": _copy_run(_committed("dy-reaching", "dher", 1), tmp_path),
           "her": _copy_run(_committed("dy-circling", "her", 0), tmp_path),
           "arc": _copy_run(live, tmp_path, {"speed_unit": "arc"}),
           "published": _copy_run(_committed("dy-circling", "plain", 0, {"goal_view": "initial"}), tmp_path),
           "seed 1": _copy_run(_committed("dy-circling", "plain", 1), tmp_path),
           "live": _copy_run(live, tmp_path)}
    rows = json.loads(_invoke("status", "--results", str(tmp_path), "--json").output)["runs"]
    # the registries' task and method order, then velocity, the method's own cell first, then seed
    assert [r["run_id"] for r in rows] == [ids[k] for k in ("reaching", "live", "seed 1", "published", "arc", "her")]
    result = _invoke("status", "--results", str(tmp_path))
    assert result.exit_code == 0, result.output
    assert result.output.splitlines()[1].split()[:4] == ["run_id", "task", "method", "variant"]
    header = result.output.splitlines()[1]
    column = slice(header.index("variant"), header.index("velocity"))
    variant = {line.split()[0]: line[column].strip() for line in result.output.splitlines()[2:]
               if line.split() and line.split()[0] in ids.values()}
    assert variant[ids["published"]] == "goal_view=initial" and variant[ids["arc"]] == "speed_unit=arc"
    assert variant[ids["live"]] == variant[ids["her"]] == ""
    assert {r["run_id"]: r["settings"] for r in rows}[ids["arc"]] == "speed_unit=arc"


def test_status_of_a_grid_names_the_task_parameters_every_cell_runs_with(tmp_path):
    """arc.toml's Dy-Circling runs (speed_unit=arc) read apart from fig3's (the default angle unit)."""
    args = ("--smoke", "--results", str(tmp_path), "--json")
    arc = json.loads(_invoke("status", "arc", *args).output)["runs"]
    fig3 = json.loads(_invoke("status", "fig3", *args).output)["runs"]
    assert arc and {r["settings"] for r in arc} == {"speed_unit=arc"}
    assert {r["settings"] for r in fig3 if r["task"] == "dy-circling"} == {""}
    lines = _invoke("status", "arc", "--smoke", "--results", str(tmp_path)).output.splitlines()
    published = {r["run_id"] for r in arc if r["variant"] == "published"}
    assert published and all("published, speed_unit=arc" in line for line in lines if line.split()[0] in published)
    assert all(" speed_unit=arc " in line for line in lines if line.split()[0] in {r["run_id"] for r in arc})


@pytest.mark.parametrize("method, dher_columns", [("plain", False), ("her", False), ("dher", True)])
def test_the_epoch_line_shows_what_the_method_has(tmp_path, method, dher_columns):
    result = _invoke("train", "--task", "dy-snake", "--method", method, "--epochs", "1", "--episodes-per-epoch", "2",
                     "--test-episodes", "1", "--results", str(tmp_path))
    assert result.exit_code == 0, result.output
    [line] = [line for line in result.output.splitlines() if line.startswith("epoch ")]
    assert "test success" in line and "train success" in line and "steps/s" in line
    assert ("dher matches" in line) == dher_columns and ("assembled" in line) == dher_columns, line


@pytest.mark.parametrize("command", COMMANDS)
def test_help_at_80_columns_shows_every_option_name_whole(command):
    result = _invoke(command, "--help")
    assert result.exit_code == 0
    assert "…" not in result.output
    assert max(len(line) for line in result.output.splitlines()) <= 80, result.output
    from typer.main import get_command

    click_command = get_command(app).commands[command]
    for param in click_command.params:
        for name in param.opts:
            if name.startswith("--"):
                assert re.search(rf"(^|\s|/){re.escape(name)}(\s|$|,)", result.output, re.M), name
    for name in TASKS if command == "train" else ():
        assert name in result.output  # "dy-snake", not "dy-\nsnake"


def test_top_level_help_lists_every_command_without_cutting_its_description():
    result = _invoke("--help")
    assert result.exit_code == 0
    lines = result.output.splitlines()
    for command in COMMANDS:
        [line] = [line for line in lines if line.strip().startswith(command + " ")]
        assert not line.rstrip().endswith("...") and len(line) <= 80, line


# --- one name for the results folder --------------------------------------------------------------------------


@pytest.mark.parametrize("command", RESULTS_COMMANDS)
def test_the_results_folder_is_results_everywhere_and_out_means_nothing(command):
    text = _invoke(command, "--help").output
    assert "--results" in text and "--out" not in text


def test_render_names_its_gif_option_gif():
    assert "--gif" in _invoke("render", "--help").output


def test_run_help_names_every_shipped_grid():
    from dherbench.experiment.grid import available_grids

    text = " ".join(_invoke("run", "--help").output.split())
    assert available_grids() and all(name in text for name in available_grids())


def test_plot_help_names_every_figure_of_the_registry():
    from dherbench.analysis.figures import FIGURES

    words = _invoke("plot", "--help").output.split()
    assert all(figure_id in words for figure_id in FIGURES), words


def test_the_command_line_loads_neither_pandas_nor_scipy_until_a_command_needs_them():
    """Each training worker imports it too; `plot --help` reads the figures' registry only when it is shown."""
    code = "import sys, dherbench.cli; print([name for name in ('pandas', 'scipy') if name in sys.modules])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


# --- smoke runs stay out of the reference results ------------------------------------------------------------


def test_smoke_runs_go_to_results_smoke_unless_results_is_given(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "one.toml").write_text('tasks = ["dy-snake"]\nmethods = ["plain"]\n')
    result = _invoke("run", "one.toml", "--smoke", "--jobs", "1")
    assert result.exit_code == 0, result.output
    assert list((tmp_path / "results-smoke" / "runs").glob("*/metrics.parquet"))
    assert not (tmp_path / "results").exists()
    status = _invoke("status", "one.toml", "--smoke")
    assert "1 done" in status.output
    assert "results-smoke" in _invoke("run", "fig3", "--smoke", "--dry-run").output


# --- plot, report, render: input and output problems ----------------------------------------------------------


@pytest.mark.parametrize("command", ["plot", "report"])
def test_plot_and_report_on_an_empty_or_mistyped_folder_fail_and_create_nothing(tmp_path, command):
    for folder in (tmp_path / "resluts", tmp_path / "empty"):
        if folder.name == "empty":
            folder.mkdir()
        result = _invoke(command, "--results", str(folder))
        assert result.exit_code == 2, result.output
        assert f"no stored runs under {folder / 'runs'}" in result.output
        assert len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "resluts").exists() and list((tmp_path / "empty").iterdir()) == []


@pytest.mark.parametrize("command", ["plot", "report"])
def test_plot_and_report_when_the_results_path_is_a_file(tmp_path, command):
    path = tmp_path / "results"
    path.write_text("not a folder")
    result = _invoke(command, "--results", str(path))
    assert result.exit_code == 2 and "Traceback" not in result.output, result.output


@pytest.mark.parametrize("command", ["plot", "report"])
def test_plot_and_report_on_read_only_output_are_one_line(results, command):
    (results / "figures").write_text("a file where the figures folder goes")  # as unwritable as read-only
    result = _invoke(command, "--results", str(results))
    assert result.exit_code == 2, result.output
    assert result.output.startswith("error: cannot write the ") and len(result.output.splitlines()) == 1
    assert "a file is in the way where a folder should be" in result.output


@pytest.mark.parametrize("command", ["plot", "report"])
def test_a_full_disk_is_one_line_and_leaves_the_old_files_whole(results, monkeypatch, command):
    assert _invoke("report", "--results", str(results)).exit_code == 0
    before = {p: p.read_bytes() for p in results.rglob("*") if p.suffix in (".png", ".md")}
    import matplotlib.figure

    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full)
    result = _invoke(command, "--results", str(results))
    assert result.exit_code == 2, result.output
    assert "No space left on device" in result.output and len(result.output.splitlines()) == 1
    assert {p: p.read_bytes() for p in results.rglob("*") if p.suffix in (".png", ".md")} == before
    assert not [p for p in results.rglob(".*.tmp")]


def test_render_into_an_unwritable_gif_path_is_one_line(tmp_path):
    from dherbench.baselines.methods import ALGOS
    from dherbench.environments import make_env
    from dherbench.experiment import store
    from dherbench.experiment.config import RunConfig

    model = ALGOS["dqn"].cls("MultiInputPolicy", make_env("dy-snake", width=8, height=8), learning_starts=10,
                             buffer_size=100, policy_kwargs={"net_arch": [8]}, device="cpu", seed=0)
    config = RunConfig("dy-snake", "plain", epochs=1, env_kwargs=(("height", 8), ("width", 8))).resolved()
    folder = store.run_dir(tmp_path, config.run_id)
    store.write_json(folder / store.CONFIG, stored_config(config.resolved(), config.resolved().effective()))
    model.save(folder / store.MODEL)
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = _invoke("render", config.run_id, "--results", str(tmp_path), "--episodes", "1",
                     "--gif", str(blocker / "x.gif"))
    assert result.exit_code == 2, result.output
    assert result.output.startswith("error: cannot write the GIF") and len(result.output.splitlines()) == 1


def test_render_of_a_committed_run_says_the_policy_is_not_committed_and_how_to_get_it(results, monkeypatch):
    run_id = sorted(p.name for p in (results / "runs").iterdir())[0]
    result = _invoke("render", run_id, "--results", str(results))
    assert result.exit_code == 2, result.output
    assert "policy is not committed" in result.output and "train it again with the same id" in result.output
    command = re.search(r"`(dherbench train [^`]*)`", result.output).group(1)

    captured = {}

    def fake_run_one(config, out, force=False, on_epoch=None, stop_after=None):
        captured["config"], captured["out"] = config, out
        return {"run_id": "", "status": "done", "seconds": 0.0, "error": ""}

    import dherbench.experiment.runner as runner
    from dherbench.experiment.config import RunConfig

    monkeypatch.setattr(runner, "run_one", fake_run_one)
    trained = _invoke(*shlex.split(command)[1:])
    assert trained.exit_code == 0, trained.output
    assert RunConfig.from_dict(captured["config"]).run_id == run_id  # the same id
    assert Path(captured["out"]) != results  # trained elsewhere: the committed metrics stay as they are


def test_status_of_a_results_folder_that_does_not_exist_says_so(tmp_path):
    """A mistyped --results must not read as a grid with nothing stored."""
    missing = tmp_path / "no-such-folder"
    result = _invoke("status", "--results", str(missing))
    assert result.exit_code == 0
    assert f"warning: no results folder {missing}: nothing is stored there" in " ".join(result.output.split())
    assert result.output.rstrip().splitlines()[-1].startswith("no runs;")
    assert not missing.exists()  # status only reads

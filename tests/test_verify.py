"""`dherbench verify`: a stored run's first epochs trained again compare equal, an altered one is named, a
truncated retrain keeps the full run's schedule, and a run from another CPU type is said to be one."""

import json
import shutil
from dataclasses import replace
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from dherbench.cli import app
from dherbench.experiment import provenance, store
from dherbench.experiment import verify as checks
from dherbench.experiment.config import RunConfig, canonical
from dherbench.experiment.train import build_run, train

# A DQN run whose epsilon decays over its whole schedule (exploration_fraction 1.0) and which learns from its
# first epoch: cutting its epochs changes every later action, so a retrain on the wrong schedule cannot match.
FULL = RunConfig("dy-snake", "plain", seed=3, epochs=3, episodes_per_epoch=2, test_episodes=1,
                 hyperparameters=(("exploration_fraction", 1.0), ("learning_starts", 30)))
TIMING = set(store.TIMING_COLUMNS)


def _invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args], terminal_width=80)


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    """The fixture run, trained to its end once: the folder as a committed run keeps it (config and metrics)."""
    out = tmp_path_factory.mktemp("trained")
    train(FULL, out=out)
    return store.run_dir(out, FULL.run_id)


@pytest.fixture()
def results(tmp_path, trained) -> Path:
    """A results folder holding a copy of the fixture run's committed files, for a test to alter."""
    folder = store.run_dir(tmp_path / "results", FULL.run_id)
    folder.mkdir(parents=True)
    for name in (store.CONFIG, store.METRICS):
        shutil.copy2(trained / name, folder / name)
    return tmp_path / "results"


def _snapshot(folder: Path) -> dict:
    return {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in sorted(folder.rglob("*")) if p.is_file()}


def _edit_config(results: Path, edit) -> None:
    path = store.run_dir(results, FULL.run_id) / store.CONFIG
    saved = json.loads(path.read_text())
    edit(saved)
    path.write_text(json.dumps(saved))


def _alter_metric(results: Path, column: str, epoch: int, delta: float) -> None:
    path = store.run_dir(results, FULL.run_id) / store.METRICS
    table = pq.read_table(path)
    values = table.column(column).to_pylist()
    values[epoch] += delta
    table = table.set_column(table.column_names.index(column), column, pa.array(values, type=pa.float64()))
    pq.write_table(table, path)


# --- a stored run verifies as identical; an altered one is named ------------------------------------------------


def test_a_stored_run_verifies_as_identical_and_nothing_stored_is_written(results):
    before = _snapshot(results)
    result = _invoke("verify", FULL.run_id[:6], "--epochs", 2, "--results", results)
    assert result.exit_code == 0, result.output
    [row] = [line for line in result.output.splitlines() if line.startswith(FULL.run_id)]
    assert row.split()[-2:] == ["2/3", "identical"], row
    assert "1 of 1 run(s) identical over their first 2 epoch(s)" in result.output
    assert _snapshot(results) == before  # not one file written, changed or added


def test_a_run_altered_in_one_epoch_fails_naming_that_column_and_epoch(results):
    _alter_metric(results, "test_final_distance", 1, 0.5)
    result = _invoke("verify", FULL.run_id, "--results", results)
    assert result.exit_code == 1, result.output
    assert f"{FULL.run_id} test_final_distance: from epoch 1 (stored " in result.output
    assert "max |diff| 0.5" in result.output
    [row] = [line for line in result.output.splitlines() if line.startswith(FULL.run_id + "  ")]  # the table's
    assert row.split()[-1] == "differs"
    assert sum(line.startswith(FULL.run_id + " ") and ": from epoch" in line
               for line in result.output.splitlines()) == 1  # that column only: the others are identical


def test_compare_reports_first_epoch_and_largest_difference_and_ignores_timing():
    stored = [{"epoch": 0, "q_mean": 1.0, "wall_s": 1.0, "task": "a"},
              {"epoch": 1, "q_mean": 2.0, "wall_s": 2.0, "task": "a"},
              {"epoch": 2, "q_mean": float("nan"), "wall_s": 3.0, "task": "a"}]
    new = [{"epoch": 0, "q_mean": 1.0, "wall_s": 9.0, "task": "a", "extra": 1},
           {"epoch": 1, "q_mean": 2.25, "wall_s": 9.0, "task": "b", "extra": 1},
           {"epoch": 2, "q_mean": 3.0, "wall_s": 9.0, "task": "a", "extra": 1}]
    differences, unstored = checks.compare(stored, new)
    by_column = {d.column: d for d in differences}
    assert set(by_column) == {"q_mean", "task"} and unstored == ["extra"]
    q = by_column["q_mean"]
    assert (q.epoch, q.max_abs, q.nan_on_one_side) == (1, .25, True)
    assert by_column["task"].epoch == 1 and by_column["task"].max_abs is None
    assert checks.compare(stored, [dict(r, wall_s=0.0) for r in stored]) == ([], [])  # NaN equals NaN
    assert not checks.same_bits(0.0, -0.0) and not checks.same_bits(1, 1.0)


# --- truncation keeps the full run's schedule -------------------------------------------------------------------


def test_a_truncated_dqn_retrain_keeps_the_full_runs_epsilon_schedule(results, tmp_path):
    target = checks.load(store.run_dir(results, FULL.run_id), provenance.cpu())
    config = checks.request(target)
    assert config.run_id == FULL.run_id and config.epochs == 3
    assert build_run(config).model.planned_total_steps == 3 * 2 * 50  # the full run's, not 2 epochs'
    stored = checks.stored_rows(target, 2)
    assert checks.compare(stored, checks.retrain(target, 2)) == ([], [])
    # what the retrain must not do: cut --epochs, which plans 2 epochs' steps and explores on another schedule
    cut = replace(FULL, epochs=2).resolved()
    assert build_run(cut).model.planned_total_steps == 2 * 2 * 50
    differences, _ = checks.compare(stored, train(cut, out=tmp_path / "cut"))
    assert {d.column for d in differences} - {"run_id"}, "the fixture run no longer depends on its schedule"


def test_every_setting_that_reads_the_planned_length_is_known():
    """A run's effective configuration at two lengths differs in the length and in what is computed from it:
    DQN's planned_total_steps alone (its epsilon schedule). A new one fails here; `train(stop_after=)` keeps it
    at the full run's value with the rest (the run's own configuration)."""
    from dherbench.baselines.methods import ALGOS

    def leaves(tree, path=()):
        if isinstance(tree, dict):
            return {k: v for key, value in tree.items() for k, v in leaves(value, (*path, key)).items()}
        return {".".join(path): tree}

    for algo in ALGOS.values():
        task = "dy-snake" if algo.discrete else "dy-reaching"
        short, long = (leaves(canonical(RunConfig(task, "her", algo=algo.name, epochs=n).resolved().effective()))
                       for n in (3, 7))
        changed = {k for k in short.keys() | long.keys() if short.get(k) != long.get(k)}
        expected = {"schedule.epochs"} | ({"algorithm.arguments.planned_total_steps"} if algo.name == "dqn" else set())
        assert changed == expected, algo.name


def test_train_stop_after_trains_the_first_epochs_of_the_full_run_and_resumes_to_it(tmp_path, trained):
    stored = pq.read_table(trained / store.METRICS).to_pylist()
    first = train(FULL, out=tmp_path, stop_after=1)
    folder = store.run_dir(tmp_path, FULL.run_id)
    assert len(first) == 1 and (folder / store.CHECKPOINT).exists() and not (folder / store.MODEL).exists()
    assert json.loads((folder / store.CONFIG).read_text())["effective"] == \
        json.loads((trained / store.CONFIG).read_text())["effective"]
    rest = train(FULL, out=tmp_path)  # resumed: the full run, bit for bit
    assert checks.compare(stored, rest) == ([], []) and (folder / store.MODEL).exists()


def test_train_stop_after_on_the_command_line_says_the_run_is_resumable(tmp_path):
    args = ["train", "--task", "dy-snake", "--method", "plain", "--epochs", 3, "--episodes-per-epoch", 2,
            "--test-episodes", 1, "--results", tmp_path]
    result = _invoke(*args, "--stop-after", 1)
    assert result.exit_code == 0, result.output
    assert "stopped after epoch 0 as asked" in result.output and "without --stop-after trains the rest" in result.output
    assert "1 partial" in _invoke("status", "--results", tmp_path).output
    bad = _invoke(*args, "--stop-after", 0)
    assert bad.exit_code == 2 and bad.output.startswith("error: --stop-after must be an integer >= 1")


# --- CPU types and package versions -----------------------------------------------------------------------------


def test_a_run_from_another_cpu_type_is_said_to_be_one_and_checked_only_with_any_cpu(results):
    _edit_config(results, lambda saved: saved["provenance"]["cpu"].update(model="Another CPU 9000"))
    result = _invoke("verify", FULL.run_id, "--results", results)
    assert result.exit_code == 2, result.output
    assert "made on Another CPU 9000" in result.stdout and "not expected to match; skipped" in result.stdout
    assert result.stderr.startswith("error: no run made on this machine's CPU type") and "--any-cpu" in result.stderr
    assert len(result.stderr.splitlines()) == 1

    _alter_metric(results, "q_mean", 1, 1.0)
    _edit_config(results, lambda saved: saved["provenance"]["packages"].update(numpy="1.0.0"))
    result = _invoke("verify", FULL.run_id, "--any-cpu", "--results", results)
    assert result.exit_code == 0, result.output  # a difference, reported, not a failure
    assert "checked anyway (--any-cpu)" in result.output and "q_mean: from epoch 1" in result.output
    assert "differs (another CPU type)" in result.output and "reported, not failed" in result.output
    installed = provenance.package_version("numpy")
    assert f"warning: made with other package versions: numpy 1.0.0 (installed {installed})" in result.output


def test_a_run_that_records_no_cpu_type_is_not_expected_to_match():
    here = {"model": "AMD EPYC", "torch_capability": "AVX2"}
    assert "records no CPU type" in checks.cpu_note({"provenance": {}}, here)
    assert "records no CPU type" in checks.cpu_note({}, here)
    assert checks.cpu_note({"provenance": {"cpu": dict(here)}}, here) is None
    assert "(AVX512)" in checks.cpu_note({"provenance": {"cpu": dict(here, torch_capability="AVX512")}}, here)


def test_a_sample_takes_runs_made_on_this_cpu_type_first():
    def target(run_id, note=None):
        return checks.Target(run_id, Path(run_id), {}, 1, cpu_note=note)

    targets = [target("a", "elsewhere"), target("b"), target("c", "elsewhere"), target("d"), target("e")]
    assert {t.run_id for t in checks.sample(targets, 3)} == {"b", "d", "e"}
    assert [t.run_id for t in checks.sample(targets, 4)][3] in {"a", "c"}
    assert checks.sample(targets, 4) == checks.sample(targets, 4)  # the same sample every time


def test_a_grid_sample_verifies_its_stored_runs(results, tmp_path):
    grid = tmp_path / "tiny.toml"
    grid.write_text('tasks = ["dy-snake"]\nmethods = ["plain", "her"]\nseeds = 4\n'
                    '[schedule]\nepochs = 3\nepisodes_per_epoch = 2\ntest_episodes = 1\n'
                    '[hyperparameters]\nexploration_fraction = 1.0\nlearning_starts = 30\n')
    result = _invoke("verify", grid, "--sample", 1, "--epochs", 1, "--results", results)
    assert result.exit_code == 0, result.output
    assert f"{FULL.run_id}  dy-snake  plain" in result.output and "1 of 1 run(s) identical" in result.output


# --- bad input: one line, exit 2, nothing written ---------------------------------------------------------------


def test_bad_input_is_one_line_naming_what_to_do(results, tmp_path):
    (tmp_path / "empty.toml").write_text('tasks = ["dy-snake"]\nmethods = ["dher"]\nseeds = 1\n')
    broken = store.run_dir(results, "0123456789ab")
    broken.mkdir()
    (broken / store.CONFIG).write_text("{not json")
    before = _snapshot(results)
    cases = [
        (("nosuchrun",), "no run 'nosuchrun' under"),
        (("0123456789ab",), "config.json: unreadable"),
        ((tmp_path / "empty.toml",), "has no stored runs under"),
        ((FULL.run_id, "--sample", 1), "--sample picks runs of a grid"),
        ((FULL.run_id, "--epochs", 0), "--epochs must be an integer >= 1"),
        (("fig9.toml",), "fig9.toml"),
    ]
    for args, message in cases:
        result = _invoke("verify", *args, "--results", results)
        assert result.exit_code == 2, (args, result.output)
        assert result.stderr.startswith("error: ") and message in result.stderr, (args, result.stderr)
        assert len(result.stderr.splitlines()) == 1 and "Traceback" not in result.output
    assert _snapshot(results) == before
    assert _invoke("verify", "x", "--results", tmp_path / "nowhere").exit_code == 2
    assert not (tmp_path / "nowhere").exists()


def test_help_says_what_verify_costs_within_80_columns():
    result = _invoke("verify", "--help")
    assert result.exit_code == 0
    assert max(len(line) for line in result.output.splitlines()) <= 80
    text = " ".join(result.output.split())
    assert "about a minute of CPU per Fetch epoch" in text and "nothing stored is written" in text
    for option in ("--epochs", "--sample", "--any-cpu", "--results"):
        assert option in result.output

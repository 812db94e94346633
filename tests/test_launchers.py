"""The Ray and Slurm (submitit) launchers run the same runs as the local pool."""

import pytest
from typer.testing import CliRunner

from dherbench.cli import app
from dherbench.experiment.grid import expand, load_grid
from dherbench.experiment.launchers import launch
from dherbench.experiment.runner import run_state


def test_ray_launcher_runs_a_smoke_grid_on_a_local_two_cpu_cluster(tmp_path):
    pytest.importorskip("ray")
    runner = CliRunner()
    result = runner.invoke(app, ["run", "herplus", "--smoke", "--launcher", "ray", "--jobs", "2",
                                 "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    runs, _ = expand(load_grid("herplus"), smoke=True)
    assert all(run_state(r, tmp_path).state == "done" for r in runs)
    again = launch(runs, tmp_path, jobs=2, launcher="ray")
    assert {r["status"] for r in again} == {"skipped"}


def test_slurm_launcher_through_submitit_local_executor(tmp_path):
    pytest.importorskip("submitit")
    runs, _ = expand(load_grid("herplus"), smoke=True)
    results = launch(runs[:2], tmp_path, jobs=2, launcher="slurm", slurm_cluster="local")
    assert sorted(r["status"] for r in results) == ["done", "done"]
    assert all(run_state(r, tmp_path).state == "done" for r in runs[:2])

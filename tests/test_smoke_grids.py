"""CI's smoke run of the paper's grids: every method and task, end to end, through the CLI."""

import pytest
from typer.testing import CliRunner

from dherbench.cli import app
from dherbench.experiment.grid import expand, load_grid
from dherbench.experiment.runner import run_state


@pytest.mark.parametrize("grid", ["fig3", "snake", "herplus"])
def test_grid_smoke_runs_then_is_all_done(grid, tmp_path):
    runner = CliRunner()
    result = runner.invoke(app, ["run", grid, "--smoke", "--jobs", "2", "--results", str(tmp_path)])
    assert result.exit_code == 0, result.output
    runs, _ = expand(load_grid(grid), smoke=True)
    assert all(run_state(r, tmp_path).state == "done" for r in runs)
    again = runner.invoke(app, ["run", grid, "--smoke", "--results", str(tmp_path)])
    assert again.exit_code == 0 and f"{len(runs)} done" in again.output and "0 to run" in again.output

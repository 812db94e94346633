"""The velocity sweep: its grid (the shipped one, options narrowing it), its own figure and its numbers."""

import numpy as np
import pytest
from stored_runs import EPOCHS, has_colour, variance, write_run
from typer.testing import CliRunner

from dherbench.analysis import FIGURES, METHOD_COLORS, load, make_figures, stats
from dherbench.analysis.sweep_figure import scores, sweep_data, sweep_figure_spec, sweep_table
from dherbench.cli import app
from dherbench.experiment.grid import expand, load_grid, sweep_grid


def test_the_default_sweep_is_the_velocity_grid_and_options_narrow_it():
    sweep, shipped = sweep_grid("velocity"), load_grid("velocity")
    assert {r.run_id for r in expand(sweep, seeds=3)[0]} == {r.run_id for r in expand(shipped, seeds=3)[0]}
    assert [v.name for v in sweep.variants] == ["published"] and sweep.seeds == shipped.seeds == 5
    assert sweep_figure_spec(sweep).id == "velocity"  # `dherbench sweep velocity` draws `dherbench plot velocity`
    narrowed = sweep_grid("velocity", values="0.005,0.011", methods="her,dher", seeds=2)
    assert narrowed.velocities == (0.005, 0.011) and narrowed.methods == ("her", "dher") and narrowed.seeds == 2
    assert [v.methods for v in narrowed.variants] == [("her",)]  # the variant keeps the methods still swept
    assert sweep_grid("velocity", methods="dher,herplus").variants == ()
    spec = sweep_figure_spec(narrowed)
    assert spec.id == "sweep-velocity" and spec.velocities == (0.005, 0.011) and spec.methods == ("her", "dher")


def test_the_sweep_figure_draws_each_cell_against_speed_with_the_report_s_scores(tmp_path):
    # DHER falls with speed, DDPG+HER live learns only slowly, as published never; HER+ has no run at all
    levels = {0.001: 1.0, 0.011: 0.8, 0.016: 0.4}
    for velocity, level in levels.items():
        for seed in range(3):
            write_run(tmp_path, "dy-reaching", "dher", seed, np.full(EPOCHS, level - 0.05 * seed), velocity=velocity)
            write_run(tmp_path, "dy-reaching", "her", seed, np.linspace(0.0, level, EPOCHS), velocity=velocity)
            write_run(tmp_path, "dy-reaching", "her", seed, np.zeros(EPOCHS), velocity=velocity,
                      hyperparameters={"goal_view": "initial"})
    data = sweep_data(load(tmp_path), FIGURES["velocity"])
    assert list(data.points) == [0.001, 0.011, 0.016] and data.partial
    dher = [scores(data.points[v].cell("dher"), "final") for v in levels]
    assert [float(np.mean(s)) for s in dher] == pytest.approx([0.95, 0.75, 0.35])
    mean, low, high = stats.seed_interval(dher[2])
    assert low <= mean <= high and mean == pytest.approx(0.35)
    her_auc = scores(data.points[0.001].cell("her"), "auc")
    assert her_auc == pytest.approx([0.5] * 3)  # a straight line from 0 to 1: half the area
    assert stats.seed_interval(scores(data.points[0.001].cell("herplus"), "final")) is None
    table = "\n".join(sweep_table(data))
    assert "| DHER | 0.016 | 3 / 5 | 0.35 [" in table and "| HER+ | 0.001 | 0 / 5 | - | - |" in table
    assert "| DDPG+HER (as published, goal at reset) | 0.011 | 3 / 5 | 0.00 [0.00, 0.00] | 0.00 [0.00, 0.00] |" in table
    [drawn] = make_figures(tmp_path, ["velocity"])
    assert drawn.path.name == "figvelocity.png" and drawn.partial and not drawn.empty
    assert any(line.startswith("v=0.001: HER+: 5 of 5 seeds missing") for line in drawn.missing)
    assert variance(drawn.path) > 10
    assert has_colour(drawn.path, METHOD_COLORS["dher"]) and has_colour(drawn.path, METHOD_COLORS["her"])


def test_dherbench_sweep_runs_the_cells_then_draws_the_sweep_s_figure(tmp_path):
    result = CliRunner().invoke(app, ["sweep", "velocity", "--smoke", "--methods", "dher", "--values", "0.011",
                                      "--jobs", "1", "--results", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "1 of 1 runs finished" in result.output
    # every cell the smoke sweep asks for is there: "smoke", not "partial"
    assert (tmp_path / "figures" / "figsweep-velocity.png").exists()
    assert "figsweep-velocity.png (smoke)" in result.output
    dry = CliRunner().invoke(app, ["sweep", "velocity", "--dry-run", "--seeds", "3", "--results", str(tmp_path / "x")])
    assert dry.exit_code == 0 and "sweep-velocity: 54 runs" in dry.output  # 6 cells x 3 speeds x 3 seeds
    assert not (tmp_path / "x" / "figures").exists()  # a plan draws nothing
    # --smoke means 1 seed unless --seeds says otherwise, as for `run`
    smoke = CliRunner().invoke(app, ["sweep", "velocity", "--smoke", "--dry-run", "--seeds", "2", "--methods", "dher",
                                     "--results", str(tmp_path / "y")])
    assert smoke.exit_code == 0 and "sweep-velocity (smoke): 6 runs" in smoke.output, smoke.output  # 3 speeds x 2

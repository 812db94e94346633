"""Figure 3b read as a speed: the arc grid's figure and the report's speed-unit section, on synthetic runs."""

import pytest
from stored_runs import rising, write_run

from dherbench.analysis import load, make_figures, write_report
from dherbench.analysis.figure_data import figure_data
from dherbench.analysis.figures import FIGURES
from dherbench.analysis.why import speed_unit

ARC = {"speed_unit": "arc"}
PUBLISHED = {"goal_view": "initial"}


def _write_3b(root, unit_kwargs, levels, seeds=3):
    """Dy-Circling runs of DDPG, DDPG+HER (live and as published) and DHER at v = 0.011 in one speed unit."""
    for seed in range(seeds):
        for (method, hyper), top in levels.items():
            write_run(root, "dy-circling", method, seed, rising(top, 2, seed + 10 * len(hyper)), velocity=0.011,
                      hyperparameters=hyper, env_kwargs=unit_kwargs)


def _levels(plain, her, plain_published, her_published, dher):
    return {("plain", ()): plain, ("her", ()): her, ("plain", tuple(PUBLISHED.items())): plain_published,
            ("her", tuple(PUBLISHED.items())): her_published, ("dher", ()): dher}


def _figures(root):
    frame = load(root)
    return frame, {fid: figure_data(frame, spec) for fid, spec in FIGURES.items() if spec.kind == "curves"}


@pytest.fixture(scope="module")
def both_units(tmp_path_factory):
    """Angle unit: everything reaches the goal. Arc unit: the baselines fail as published, DHER learns."""
    root = tmp_path_factory.mktemp("results")
    _write_3b(root, {}, _levels(1.0, 1.0, 0.9, 1.0, 1.0))
    _write_3b(root, ARC, _levels(0.9, 0.9, 0.05, 0.04, 0.95))
    return root


def test_the_arc_figure_reads_the_arc_runs_and_figure_3b_keeps_the_angle_runs(both_units):
    frame, figures = _figures(both_units)
    arc, angle = figures["3b-arc"], figures["3b"]
    assert [(m.method, m.variant) for m in arc.methods] == [
        ("plain", None), ("plain", "published"), ("her", None), ("her", "published"), ("dher", None)]
    assert all(sum(m.complete) == 3 for m in arc.methods)
    arc_runs = arc.selection.frame.drop_duplicates("run_id").iterrows()
    assert all(run["config"]["env_kwargs"] == ARC for _, run in arc_runs)
    assert all(not run["config"]["env_kwargs"] for _, run in angle.selection.frame.drop_duplicates("run_id").iterrows())
    assert any("speed_unit" in note for note in angle.notes)  # the arc runs are named as left out of 3b
    drawn = {d.id: d for d in make_figures(both_units, ["3b-arc", "goalview-arc"])}
    assert drawn["3b-arc"].path.is_file() and drawn["goalview-arc"].path.is_file()


def test_the_section_finds_the_arc_unit_when_only_it_shows_the_paper_s_3b(both_units):
    frame, figures = _figures(both_units)
    text = "\n".join(speed_unit.section(frame, figures).markdown())
    assert "| arc unit, as published (v metres of arc per step, 11 mm) | **supported** |" in text
    assert "| arc unit, live goal (v metres of arc per step, 11 mm) | **contradicted** |" in text
    assert "| angle unit, live goal (v radians per step, 1.1 mm) | **contradicted** |" in text
    assert "**The arc unit.** Only with the goal at 11 mm per step (as published)" in text
    # claims 1, 2 and 4 in the arc reading, both goal views
    assert "| 1. Fig. 3: DHER outperforms all baselines" in text
    row = next(line for line in text.splitlines() if line.startswith("| 1. "))
    assert row.endswith("| **supported** (3 seeds) |")  # as published: DHER beats both baselines
    assert text.count("| AUC DHER: 3b-arc > 3c |") == 1  # one test, though both goal views read it


def test_the_section_says_neither_and_not_decided(tmp_path):
    _write_3b(tmp_path, {}, _levels(1.0, 1.0, 1.0, 1.0, 1.0))
    _write_3b(tmp_path, ARC, _levels(0.95, 0.95, 0.95, 0.95, 0.95))
    frame, figures = _figures(tmp_path)
    assert speed_unit.section(frame, figures).headline == "Neither."
    verdicts = {("angle", "live goal"): "supported", ("arc", "live goal"): "supported"}
    assert speed_unit.unit_finding(verdicts, []).startswith("**Either.**")
    empty_frame, empty = _figures(tmp_path / "none")
    text = "\n".join(speed_unit.section(empty_frame, empty).markdown())
    assert "**Not decided yet**" in text and "`dherbench run arc --dry-run`" in text



def test_one_contradicted_test_decides_a_reading_before_its_other_cells_have_runs(tmp_path):
    """Two seeds of DDPG live reaching the goal already contradict the paper's 3b in that reading."""
    _write_3b(tmp_path, {}, _levels(1.0, 1.0, 0.9, 1.0, 1.0))
    for seed in range(2):
        write_run(tmp_path, "dy-circling", "plain", seed, rising(0.95, 2, seed), velocity=0.011, env_kwargs=ARC)
    frame, figures = _figures(tmp_path)
    section = speed_unit.section(frame, figures)
    text = "\n".join(section.markdown())
    assert "| arc unit, live goal (v metres of arc per step, 11 mm) | **contradicted** |" in text
    assert "| arc unit, as published (v metres of arc per step, 11 mm) | **no data** |" in text
    assert section.headline == "Not decided yet"
    assert "So far, per reading: angle unit, live goal: contradicted." in section.finding
    assert "arc unit, live goal: contradicted. arc unit, as published: no data." in section.finding


def test_the_report_carries_the_speed_unit_section(both_units):
    report = write_report(both_units).path.read_text()
    assert "## Why Figure 3b may have moved its goal faster: the speed unit" in report
    assert "## Figure 3b read as a speed: Dy-Circling, 0.011 m of arc per step" in report
    assert report.index("## Why the paper's Figure 3 looks as it does") < report.index("the speed unit") < \
        report.index("## Why Dy-Snake's DQN fails")

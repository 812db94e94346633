"""Do the baselines catch up? The long grid's figure, its run order and the report's section, on synthetic runs."""

import numpy as np
import pytest
from stored_runs import rising, write_run

from dherbench.analysis import load, make_figures
from dherbench.analysis.figure_data import figure_data
from dherbench.analysis.figures import FIGURES
from dherbench.analysis.why import catch_up
from dherbench.experiment.grid import expand, load_grid

LONG = 150


def _curves(seed):
    """DHER levels off at 0.8 by epoch 20; DDPG+HER climbs past it to 0.95 by epoch 120; DDPG stays near 0."""
    rng = np.random.default_rng(seed)
    x = np.arange(1, LONG + 1)
    her = np.clip(np.minimum(x / 120, 1) * 0.95 + rng.normal(0, 0.01, LONG), 0, 1)
    return {"dher": rising(0.8, 4, seed, n=LONG, noise=0.01), "her": her, "plain": np.full(LONG, 0.05)}


@pytest.fixture(scope="module")
def long_runs(tmp_path_factory):
    """3 seeds of each long cell, and Figure 3c's 50-epoch runs: the same first 50 epochs, except DDPG+HER seed 2."""
    root = tmp_path_factory.mktemp("results")
    for seed in range(3):
        for method, curve in _curves(seed).items():
            write_run(root, "dy-pushing", method, seed, curve, velocity=0.011, epochs=LONG)
            short = curve[:50].copy()
            if method == "her" and seed == 2:
                short[7] += 0.05
            write_run(root, "dy-pushing", method, seed, short, velocity=0.011, epochs=50)
    return root


def _figures(root):
    frame = load(root)
    return frame, {fid: figure_data(frame, FIGURES[fid]) for fid in ("long", "3c")}


def test_the_long_figure_reads_the_150_epoch_runs_and_figure_3c_keeps_the_50_epoch_ones(long_runs):
    _, figures = _figures(long_runs)
    assert all(m.matrix.shape == (3, LONG) and all(m.complete) for m in figures["long"].methods)
    assert all(m.matrix.shape[1] == 50 and len(m.run_ids) == 3 for m in figures["3c"].methods if m.run_ids)
    assert any("150 epochs" in note for note in figures["3c"].selection.ignored)
    assert make_figures(long_runs, ["long"])[0].path.is_file()


def test_the_section_says_which_baseline_catches_up_by_the_claims_rule(long_runs):
    frame, figures = _figures(long_runs)
    section = catch_up.section(frame, figures)
    text = "\n".join(section.markdown())
    assert section.headline == "Yes, some."
    assert "DDPG+HER: they catch up" in section.finding and "DDPG: they do not, at this budget" in section.finding
    row = next(line for line in text.splitlines() if line.startswith("| DDPG+HER | 0.") or
               line.startswith("| DDPG+HER | -0."))
    assert "they catch up" in row
    # DHER's success at epoch 50 is about 0.8; DDPG+HER's trailing mean reaches it near epoch 103, DDPG never
    reach = next(line for line in text.splitlines() if line.startswith("First epoch"))
    assert "DDPG: not within 150" in reach and "DHER: epoch" in reach
    her_epoch = int(reach.split("DDPG+HER: epoch ")[1].split(";")[0].rstrip("."))
    assert 95 <= her_epoch <= 112
    assert "DDPG+HER seed 2: different" in text and "DDPG+HER seed 0: identical" in text
    assert "DHER seed 1: identical" in text


def test_the_answer_follows_the_rule_at_150_epochs_then_the_gains():
    assert catch_up.catch_up_answer("supported", "supported") == catch_up.DO_NOT
    assert catch_up.catch_up_answer("contradicted", "inconclusive") == catch_up.CATCH_UP
    assert catch_up.catch_up_answer("inconclusive", "supported") == catch_up.CLOSE_PART
    assert catch_up.catch_up_answer("inconclusive", "contradicted").startswith("not decided")
    assert catch_up._decide(0.0, 0.0) == "contradicted"  # a tie at a bound is not "DHER ahead"


def test_without_runs_the_section_says_what_is_missing(tmp_path):
    frame, figures = _figures(tmp_path)
    section = catch_up.section(frame, figures)
    assert section.headline == "Not decided yet."
    assert "dherbench run long --dry-run" in section.finding


def test_the_long_grid_runs_ddpg_after_every_seed_of_the_other_two():
    runs, _ = expand(load_grid("long"), resolve=False)
    assert [(r.method, r.seed) for r in runs] == [("her", 0), ("dher", 0), ("her", 1), ("dher", 1), ("her", 2),
                                                  ("dher", 2), ("plain", 0), ("plain", 1), ("plain", 2)]
    assert {r.epochs for r in runs} == {150} and {r.task for r in runs} == {"dy-pushing"}


def test_run_last_must_name_methods_of_the_grid(tmp_path):
    path = tmp_path / "g.toml"
    path.write_text('tasks = ["dy-reaching"]\nmethods = ["her", "dher"]\nrun_last = ["plain"]\n')
    message = "'run_last' names plain, which 'methods' does not list; choose from her, dher"
    with pytest.raises(ValueError, match=message):
        load_grid(path)

"""The report's "Where the paper's text and its code disagree" section, on synthetic stored runs with known answers."""

import numpy as np
import pyarrow.parquet as pq
import pytest
from stored_runs import rising, write_run

from dherbench.analysis import load, stats
from dherbench.analysis.figure_data import figure_data
from dherbench.analysis.figures import FIGURES
from dherbench.analysis.why import SECTIONS, paper_vs_code
from dherbench.experiment import store

COMPANION = {"replay.search": "companion"}
CURRENT = {"next_goal": "current"}
OFF = {"freeze": "off"}


def patch(root, run_id, **columns):
    """Set stored metrics columns of a run (a callable gets the epoch)."""
    path = store.run_dir(root, run_id) / store.METRICS
    rows = pq.read_table(path).to_pylist()
    for row in rows:
        row.update({k: (v(row["epoch"]) if callable(v) else v) for k, v in columns.items()})
    store.write_metrics(path, rows)


def _section(root):
    frame = load(root)
    figures = {fid: figure_data(frame, FIGURES[fid]) for fid in ("3a", "3c")}
    section = paper_vs_code.section(frame, figures)
    return section, "\n".join(section.markdown())


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    """Search: the companion's search takes DHER's final success from 0.7 to 0.3 (far outside the exact search's
    interval), where DHER no longer leads DDPG+HER. Critic's target: g_t changes nothing. Freeze pilot: on
    Dy-Pushing nothing learns in 10 epochs with goals that never stop, where Figure 3c's first 10 epochs rise;
    on Dy-Reaching nothing learns in 10 epochs either way (no signal)."""
    root = tmp_path_factory.mktemp("results")
    for seed in range(3):
        write_run(root, "dy-pushing", "her", seed, rising(0.3, 10, seed, noise=0.01), velocity=0.011)
        write_run(root, "dy-pushing", "her", seed, rising(0.3, 10, seed + 50, noise=0.01), velocity=0.011,
                  hyperparameters=CURRENT)
        exact = write_run(root, "dy-pushing", "dher", seed, rising(0.7, 10, seed, noise=0.01), velocity=0.011)
        patch(root, exact, dher_matches=lambda e: 1000 * (e + 1), dher_matches_found=lambda e: 2000 * (e + 1))
        companion = write_run(root, "dy-pushing", "dher", seed, rising(0.3, 10, seed + 9, noise=0.01), velocity=0.011,
                              hyperparameters=COMPANION)
        patch(root, companion, dher_matches=7, dher_matches_found=lambda e: 30 * (e + 1))
        write_run(root, "dy-pushing", "dher", seed, rising(0.7, 10, seed + 70, noise=0.01), velocity=0.011,
                  hyperparameters=CURRENT)
        for method in ("her", "dher"):
            write_run(root, "dy-reaching", method, seed, np.zeros(50), velocity=0.011)
            write_run(root, "dy-reaching", method, seed, np.zeros(10), velocity=0.011, epochs=10, env_kwargs=OFF)
            pilot = write_run(root, "dy-pushing", method, seed, np.zeros(10), velocity=0.011, epochs=10, env_kwargs=OFF)
            patch(root, pilot, test_final_distance=0.3)
    return root


def test_the_section_reads_each_setting_by_the_claims_rule(measured):
    section, text = _section(measured)
    assert section.title == "Where the paper's text and its code disagree"
    assert section.headline == "The companion's search: yes; the critic's target g_t: no; goals that never stop: yes."
    assert "| `replay.search` | every failed pair within eps | one match per 1 cm cell, last writer | `exact` | yes |" \
        in text
    # the search: companion - exact beyond 0.1, DHER's lead over DDPG+HER gone, outside the exact interval
    assert "| DHER: companion - default, final success | -0.40 [" in text
    assert "**beyond ±0.1** |" in text.split("| DHER: companion - default, final success |")[1].splitlines()[0]
    assert "DHER with the exact search leads DDPG+HER (final success), with the companion's it" in text
    assert "depends on which search DHER runs" in text and "outside the exact search's 95% interval" in text
    # the stored match counts per epoch, both searches
    assert "| epoch | exact: held | exact: found | companion: held | companion: found |" in text
    assert "| 50 | 50,000 | 100,000 | 7 | 1,500 |" in text
    # the critic's target: nothing moves by 0.1, the gap included
    assert "Reading s_{t+1} with g_t moves DDPG+HER's final success by less than 0.1" in text
    assert "| DHER - DDPG+HER: current - default, final success |" in text
    # the freeze pilot: Dy-Pushing moves, Dy-Reaching has no signal; the default cells are Figure 3's first 10 epochs
    at_ten = stats.mean([rising(0.7, 10, seed, noise=0.01)[9] for seed in range(3)])  # final: the 10th epoch
    assert f"| dy-pushing | DHER | recheck | 3 | {at_ten.format()} |" in text and at_ten.value > 0.4
    assert ("| dy-pushing | DHER | off | 3 | 0.00 [0.00, 0.00] | 0.00 [0.00, 0.00] | 0.30 [0.30, 0.30] "
            "| 0.00 [0.00, 0.00] |") in text
    assert "| dy-pushing: DHER: off - recheck, any-step success | -0.4" in text
    assert "Dy-Reaching: no signal yet" in text and "is worth running: the pilot moves Dy-Pushing at 10 epochs" in text
    assert "Dy-Reaching's goal covers 0.55 m along +x in its 50 steps" in text
    assert "Runs missing" not in text  # every expected seed is stored
    # both sources quoted for each setting
    for quote in ("Search another E_j", "`store_episode`", "s_{t+1}||g_{t+1}", "`sample_batch`",
                  "change at every timestep", "No matter what actions are taken", "`_step_callback`"):
        assert quote in text


def test_without_runs_the_section_says_so_and_names_the_commands(tmp_path):
    section, text = _section(tmp_path)
    assert section.headline == "No runs yet."
    for grid in ("search", "nextgoal", "freeze"):
        assert f"`dherbench run {grid}`" in text
    assert "| `freeze` | goals change at every step | a caught goal waits | `recheck` | no runs yet |" in text
    assert paper_vs_code.section in SECTIONS


def test_with_only_the_defaults_stored_the_missing_runs_are_named(tmp_path):
    for seed in range(3):
        write_run(tmp_path, "dy-pushing", "dher", seed, rising(0.7, 10, seed), velocity=0.011)
        write_run(tmp_path, "dy-pushing", "her", seed, rising(0.3, 10, seed), velocity=0.011)
    section, text = _section(tmp_path)
    assert section.headline == "No runs yet."
    assert "Runs missing (DHER (companion search): 3 of 3 seeds missing): `dherbench run search` trains them" in text
    assert "| DHER (exact search) | 3 / 3 |" in text  # Figure 3c's runs are the search grid's own cells


@pytest.mark.parametrize("low, high, kind", [
    (-0.05, 0.05, paper_vs_code.WITHIN), (0.12, 0.3, paper_vs_code.MORE), (0.02, 0.2, paper_vs_code.MOVED),
    (-0.2, 0.2, paper_vs_code.APART), (-0.3, -0.1, paper_vs_code.MORE), (np.nan, np.nan, paper_vs_code.NO_DATA)])
def test_movement_follows_the_claims_rule(low, high, kind):
    from dherbench.analysis.stats import Estimate

    assert paper_vs_code.movement(Estimate((low + high) / 2, low, high, (3, 3))) == kind

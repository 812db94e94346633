"""Figures, report and policy videos from synthetic stored runs (nothing is trained beyond 50 DQN steps)."""

import json
import os

import imageio.v3 as iio
import numpy as np
import pytest
from stored_runs import EPOCHS, has_colour, rising, variance, write_run
from typer.testing import CliRunner

from dherbench.analysis import FIGURES, load, make_figures, render_run, stats, write_report
from dherbench.analysis.figure_data import figure_data
from dherbench.analysis.plotting import METHOD_COLORS
from dherbench.analysis.report import evaluate_claims
from dherbench.cli import app
from dherbench.experiment import store
from dherbench.experiment.config import RunConfig
from dherbench.experiment.train import stored_config


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """Figures 3a-3c and 5 with 5 seeds each and known answers; figures 4, 6, 7 have no runs.

    Claim 1 (DHER beats every baseline on 3a-3c): supported. Claim 2 (DDPG > DDPG+HER): the two overlap,
    inconclusive. Claim 3 (dense rewards < 0.5): supported. Claim 4 (DHER faster on 3a, 3b than 3c): supported.
    Claim 5: no data (figure 4). Claim 6: DHER at 0.016 is made *better* than at 0.011: contradicted.
    Figure 7 (Dy-Snake, 3 seeds, 200 epochs of 20 episodes): HER+ and DHER learn fast, DQN slowly (claim 8's early
    tests supported), DHER and HER+ overlap (its last test, and so the claim, inconclusive); Figure 6 reads the same
    DQN and DHER runs (claim 7 contradicted: DHER far above DQN at 800 episodes).
    """
    root = tmp_path_factory.mktemp("results")
    levels = {"plain": 0.12, "her": 0.12, "dense": 0.05, "dense2": 0.06}
    for task in ("dy-reaching", "dy-circling", "dy-pushing"):
        for seed in range(5):
            speed = 1.5 if task != "dy-pushing" else 6.0
            top = 0.8 if task != "dy-pushing" else 0.7
            write_run(root, task, "dher", seed, rising(top, speed, seed), velocity=0.011)
            for k, (method, level) in enumerate(levels.items()):
                # DDPG+HER's runs are DDPG's in reverse seed order: the same scores, so claim 2's CI straddles 0
                noise_seed = 4 - seed if method == "her" else 100 * k + seed
                write_run(root, task, method, seed, rising(level, 2.0, noise_seed, noise=0.05), velocity=0.011)
    for seed in range(5):
        write_run(root, "dy-reaching", "dher", seed, rising(1.0, 1.0, seed, noise=0.0), velocity=0.016)
        write_run(root, "dy-reaching", "plain", seed, np.zeros(EPOCHS), velocity=0.016)
        write_run(root, "dy-reaching", "her", seed, np.zeros(EPOCHS), velocity=0.016)
    for seed in range(3):
        # DHER's runs are HER+'s in reverse seed order: the same scores, so "DHER > HER+" straddles 0
        for method, speed, noise_seed in (("plain", 120.0, seed), ("herplus", 20.0, 10 + seed),
                                          ("dher", 20.0, 12 - seed)):
            write_run(root, "dy-snake", method, seed, rising(1.0, speed, noise_seed, n=200, noise=0.04),
                      epochs=200, episodes_per_epoch=20, test_episodes=10)
    return root


# --- loading --------------------------------------------------------------------------------------------------


def test_load_joins_config_and_skips_unreadable_files_without_touching_them(tmp_path):
    good = write_run(tmp_path, "dy-reaching", "dher", 0, [0.1, 0.5, 0.9], epochs=3)
    partial = write_run(tmp_path, "dy-reaching", "her", 0, [0.0, 0.1], epochs=3)
    bad = tmp_path / "runs" / "deadbeef0000"
    bad.mkdir()
    (bad / store.CONFIG).write_text("{}")
    (bad / store.METRICS).write_bytes(b"PAR1 truncated")
    (tmp_path / "runs" / "notstarted00").mkdir()
    (tmp_path / "runs" / "notstarted00" / store.CONFIG).write_text("{}")
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}

    frame = load(tmp_path)

    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before
    assert set(frame["run_id"]) == {good, partial} and len(frame) == 5
    runs = frame.drop_duplicates("run_id").set_index("run_id")
    assert runs.loc[good, "complete"] and not runs.loc[partial, "complete"]
    assert runs.loc[good, "epochs_planned"] == 3 and runs.loc[good, "episodes_per_epoch"] == 100
    assert len(frame.attrs["skipped"]) == 1 and "deadbeef0000" in frame.attrs["skipped"][0]
    assert load(tmp_path / "nothing-here").empty


# --- statistics -----------------------------------------------------------------------------------------------


def test_statistics_on_known_samples():
    assert stats.mean([0.2, 0.2, 0.2]).format() == "0.20 [0.20, 0.20]"
    one = stats.mean([0.7])
    assert one.value == 0.7 and not one.has_ci
    wide = stats.mean([0.0, 1.0, 0.0, 1.0])
    assert wide.low < 0.5 < wide.high
    diff = stats.pooled_difference([([0.9, 1.0, 0.95], [0.0, 0.1, 0.05]), ([0.8, 0.9], [0.1, 0.2])])
    assert diff.value == pytest.approx(np.mean([0.95 - 0.05, 0.85 - 0.15])) and diff.low > 0.5
    assert stats.probability_of_improvement([([1.0, 0.9], [0.1, 0.2, 0.0])]).value == 1.0
    assert stats.probability_of_improvement([([0.5, 0.5], [0.5, 0.5])]).value == 0.5
    assert stats.iqm([0.0, 0.5, 0.5, 0.5, 1.0]).value == pytest.approx(0.5)
    assert stats.final_score(np.arange(20) / 19, 0.1) == pytest.approx((18 / 19 + 1) / 2)
    assert stats.normalised_auc([1, 2, 3], [1, 1, 1]) == 1.0 and stats.normalised_auc([1, 3], [0, 1]) == 0.5
    mean, low, high, count = stats.mean_band(np.array([[0.0, 0.2, 1.0], [0.2, 0.4, np.nan]]))
    assert list(count) == [2, 2, 1] and mean[2] == 1.0 and np.isnan(low[2]) and low[0] <= mean[0] <= high[0]


def test_a_figure_s_interval_is_a_bootstrap_ci_from_3_seeds_and_the_seeds_range_below():
    three = stats.mean([0.2, 0.6, 0.7])
    assert stats.seed_interval([0.2, 0.6, 0.7]) == (three.value, three.low, three.high)
    assert stats.seed_interval([0.2, 0.6]) == pytest.approx((0.4, 0.2, 0.6))
    assert stats.seed_interval([0.4]) == (0.4, 0.4, 0.4) and stats.seed_interval([]) is None
    mean, low, high, count = stats.seed_intervals(np.array([[0.0, 0.2, 1.0], [0.2, 0.4, np.nan]]))
    assert list(count) == [2, 2, 1] and list(low) == [0.0, 0.2, 1.0] and list(high) == [0.2, 0.4, 1.0]
    assert [stats.band_label(n) for n in (1, 2, 3)] == ["no band", "band: range of the 2 seeds",
                                                         "band: 95% bootstrap CI"]


# --- verdicts, report -----------------------------------------------------------------------------------------


def test_verdicts_match_the_known_answers(synthetic):
    frame = load(synthetic)
    figures = {fid: figure_data(frame, spec) for fid, spec in FIGURES.items() if spec.kind == "curves"}
    verdicts = {c.claim.number: c for c in evaluate_claims(figures)}
    assert verdicts[1].verdict == "supported"  # clear win
    assert verdicts[2].verdict == "inconclusive" and not verdicts[2].tests[0].missing  # overlap
    assert verdicts[3].verdict == "supported"
    assert verdicts[4].verdict == "supported"
    assert verdicts[5].headline.startswith("inconclusive (no data: fewer than 2 complete seeds in fig 4 (DHER)")
    assert verdicts[6].verdict == "contradicted"  # clear loss: DHER at 0.016 beats DHER at 0.011
    by_label = {t.test.label: t.verdict for t in verdicts[6].tests}
    assert by_label["fig 5: DDPG AUC < 0.05"] == "supported"
    # figure 6 reads figure 7's DQN and DHER runs (the two grids share their schedule): DHER far above DQN at 800
    # episodes decides claim 7 while its other cells have no runs
    by_label = {t.test.label: t for t in verdicts[7].tests}
    assert by_label["success over 700-900 episodes: DHER - DQN within 0.1"].verdict == "contradicted"
    assert verdicts[7].verdict == "contradicted" and by_label["AUC: DHER > DQN+HER"].verdict == "no data"
    assert [t.verdict for t in verdicts[8].tests] == ["supported", "supported", "inconclusive"]
    assert verdicts[8].headline == "inconclusive"
    assert verdicts[9].headline.startswith("inconclusive (no data: fewer than 2 complete seeds in fig 4 (DHER")
    assert verdicts[12].headline.startswith("inconclusive (no data: fewer than 2 complete seeds in fig long (DHER")


def test_report_lists_scores_claims_versions_and_links(synthetic):
    result = write_report(synthetic)
    text = result.path.read_text()
    assert result.path == synthetic / "REPORT.md"
    for fid in FIGURES:
        assert f"](figures/fig{fid}.png)" in text and (synthetic / "figures" / f"fig{fid}.png").exists()
    for package in ("dherbench", "torch", "stable-baselines3", "gymnasium", "gymnasium-robotics", "mujoco", "numpy"):
        assert f"| {package} |" in text
    assert "commit `" in text and "Verdict rule" in text and "last 10% of its epochs" in text
    # every claim reads two ways: claims 1 to 6 as published, claims 7 and 8 with the squared TD loss; the synthetic
    # runs have no baseline as published and no squared-loss cell
    # claims 1 to 6 and 9 to 11 read three ways (like for like, as published, mixed), 7 and 8 two (the squared
    # TD loss), 12 one (the long grid's runs are live only)
    from dherbench.analysis.claims import CLAIMS

    single = sum(not c.alternatives for c in CLAIMS)
    assert text.count("**Verdict: ") == single >= 1 and "**Like for like: contradicted.**" in text
    assert text.count("**Like for like: ") == len(CLAIMS) - single and text.count("**As published: ") >= 9
    assert text.count("**Mixed: ") >= 9 and text.count("**Squared TD loss: ") == 2
    assert "| claim | like for like | as published | mixed | squared TD loss |" in text
    assert "| 12. Figure 3: \"The two baselines are not able to catch up even after we train them for thousands of " \
           "iterations.\" | **inconclusive (no data: fewer than 2 complete seeds in fig long (DHER" in text
    assert "## Why Dy-Snake's DQN fails" in text and "**No data yet.**" in text
    from dherbench.analysis.markdown import table_cell

    assert table_cell("|DHER - DQN| < 0.1") == "\\|DHER - DQN\\| < 0.1"  # a "|" would end a table cell
    # the goal-view section's two findings and the speed-unit one wait for runs the synthetic results lack
    assert "## Why the paper's Figure 3 looks as it does" in text and text.count("**Not decided yet**") == 3
    assert "## Why Figure 3b may have moved its goal faster: the speed unit" in text
    assert "| 3a-3c pooled: DDPG (dense-2) live > DDPG (dense-2) as published |" in text
    assert "| DHER | 5 / 5 |" in text  # a figure table row: seeds complete / expected
    assert "Figure 4: Dy-Reaching, low velocity v = 0.001 (no data)" in text
    # the velocity sweep's figure and its numbers: each cell at each speed (the synthetic DHER at 0.011 and 0.016)
    assert "## Velocity sweep: Dy-Reaching, final success and AUC against the goal's speed (partial)" in text
    assert "| DHER | 0.016 | 5 / 5 |" in text
    assert "| DDPG+HER (as published, goal at reset) | 0.001 | 0 / 5 | - | - |" in text


# --- figures --------------------------------------------------------------------------------------------------


def test_every_figure_names_its_kind():
    from dherbench.analysis.figures import FIGURE_KINDS, FigureSpec

    assert {spec.kind for spec in FIGURES.values()} == set(FIGURE_KINDS)
    assert [fid for fid, spec in FIGURES.items() if spec.kind != "curves"] == ["velocity", "goalview", "goalview-arc",
                                                                               "overview"]
    with pytest.raises(ValueError, match="unknown kind 'bars'"):
        FigureSpec("x", "X", "fig3", kind="bars")


def test_figures_are_drawn_with_fixed_colours_and_are_not_blank(synthetic):
    drawn = {f.id: f for f in make_figures(synthetic, fmt="png")}
    assert set(drawn) == set(FIGURES)
    for figure in drawn.values():
        assert figure.path.parent == synthetic / "figures" and variance(figure.path) > 10
    # 3a has every seed of its grid's own cells; only the baselines as published (a variant) are not stored
    assert not drawn["3a"].empty and drawn["4"].empty
    assert all("as published" in line for line in drawn["3a"].missing) and len(drawn["3a"].missing) == 4
    assert drawn["7"].partial and "DQN (Huber loss): 2 of 5 seeds missing (seeds 3-4)" in drawn["7"].missing
    assert "DQN (squared loss): 5 of 5 seeds missing" in drawn["7"].missing
    for fid in ("3a", "3c", "5"):
        assert has_colour(drawn[fid].path, METHOD_COLORS["dher"])
    assert has_colour(drawn["3b"].path, METHOD_COLORS["dense2"])
    svg = make_figures(synthetic, ["3b"], fmt="svg")[0].path
    assert svg.suffix == ".svg" and svg.read_text().lstrip().startswith("<?xml")


def test_partial_grid_is_drawn_and_marked_partial(tmp_path):
    for seed in range(3):
        write_run(tmp_path, "dy-pushing", "dher", seed, rising(0.6, 3.0, seed), velocity=0.011)
    write_run(tmp_path, "dy-pushing", "her", 0, [0.0, 0.1, 0.0], velocity=0.011)  # in progress: 3 of 10 epochs
    write_run(tmp_path, "dy-pushing", "plain", 0, [0.0] * 2, velocity=0.011, epochs=2)  # another schedule
    for seed in range(4):
        write_run(tmp_path, "dy-pushing", "dense2", seed, rising(0.2, 3.0, seed), velocity=0.011)
    [figure] = make_figures(tmp_path, ["3c"])
    assert figure.partial and not figure.empty and variance(figure.path) > 10
    assert "DHER: 2 of 5 seeds missing (seeds 3-4)" in figure.missing
    assert "DDPG+HER (live goal): 4 of 5 seeds missing (seeds 1-4), 1 run(s) in progress" in figure.missing
    assert "DDPG (dense) (live goal): 5 of 5 seeds missing" in figure.missing
    assert "DDPG (dense-2) (live goal): 1 of 5 seeds missing (seed 4)" in figure.missing
    assert any("at other settings" in note for note in figure.notes)
    result = CliRunner().invoke(app, ["plot", "3c", "--results", str(tmp_path)])
    assert result.exit_code == 0 and "partial" in result.output and "seeds missing" in result.output


def test_empty_results_plot_no_data_without_crashing(tmp_path):
    drawn = make_figures(tmp_path / "empty")
    assert all(f.empty and f.path.exists() and variance(f.path) > 5 for f in drawn)
    report = write_report(tmp_path / "empty")
    assert "inconclusive (no data" in report.claims[-1].headline


@pytest.mark.parametrize("args, message", [
    (["plot", "9"], f"unknown figure '9'; choose one of {', '.join(FIGURES)}"),
    (["plot", "--smooth", "0"], "smooth must be an integer >= 1, got 0"),
    (["plot", "--format", "jpg"], "unknown format 'jpg'; choose one of png, pdf, svg"),
    (["render", "nosuchrun"], "no run 'nosuchrun' under"),
])
def test_cli_errors_are_one_line_with_exit_code_2(tmp_path, args, message):
    result = CliRunner().invoke(app, [*args, "--results", str(tmp_path)])
    assert result.exit_code == 2 and message in result.output and result.output.count("\n") <= 2
    assert not (tmp_path / "figures").exists()


# --- render ---------------------------------------------------------------------------------------------------


def _fake_finished_run(root, task, model, normalizer=None, **env_kwargs):
    config = RunConfig(task, "plain", epochs=1, env_kwargs=tuple(sorted(env_kwargs.items()))).resolved()
    folder = store.run_dir(root, config.run_id)
    store.write_json(folder / store.CONFIG, stored_config(config.resolved(), config.resolved().effective()))
    model.save(folder / store.MODEL)
    if normalizer is not None:
        normalizer.save(str(folder / store.NORMALIZER))
    return config.run_id


def test_render_finds_runs_by_unique_prefix_only(tmp_path):
    from dherbench.analysis import find_run

    a = write_run(tmp_path, "dy-snake", "dher", 0, [0.5])
    for twin in (a[:4] + "x" * 8, a[:4] + "y" * 8):
        (tmp_path / "runs" / twin).mkdir()
    assert find_run(tmp_path, a).name == a and find_run(tmp_path, a[:5]).name == a
    with pytest.raises(ValueError, match=f"run prefix '{a[:4]}' matches 3 runs"):
        find_run(tmp_path, a[:4])
    with pytest.raises(ValueError, match=rf"is partial \(1 of {EPOCHS} epochs\): its policy is saved when it finishes"):
        render_run(tmp_path, a)


def test_render_snake_policy_gif(tmp_path):
    from dherbench.baselines.methods import ALGOS
    from dherbench.environments import make_env

    model = ALGOS["dqn"].cls("MultiInputPolicy", make_env("dy-snake", width=8, height=8), learning_starts=10,
                             buffer_size=1000, policy_kwargs={"net_arch": [8]}, device="cpu", seed=0)
    model.learn(50)
    run_id = _fake_finished_run(tmp_path, "dy-snake", model, width=8, height=8)
    out = tmp_path / "videos" / "snake.gif"
    result = CliRunner().invoke(app, ["render", run_id[:6], "--results", str(tmp_path), "--episodes", "1",
                                      "--gif", str(out)])
    assert result.exit_code == 0, result.output
    frames = iio.imread(out, index=None)
    assert frames.shape[0] >= 2 and frames.shape[1] >= 64 and frames.std() > 10
    assert any(not np.array_equal(frames[0], f) for f in frames[1:])  # the food moves
    assert not (tmp_path / "runs" / run_id / "policy.gif").exists()
    default = render_run(tmp_path, run_id, episodes=1)
    assert default.path == tmp_path / "runs" / run_id / "policy.gif" and default.bytes < 600_000


def test_render_fetch_policy_with_normalizer(tmp_path):
    os.environ.setdefault("MUJOCO_GL", "egl")
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from dherbench.baselines.methods import ALGOS
    from dherbench.environments import make_env

    env = VecNormalize(DummyVecEnv([lambda: make_env("dy-reaching")]), norm_reward=False, clip_obs=5.0)
    model = ALGOS["ddpg"].cls("MultiInputPolicy", env, buffer_size=100, policy_kwargs={"net_arch": [16]},
                              device="cpu", seed=0)
    run_id = _fake_finished_run(tmp_path, "dy-reaching", model, normalizer=env)
    result = render_run(tmp_path, run_id, episodes=1, out=tmp_path / "reach.gif", size=96)
    frames = iio.imread(result.path, index=None)
    assert result.episodes == 1 and frames.shape[1:3] == (96, 96) and frames.std() > 10
    assert 2 <= len(frames) <= result.frames  # the encoder merges the held last frames into one


# --- smoke runs never stand in for reference runs -------------------------------------------------------------


def test_a_smoke_schedule_covering_more_cells_is_not_chosen_over_the_reference_one(tmp_path):
    reference = {write_run(tmp_path, "dy-reaching", m, 0, rising(0.8, 2.0, 0), velocity=0.011) for m in ("her", "dher")}
    for method in ("plain", "her", "dense", "dense2", "dher"):  # smoke: every cell, 3 seeds, 2 epochs
        for seed in range(3):
            write_run(tmp_path, "dy-reaching", method, seed, [1.0, 1.0], velocity=0.011, epochs=2,
                      episodes_per_epoch=4, test_episodes=2)
    data = figure_data(load(tmp_path), FIGURES["3a"])
    chosen = {r for m in data.methods for r in m.run_ids}
    assert chosen == reference
    assert any("smoke" in note for note in data.notes)
    only_smoke = tmp_path / "only-smoke"
    write_run(only_smoke, "dy-reaching", "dher", 0, [1.0, 1.0], velocity=0.011, epochs=2, episodes_per_epoch=4,
              test_episodes=2)
    assert not figure_data(load(only_smoke), FIGURES["3a"]).empty  # with nothing else, smoke runs still show


def _write_grid_cells(root, grid, task, smoke, skip=(), velocity=None):
    """Every run ``grid`` (its ``--smoke`` form with ``smoke``) asks of ``task`` (at ``velocity``; None: every
    one), stored with a flat curve."""
    from dherbench.experiment.grid import expand_cells

    cells, _ = expand_cells(grid, smoke=smoke, resolve=False)
    for cell, c in cells:
        if c.task == task and (c.method, cell.variant) not in skip and velocity in (None, c.velocity):
            write_run(root, c.task, c.method, c.seed, [0.0] * c.epochs, velocity=c.velocity, epochs=c.epochs,
                      episodes_per_epoch=c.episodes_per_epoch, test_episodes=c.test_episodes,
                      hyperparameters=c.hyperparameters, env_kwargs=c.env_kwargs)


def test_a_smoke_figure_expects_the_smoke_grids_seeds_and_says_smoke(tmp_path):
    """A finished `run fig3 --smoke` is one seed per cell: not "4 of 5 seeds missing", and its title says smoke."""
    from dherbench.analysis.figure_data import state_title
    from dherbench.experiment.grid import load_grid

    grid = load_grid("fig3")
    _write_grid_cells(tmp_path / "whole", grid, "dy-reaching", smoke=True)
    data = figure_data(load(tmp_path / "whole"), FIGURES["3a"])
    assert data.smoke and not data.partial and not data.missing_lines()
    assert all(m.expected == {0} and m.seeds == [0] for m in data.methods)
    assert state_title("Figure 3a", data) == "Figure 3a (smoke)"
    _write_grid_cells(tmp_path / "short", grid, "dy-reaching", smoke=True, skip={("her", "published")})
    short = figure_data(load(tmp_path / "short"), FIGURES["3a"])
    assert short.partial and state_title("Figure 3a", short) == "Figure 3a (smoke, partial)"
    assert short.missing_lines() == ["DDPG+HER (as published, goal at reset): 1 of 1 seeds missing"]
    _write_grid_cells(tmp_path / "reference", grid, "dy-reaching", smoke=False)
    reference = figure_data(load(tmp_path / "reference"), FIGURES["3a"])  # the grid's own 5 seeds: no smoke
    assert not reference.smoke and not reference.partial and state_title("Figure 3a", reference) == "Figure 3a"


def test_plot_says_smoke_per_figure_and_lists_nothing_under_one_with_no_data(tmp_path):
    from dherbench.experiment.grid import load_grid

    _write_grid_cells(tmp_path, load_grid("fig3"), "dy-reaching", smoke=True)
    result = CliRunner().invoke(app, ["plot", "3a", "4", "--results", str(tmp_path)])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert lines[0].startswith("fig 3a: ") and lines[0].endswith("fig3a.png (smoke)"), result.output
    assert lines[1].startswith("fig 4: ") and lines[1].endswith("(no data)") and len(lines) == 2, result.output


def test_a_smoke_sweep_of_one_speed_expects_the_smoke_seeds_at_the_others_too(tmp_path):
    from dherbench.analysis.sweep_figure import sweep_data
    from dherbench.experiment.grid import load_grid

    _write_grid_cells(tmp_path, load_grid("velocity"), "dy-reaching", smoke=True, velocity=0.011)
    sweep = sweep_data(load(tmp_path), FIGURES["velocity"])
    assert sweep.smoke and sweep.partial and not sweep.points[0.011].partial
    assert all(m.expected == {0} for _, part in sweep.parts() for m in part.methods)
    assert "v=0.001: DHER: 1 of 1 seeds missing" in sweep.missing_lines()


# --- every method visible, bands labelled by what they are --------------------------------------------------


def _drawn_axes(monkeypatch, results, figure_id):
    return _drawn_figure(monkeypatch, results, figure_id).axes[0]


def _drawn_figure(monkeypatch, results, figure_id):
    import matplotlib.figure

    seen = []
    real = matplotlib.figure.Figure.savefig

    def keep(self, *args, **kwargs):
        seen.append(self)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    make_figures(results, [figure_id])
    return seen[-1]


def test_identical_curves_stay_distinguishable_and_bands_say_what_they_are(tmp_path, monkeypatch):
    from matplotlib.collections import PolyCollection

    for seed in range(5):
        write_run(tmp_path, "dy-reaching", "dher", seed, np.ones(EPOCHS), velocity=0.011)
    for seed in range(2):
        write_run(tmp_path, "dy-reaching", "her", seed, np.ones(EPOCHS), velocity=0.011)  # exactly under DHER
    write_run(tmp_path, "dy-reaching", "plain", 0, rising(0.3, 2.0, 0), velocity=0.011)
    ax = _drawn_axes(monkeypatch, tmp_path, "3a")
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert len(lines) == 3
    styles = {(str(line.get_linestyle()), str(line.get_marker())) for line in lines.values()}
    assert len(styles) == 3 and all(marker not in ("None", "", " ") for _, marker in styles)
    # the caption says once what n and the bands are; the legend gives n only where a curve differs
    assert sorted(lines) == ["DDPG (live goal) (n=1)", "DDPG+HER (live goal) (n=2)", "DHER"]
    caption = " ".join(" ".join(t.get_text() for t in ax.figure.texts).split())
    assert "the mean of n=5 seeds each" in caption and caption.count("95% bootstrap CI") == 1, caption
    assert "n=2: range of the 2 seeds; n=1: no band" in caption, caption
    assert len([c for c in ax.collections if isinstance(c, PolyCollection)]) == 2  # none for n = 1

    def marked(prefix):
        [line] = [line for label, line in lines.items() if label.startswith(prefix)]
        every = line.get_markevery()
        offset, step = every if isinstance(every, tuple) else (0, every or 1)
        return set(range(offset, len(line.get_xdata()), step))

    assert marked("DHER") and marked("DDPG+HER (") and not marked("DHER") & marked("DDPG+HER (")
    ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
    assert ticks and all(float(t).is_integer() for t in ticks)


def test_short_runs_get_integer_epoch_ticks(tmp_path, monkeypatch):
    for seed in range(3):
        write_run(tmp_path, "dy-reaching", "dher", seed, [0.2, 0.5, 0.9], velocity=0.011, epochs=3)
    ax = _drawn_axes(monkeypatch, tmp_path, "3a")
    ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
    assert ticks and all(float(t).is_integer() for t in ticks), ticks


# --- variants, smoothing, reproducible reports -------------------------------------------------------------


def test_a_variant_is_its_own_curve_and_runs_made_with_other_settings_stay_out(tmp_path):
    from dherbench.analysis.scores import cell_scores

    for seed in range(3):
        write_run(tmp_path, "dy-reaching", "her", seed, np.full(EPOCHS, 0.8), velocity=0.011)
        write_run(tmp_path, "dy-reaching", "her", seed, np.full(EPOCHS, 0.1), velocity=0.011,
                  hyperparameters={"goal_view": "initial"})
        write_run(tmp_path, "dy-reaching", "dher", seed, np.full(EPOCHS, 0.9), velocity=0.011)
    # made under other settings (an earlier version's normaliser): not a cell of fig3, in live or as published
    for view in ("live", "initial"):
        write_run(tmp_path, "dy-reaching", "her", 0, np.full(EPOCHS, 0.5), velocity=0.011,
                  hyperparameters={"normalizer": "vecnormalize", "goal_view": view})
    data = figure_data(load(tmp_path), FIGURES["3a"])
    live, published = data.cell("her"), data.cell("her", "published")
    assert live.legend == "DDPG+HER (live goal)" and published.legend == "DDPG+HER (as published, goal at reset)"
    assert live.seeds == [0, 1, 2] and published.seeds == [0, 1, 2] and published.expected == {0, 1, 2, 3, 4}
    assert cell_scores(data, "her", "final").tolist() == pytest.approx([0.8] * 3)
    assert cell_scores(data, "her", "final", "published").tolist() == pytest.approx([0.1] * 3)
    assert data.cell("dher").legend == "DHER" and data.cell("dher", "published") is None
    assert any("2 run(s) at other settings" in note and "vecnormalize" in note for note in data.notes)


def test_a_figure_s_table_in_the_report_gives_each_variant_its_own_runs(tmp_path):
    from dherbench.analysis.markdown import figure_table as _figure_table

    for seed in range(2):
        write_run(tmp_path, "dy-reaching", "her", seed, np.full(EPOCHS, 0.8), velocity=0.011)
        write_run(tmp_path, "dy-reaching", "her", seed, np.full(EPOCHS, 0.1), velocity=0.011,
                  hyperparameters={"goal_view": "initial"})
    table = _figure_table(figure_data(load(tmp_path), FIGURES["3a"]))
    rows = {line.split(" | ")[0].lstrip("| "): line for line in table}
    assert "| 2 / 5 | 0.80 " in rows["DDPG+HER (live goal)"]
    assert "| 2 / 5 | 0.10 " in rows["DDPG+HER (as published, goal at reset)"]
    assert "| 0 / 5 | - " in rows["DDPG (as published, goal at reset)"]


def test_the_published_variant_is_drawn_in_its_method_s_colour_with_another_line_style(tmp_path, monkeypatch):
    for seed in range(2):
        write_run(tmp_path, "dy-reaching", "her", seed, rising(0.8, 2.0, seed), velocity=0.011)
        write_run(tmp_path, "dy-reaching", "her", seed, rising(0.2, 2.0, seed), velocity=0.011,
                  hyperparameters={"goal_view": "initial"})
    ax = _drawn_axes(monkeypatch, tmp_path, "3a")
    [live] = [line for line in ax.get_lines() if line.get_label().startswith("DDPG+HER (live goal)")]
    [published] = [line for line in ax.get_lines() if line.get_label().startswith("DDPG+HER (as published")]
    assert live.get_color() == published.get_color() == METHOD_COLORS["her"]
    assert live.get_marker() == published.get_marker() and published.get_markerfacecolor() == "white"
    from dherbench.analysis.plotting import cell_style

    data = figure_data(load(tmp_path), FIGURES["3a"])
    assert cell_style(data.cell("her"))[0] != cell_style(data.cell("her", "published"))[0]  # its own dashes


def test_snake_figures_draw_one_panel_per_td_loss_with_each_method_alike_in_both(tmp_path, monkeypatch):
    """Figure 6's twelve curves read as Huber | squared side by side, not as one tangle on one axes."""
    squared = {"td_loss": "squared"}
    cells = [("plain", {}), ("plain", squared), ("dher", {}), ("dher", squared),
             ("dher", {"replay.assembly": "algorithm1"}), ("dher", {"replay.assembly": "algorithm1", **squared})]
    for method, hyper in cells:
        for seed in range(2):
            write_run(tmp_path, "dy-snake", method, seed, [0.1, 0.2], epochs=2, hyperparameters=hyper)
    write_run(tmp_path, "dy-snake", "plain", 2, [0.1, 0.2], epochs=2, hyperparameters=squared)
    fig = _drawn_figure(monkeypatch, tmp_path, "6")
    huber, square = fig.axes
    assert [huber.get_title(), square.get_title()] == ["Huber loss", "squared loss"]
    assert huber.get_shared_y_axes().joined(huber, square)
    assert fig.get_suptitle().startswith("Figure 6: Dy-Snake")
    lines = [{line.get_label(): line for line in ax.get_lines()} for ax in (huber, square)]
    assert sorted(lines[0]) == ["DHER", "DHER (Algorithm 1 assembly)", "DQN"]
    # the panel names the loss; the one curve with another count says so, and where
    assert sorted(lines[1]) == ["DHER", "DHER (Algorithm 1 assembly)", "DQN (n=3, squared loss)"]

    def look(line):
        return line.get_color(), str(line.get_linestyle()), line.get_marker(), line.get_markerfacecolor()

    for name in ("DHER", "DHER (Algorithm 1 assembly)"):
        assert look(lines[0][name]) == look(lines[1][name]), name
    assert look(lines[0]["DQN"])[:3] == look(lines[1]["DQN (n=3, squared loss)"])[:3]
    assert lines[0]["DHER (Algorithm 1 assembly)"].get_markerfacecolor() == "white"
    assert look(lines[0]["DHER"]) != look(lines[0]["DHER (Algorithm 1 assembly)"])
    [legend] = fig.legends  # one, shared by the panels
    assert [t.get_text() for t in legend.get_texts()] == ["DQN", "DHER", "DHER (Algorithm 1 assembly)",
                                                          "DQN (n=3, squared loss)"]
    caption = " ".join(" ".join(t.get_text() for t in fig.texts).split())
    assert "the mean of n=2 of 5 seeds each" in caption and "band: range of the 2 seeds" in caption, caption


def test_why_dy_snakes_dqn_fails_tables_each_runs_q_and_reads_the_paper_s_curve(tmp_path):
    """Huber DQN flat at 0.05 with Q at -300, squared DQN rising to DHER's level by 800 episodes: the section
    lists each run's final Q against -50 and says the paper's curve fits the squared loss."""
    from dherbench.analysis.verdicts import evaluate_test
    from dherbench.analysis.why.snake_loss import SNAKE_TESTS, snake_finding

    squared = {"td_loss": "squared"}
    n = 200  # the snake grid's epochs of 20 episodes: 4,000 episodes
    for seed in range(3):
        write_run(tmp_path, "dy-snake", "plain", seed, np.full(n, 0.05), epochs=n, q_mean=-300 - seed)
        write_run(tmp_path, "dy-snake", "plain", seed, rising(0.95, 8.0, seed, n=n), epochs=n,
                  hyperparameters=squared, q_mean=-20)
        for hyper in ({}, squared):
            write_run(tmp_path, "dy-snake", "dher", seed, rising(0.95, 6.0, seed, n=n), epochs=n,
                      hyperparameters=hyper, q_mean=-10)
    for seed in range(2):  # dense and dense-2 alike with Huber, apart with the squared loss
        write_run(tmp_path, "dy-snake", "dense", seed, np.full(n, 0.1), epochs=n)
        write_run(tmp_path, "dy-snake", "dense2", seed, np.full(n, 0.1), epochs=n)
        write_run(tmp_path, "dy-snake", "dense", seed, np.full(n, 0.5), epochs=n, hyperparameters=squared)
        write_run(tmp_path, "dy-snake", "dense2", seed, np.full(n, 0.6), epochs=n, hyperparameters=squared)
    frame = load(tmp_path)
    figures = {fid: figure_data(frame, spec) for fid, spec in FIGURES.items() if spec.kind == "curves"}
    from dherbench.analysis.why.snake_loss import dense_identity

    assert "with the Huber loss on 2 of 2 seeds; with the squared loss on 0 of 2 seeds" in dense_identity(figures)
    results = [evaluate_test(t, figures) for t in SNAKE_TESTS]
    assert [r.verdict for r in results] == ["supported", "supported", "supported", "contradicted", "supported"]
    assert snake_finding(results).startswith("**Yes: the paper's DQN curve fits a squared-loss DQN")
    text = write_report(tmp_path).path.read_text()
    section = text.split("## Why Dy-Snake's DQN fails", 1)[1].split("\n## ", 1)[0]
    rows = {line.split(" | ")[0].lstrip("| "): line for line in section.splitlines() if line.startswith("| DQN")}
    assert "| 0, 1, 2 | 0.05 / 0.05 / 0.05 | -300 / -301 / -302 | [-50, 0] | 3 of 3 |" in rows["DQN (Huber loss)"]
    assert rows["DQN (squared loss)"].endswith("| -20 / -20 / -20 | [-50, 0] | 0 of 3 |")
    # a dense reward's returns reach -L1 distance x 50 steps: its range, not the sparse one, decides
    assert rows["DQN (dense) (Huber loss)"].endswith("| -1 / -1 | [-3400, 0] | 0 of 2 |")
    assert rows["DQN (dense-2) (Huber loss)"].endswith("| [-3400, 1] | 0 of 2 |")
    assert "| HER+ (Huber loss) | none | - | - | [-50, 0] | - |" in section  # a cell with no runs
    assert "**Yes: the paper's DQN curve fits a squared-loss DQN" in section
    # claims 7 and 8 get a verdict in the squared reading too (claim 8's cells are missing: no data)
    verdicts = {c.claim.number: c for c in evaluate_claims(figures)}
    assert verdicts[7].reading_headline("squared TD loss") != "-"
    assert verdicts[8].reading_headline("squared TD loss").startswith("inconclusive (no data")
    assert verdicts[3].reading_headline("squared TD loss") == "-"


def test_smoothing_averages_each_run_over_a_trailing_window_and_the_caption_says_so(tmp_path):
    from dherbench.analysis.curve_plots import smoothed

    matrix = np.array([[0.0, 1.0, 0.0, 1.0], [1.0, 1.0, np.nan, np.nan]])
    out = smoothed(matrix, 2)
    assert out[0].tolist() == [0.0, 0.5, 0.5, 0.5] and out[1, :2].tolist() == [1.0, 1.0]
    assert np.isnan(out[1, 2:]).all() and smoothed(matrix, 1) is matrix
    for seed in range(2):
        write_run(tmp_path, "dy-snake", "dher", seed, rising(0.9, 3.0, seed, n=200), epochs=200, episodes_per_epoch=20)
    [default] = make_figures(tmp_path, ["6"])
    from dherbench.analysis.curve_plots import smoothing_note

    note = smoothing_note(figure_data(load(tmp_path), FIGURES["6"]), FIGURES["6"].smooth)
    assert FIGURES["6"].smooth == 5 and note.startswith("curves smoothed") and "100 training episodes" in note
    raw = make_figures(tmp_path, ["6"], smooth=1)[0]
    assert raw.path == default.path and variance(raw.path) > 10
    with pytest.raises(ValueError, match="smooth must be"):
        make_figures(tmp_path, ["6"], smooth=0)


def test_the_same_runs_give_the_same_report_and_figures_byte_for_byte(synthetic, tmp_path):
    import shutil

    copy = tmp_path / "results"
    shutil.copytree(synthetic / "runs", copy / "runs")
    write_report(copy, fmt="pdf")
    first = {p.name: p.read_bytes() for p in [copy / "REPORT.md", *sorted((copy / "figures").iterdir())]}
    write_report(copy, fmt="pdf")
    second = {p.name: p.read_bytes() for p in [copy / "REPORT.md", *sorted((copy / "figures").iterdir())]}
    assert first == second and b"Generated by `dherbench report`" in first["REPORT.md"]


def test_the_report_names_the_last_commit_of_the_analysis_code_not_the_checkout_s_head():
    import subprocess
    from pathlib import Path

    from dherbench.analysis.report_provenance import ANALYSIS_PATHS, git_commit

    root = Path(__file__).resolve().parents[1]
    if not (root / ".git").exists():
        pytest.skip("not a git checkout")
    last = subprocess.run(["git", "log", "-1", "--format=%H", "--", *ANALYSIS_PATHS], cwd=root,
                          capture_output=True, text=True).stdout.strip()
    assert git_commit().split()[0] == last


def test_the_report_names_the_cpu_types_its_runs_were_made_on(tmp_path):
    """A run's bits are reproducible on its own CPU type only, so the report says which types made its runs."""
    recorded = [write_run(tmp_path, "dy-reaching", "dher", seed, rising(0.9, 2, seed)) for seed in range(3)]
    edits = {recorded[0]: {"model": "Other CPU", "torch_capability": "AVX512"}, recorded[1]: None}
    for run_id, cpu in edits.items():
        path = store.run_dir(tmp_path, run_id) / store.CONFIG
        config = json.loads(path.read_text())
        if cpu is None:
            del config["provenance"]["cpu"]  # as runs written before 0.3.0
        else:
            config["provenance"]["cpu"] = cpu
        path.write_text(json.dumps(config))
    from dherbench.analysis.report_provenance import cpu_types
    from dherbench.experiment.provenance import cpu

    here = cpu()
    here_name = f"{here['model']}, torch kernels {here['torch_capability']}"
    assert sorted(cpu_types(load(tmp_path))) == sorted([
        ("Other CPU, torch kernels AVX512", 1), ("not recorded (written before 0.3.0)", 1), (here_name, 1)])
    text = write_report(tmp_path).path.read_text()
    assert "The runs' CPU types" in text and "Other CPU, torch kernels AVX512: 1 run;" in text


def test_a_variant_named_by_a_task_s_named_setting_finds_its_runs(tmp_path):
    """A run stores a named setting expanded (geometry=companion: width, height, n_actions), so a grid that
    names the setting must be read the same way, and one that restates a default (geometry=paper) is the
    grid's own cell."""
    import dataclasses

    grid = tmp_path / "snakes.toml"
    grid.write_text('''tasks = ["dy-snake"]
methods = ["plain", "her"]
seeds = 2
[schedule]
epochs = 10
episodes_per_epoch = 20
test_episodes = 10
[variants.small]
label = "companion grid"
methods = ["her"]
env_kwargs = { geometry = "companion" }
''')
    results = tmp_path / "results"
    for seed in range(2):
        for method, geometry, level in (("plain", "paper", 0.1), ("her", "paper", 0.6), ("her", "companion", 0.9)):
            write_run(results, "dy-snake", method, seed, np.full(10, level), epochs=10, episodes_per_epoch=20,
                      test_episodes=10, env_kwargs={"geometry": geometry})
    spec = dataclasses.replace(FIGURES["6"], grid=str(grid), methods=("plain", "her"))
    data = figure_data(load(results), spec)
    assert data.cell("plain").seeds == [0, 1] and data.cell("her").seeds == [0, 1]
    assert data.cell("her", "small").seeds == [0, 1] and data.cell("her", "small").legend.endswith("(companion grid)")
    assert np.nanmean(data.cell("her", "small").matrix) == pytest.approx(0.9)
    assert np.nanmean(data.cell("her").matrix) == pytest.approx(0.6)
    assert not any("at other settings" in note for note in data.notes)


@pytest.mark.parametrize("plain_live, expected", [
    (0.0, "**For DDPG+HER, not for DDPG.**"),  # seed 0's pattern: DDPG fails either way, DDPG+HER only blind
    (0.6, "**Mostly.** Reading the goal at reset costs both baselines final success, and DHER beats them as "
          "published; like for like DHER beats DDPG but not DDPG+HER"),
    (1.0, "**Yes.**"),
])
def test_the_goal_view_finding_speaks_for_each_baseline(tmp_path, plain_live, expected):
    """The hypothesis tests pool Figures 3a-3c: where the goal view costs one baseline and not the other, the
    finding says so instead of "not shown"."""
    from dherbench.analysis.verdicts import evaluate_test
    from dherbench.analysis.why.goal_view import HYPOTHESIS, hypothesis_finding

    levels = {("plain", None): plain_live, ("plain", "initial"): 0.0, ("her", None): 1.0, ("her", "initial"): 0.05,
              ("dher", None): 1.0}
    for task in ("dy-reaching", "dy-circling", "dy-pushing"):
        for (method, view), level in levels.items():
            for seed in range(2):
                write_run(tmp_path, task, method, seed, np.full(EPOCHS, level), velocity=0.011,
                          hyperparameters={"goal_view": view} if view else {})
    frame = load(tmp_path)
    figures = {fid: figure_data(frame, FIGURES[fid]) for fid in ("3a", "3b", "3c")}
    finding = hypothesis_finding([evaluate_test(t, figures) for t in HYPOTHESIS])
    assert finding.startswith(expected)
    assert "DDPG+HER: reading the goal at reset costs it final success; DHER beats it as published and does not " \
           "beat it with the live goal." in finding  # 1.0 against 1.0: a tie at a bound
    costs_plain = "costs it" if plain_live else "does not cost it"  # 0.0 against 0.0: a tie at a bound
    beats_plain = "does not beat it" if plain_live == 1.0 else "beats it"
    assert f"DDPG: reading the goal at reset {costs_plain} final success; DHER beats it as published and " \
           f"{beats_plain} with the live goal." in finding


@pytest.mark.parametrize("pushing, epochs, warned", [("3c", EPOCHS, False), ("long", 150, True)])
def test_a_comparison_across_tasks_warns_only_when_the_training_differs(tmp_path, pushing, epochs, warned):
    """Claim 4 sets DHER on Dy-Reaching against DHER on Dy-Pushing: that the tasks differ is the question,
    not a schedule mismatch; a different number of epochs (the long grid's 150) is one."""
    from dherbench.analysis.claims import Test
    from dherbench.analysis.verdicts import evaluate_test

    for seed in range(2):
        write_run(tmp_path, "dy-reaching", "dher", seed, rising(1.0, 1.0, seed), velocity=0.011)
        write_run(tmp_path, "dy-pushing", "dher", seed, rising(0.7, 6.0, seed, n=epochs), velocity=0.011,
                  epochs=epochs)
    frame = load(tmp_path)
    figures = {fid: figure_data(frame, FIGURES[fid]) for fid in ("3a", pushing)}
    result = evaluate_test(Test("AUC DHER: 3a > Dy-Pushing", "greater", "auc", (("3a", "dher"),),
                                ((pushing, "dher"),)), figures)
    assert result.verdict == "supported"
    assert (result.warnings == ["the compared cells were trained on different schedules"]) is warned


def test_an_undecided_claim_says_how_its_tests_with_data_came_out(tmp_path):
    """Claim 1 waits on the dense cells a later grid runs; until then its headline still says what the runs
    so far show, not only what is missing."""
    for seed in range(2):
        write_run(tmp_path, "dy-reaching", "dher", seed, rising(1.0, 1.0, seed, noise=0.0), velocity=0.011)
        write_run(tmp_path, "dy-pushing", "dher", seed, rising(0.6, 6.0, seed, noise=0.0), velocity=0.011)
    frame = load(tmp_path)
    figures = {fid: figure_data(frame, FIGURES[fid]) for fid in ("3a", "3b", "3c", "4", "5", "6", "7")}
    claim4 = {c.claim.number: c for c in evaluate_claims(figures)}[4]
    assert [t.verdict for t in claim4.tests] == ["supported", "no data"]
    assert claim4.headline == ("inconclusive (no data: fewer than 2 complete seeds in fig 3b (DHER); "
                               "tests with data: 1 of 2, 1 supported)")
    claim3 = {c.claim.number: c for c in evaluate_claims(figures)}[3]  # no test has data: only what is missing
    assert claim3.headline.endswith("DDPG (dense-2) (live goal)))") and "tests with data" not in claim3.headline


def test_a_verdict_names_the_seeds_it_rests_on(tmp_path):
    """A verdict from 2 seeds reads differently from one from 10: the summary says how many each cell had."""
    for seed in range(3):
        write_run(tmp_path, "dy-reaching", "dher", seed, rising(1.0, 1.0, seed, noise=0.0), velocity=0.011)
        write_run(tmp_path, "dy-pushing", "dher", seed, rising(0.6, 6.0, seed, noise=0.0), velocity=0.011)
        if seed < 2:
            write_run(tmp_path, "dy-circling", "dher", seed, rising(1.0, 1.0, seed, noise=0.0), velocity=0.011)
    frame = load(tmp_path)
    figures = {fid: figure_data(frame, FIGURES[fid]) for fid in ("3a", "3b", "3c", "4", "5", "6", "7")}
    claims = {c.claim.number: c for c in evaluate_claims(figures)}
    assert claims[4].reading_seeds("like for like") == "2-3 seeds"
    assert claims[4].reading_summary("as published") == claims[4].reading_headline("as published") + " (2-3 seeds)"
    assert claims[3].reading_seeds("like for like") == "" and claims[3].reading_seeds("squared TD loss") == ""
    report = write_report(tmp_path).path.read_text()
    row = next(line for line in report.splitlines() if line.startswith("| 4. "))
    assert row.count("(2-3 seeds)") == 3  # like for like, as published, mixed


def test_a_tie_at_a_bound_contradicts_a_greater_claim_and_says_it_is_a_tie(tmp_path):
    """DHER and DDPG+HER both reach every goal: the difference's CI is [0, 0], wholly outside "> 0", so "DHER
    outperforms DDPG+HER" is contradicted (by the tie rule: it was inconclusive while a CI touching 0 was read as
    straddling it), and the note says it is a tie at a bound. One baseline seed a little lower leaves a CI from 0
    up: that straddles the border, inconclusive."""
    from dherbench.analysis.claims import Test
    from dherbench.analysis.verdicts import decide, evaluate_test

    test = Test("3a: DHER > DDPG+HER", "greater", "final", (("3a", "dher"),), (("3a", "her"),))
    for seed in range(3):
        for method in ("dher", "her"):
            write_run(tmp_path / "tie", "dy-reaching", method, seed, rising(1.0, 0.5, seed, noise=0.0), velocity=0.011)
            level = 0.9 if method == "her" and seed == 0 else 1.0
            write_run(tmp_path / "near", "dy-reaching", method, seed, np.full(EPOCHS, level), velocity=0.011)
    tie = evaluate_test(test, {"3a": figure_data(load(tmp_path / "tie"), FIGURES["3a"])})
    assert (tie.estimate.low, tie.estimate.high) == (0.0, 0.0)
    assert (tie.verdict, tie.warnings) == ("contradicted", ["a tie at a bound: every run on both sides scores 1.00"])
    near = evaluate_test(test, {"3a": figure_data(load(tmp_path / "near"), FIGURES["3a"])})
    assert near.estimate.low == 0.0 < near.estimate.high and (near.verdict, near.warnings) == ("inconclusive", [])
    # every region is open: a CI touching its border from outside lies outside it
    assert [decide("greater", lo, hi) for lo, hi in ((0.0, 0.0), (-0.2, 0.0), (0.0, 0.1), (0.01, 0.1))] == \
        ["contradicted", "contradicted", "inconclusive", "supported"]
    assert decide("below", 0.5, 0.7, 0.5) == "contradicted" and decide("above", 0.3, 0.5, 0.5) == "contradicted"
    assert decide("close", 0.25, 0.3, 0.1, center=0.15) == "contradicted"
    assert decide("close", 0.1, 0.2, 0.1, center=0.15) == "supported"
    with pytest.raises(ValueError, match="unknown test kind 'more'; choose one of greater, below, above, close"):
        decide("more", 0.0, 1.0)


# --- the paper's sentences as claims, their readings and scores ---------------------------------------------


def _claims_on(root, figure_ids=None):
    from dherbench.analysis.verdicts import evaluate_claims as evaluate

    frame = load(root)
    figures = {fid: figure_data(frame, FIGURES[fid]) for fid in (figure_ids or [f for f, s in FIGURES.items()
                                                                             if s.kind == "curves"])}
    return {c.claim.number: c for c in evaluate(figures)}, figures


def test_the_window_and_drop_scores_of_one_run():
    from dherbench.analysis.scores import peak_drop, run_score

    x = np.arange(1, 201) * 20.0  # Dy-Snake: 200 evaluations, one every 20 episodes
    y = np.where((x >= 700) & (x <= 900), 0.5, 0.0)
    assert run_score(x, y, (700.0, 900.0)) == 0.5 and run_score(x, y, (710.0, 890.0)) == 0.5
    assert np.isnan(run_score(x[:40], y[:40], (700.0, 900.0)))  # a run that ends before the window's end
    assert peak_drop(np.ones(50)) == 0.0 and peak_drop(np.linspace(0, 1, 50)) <= 0.0
    falls = np.concatenate([np.full(10, 1.0), np.linspace(1.0, 0.9, 40)])
    assert peak_drop(falls) == pytest.approx(1.0 - np.mean(falls[-5:]))
    # chance alone makes no peak: a flat noisy curve's drop averages about 0, one picked and measured on the same
    # evaluations would sit about 0.05 above it
    rng = np.random.default_rng(0)
    drops = [peak_drop(rng.binomial(20, 0.9, 50) / 20) for _ in range(400)]
    assert abs(np.mean(drops)) < 0.01


def test_claim_5_tests_the_size_of_the_gain_and_claim_11_a_small_drop(tmp_path):
    """Figure 4's DHER at 0.95 and Figure 3a's near 0.80: about +0.15, the paper's "15% improvements"
    (supported); both at 1.00, the gain is 0 (contradicted). Figure 3a's DHER holds 0.85 for 10 epochs and ends
    near 0.80: it "decreases a little"; flat at 1.00 it does not."""
    falls = np.concatenate([np.full(10, 1.0), np.linspace(1.0, 0.95, 40)])
    for seed in range(3):
        write_run(tmp_path / "gain", "dy-reaching", "dher", seed, np.full(EPOCHS, 0.95), velocity=0.001)
        write_run(tmp_path / "gain", "dy-reaching", "dher", seed, falls - 0.15 - 0.01 * seed, velocity=0.011)
        write_run(tmp_path / "none", "dy-reaching", "dher", seed, np.ones(EPOCHS), velocity=0.001)
        write_run(tmp_path / "none", "dy-reaching", "dher", seed, np.ones(EPOCHS), velocity=0.011)
    claims, _ = _claims_on(tmp_path / "gain", ("3a", "4"))
    magnitude = claims[5].tests[2]
    assert magnitude.test.kind == "close" and magnitude.test.center == 0.15 and magnitude.verdict == "supported"
    assert [t.verdict for t in claims[11].tests] == ["supported", "supported"]  # a drop above 0 and below 0.1
    claims, _ = _claims_on(tmp_path / "none", ("3a", "4"))
    assert [t.verdict for t in claims[5].tests] == ["supported", "contradicted", "contradicted"]
    assert [t.verdict for t in claims[11].tests] == ["contradicted", "supported"]  # flat at 1.00: no decrease


def test_claim_7_reads_a_window_around_800_episodes_and_the_sign(tmp_path):
    """DHER 0.05 above DQN from 700 to 900 episodes: close and slightly better; 0.05 below: close, not better."""
    x = np.arange(1, 201)
    for seed in range(3):
        dqn = np.clip(np.linspace(0.0, 1.0, 200) + 0.01 * seed, 0, 1)
        write_run(tmp_path / "above", "dy-snake", "plain", seed, dqn, epochs=200)
        write_run(tmp_path / "above", "dy-snake", "dher", seed, np.where((x >= 35) & (x <= 45), dqn + 0.05, dqn),
                  epochs=200)
        write_run(tmp_path / "below", "dy-snake", "plain", seed, dqn, epochs=200)
        write_run(tmp_path / "below", "dy-snake", "dher", seed, np.clip(dqn - 0.05, 0, 1), epochs=200)
    for case, expected in (("above", ["supported", "supported"]), ("below", ["supported", "contradicted"])):
        claims, _ = _claims_on(tmp_path / case, ("6",))
        window = [t for t in claims[7].tests if t.test.metric == (700.0, 900.0)]
        assert [t.test.kind for t in window] == ["close", "greater"] and [t.verdict for t in window] == expected
        assert window[0].estimate.value == pytest.approx(0.05 if case == "above" else -0.05)


def test_claims_9_and_10_on_figures_4_5_and_3c(tmp_path):
    """DHER 0.3 above both baselines at 0.001 and 0.016 is "much better"; every Dy-Pushing method near 0 for its
    first 10 epochs is a slow start for all."""
    for seed in range(2):
        for velocity in (0.001, 0.016):
            write_run(tmp_path, "dy-reaching", "dher", seed, np.full(EPOCHS, 0.9), velocity=velocity)
            for method in ("plain", "her"):
                write_run(tmp_path, "dy-reaching", method, seed, np.full(EPOCHS, 0.6), velocity=velocity)
        for method in ("plain", "her", "dense", "dense2", "dher"):
            slow = np.concatenate([np.full(10, 0.02), np.full(EPOCHS - 10, 0.5)])
            write_run(tmp_path, "dy-pushing", method, seed, slow, velocity=0.011)
    claims, _ = _claims_on(tmp_path, ("3c", "4", "5"))
    assert [t.test.label for t in claims[9].tests] == ["fig 4: DHER - DDPG > 0.1", "fig 4: DHER - DDPG+HER > 0.1",
                                                       "fig 5: DHER - DDPG > 0.1", "fig 5: DHER - DDPG+HER > 0.1"]
    assert claims[9].verdict == "supported" and claims[10].verdict == "supported"
    assert [t.test.label for t in claims[10].tests][-1] == "3c: early AUC DHER < 0.05"
    assert claims[9].reading_headline("as published").startswith("inconclusive (no data")  # no published cells


def test_claim_12_waits_for_the_long_grid_and_then_gets_its_verdict(tmp_path):
    for seed in range(3):
        write_run(tmp_path, "dy-pushing", "dher", seed, rising(0.9, 20, seed, n=150), velocity=0.011, epochs=150)
        write_run(tmp_path, "dy-pushing", "her", seed, rising(0.4, 20, seed, n=150), velocity=0.011, epochs=150)
    claims, _ = _claims_on(tmp_path)
    assert [t.verdict for t in claims[12].tests] == ["supported", "no data"]  # DDPG's long runs come last
    assert claims[12].headline == ("inconclusive (no data: fewer than 2 complete seeds in fig long (DDPG); tests "
                                   "with data: 1 of 2, 1 supported)")
    for seed in range(3):
        write_run(tmp_path, "dy-pushing", "plain", seed, np.full(150, 0.05), velocity=0.011, epochs=150)
    claims, _ = _claims_on(tmp_path)
    assert claims[12].verdict == "supported" and not claims[12].alternatives
    assert "thousands of iterations" in claims[12].claim.text and "2,000 updates" in claims[12].claim.reading


def test_the_mixed_reading_takes_only_ddpg_her_as_published(tmp_path):
    """DDPG and DDPG+HER tie with DHER at 1.00 live and fail as published; the dense baselines fail both ways.
    Like for like, DHER does not beat them (claim 1 contradicted by the ties), as published it beats all four;
    mixed, DDPG is live: contradicted again, and DDPG beats DDPG+HER (claim 2) in the mixed reading only."""
    from dherbench.analysis.claims import CLAIMS, MIXED, PUBLISHED, READINGS

    levels = {("dher", None): 1.0, ("plain", None): 1.0, ("her", None): 1.0, ("plain", "initial"): 0.0,
              ("her", "initial"): 0.0, ("dense", None): 0.0, ("dense2", None): 0.0, ("dense", "initial"): 0.0,
              ("dense2", "initial"): 0.0}
    for task in ("dy-reaching", "dy-circling", "dy-pushing"):
        for (method, view), level in levels.items():
            for seed in range(2):
                write_run(tmp_path, task, method, seed, np.full(EPOCHS, level), velocity=0.011,
                          hyperparameters={"goal_view": view} if view else {})
    claims, _ = _claims_on(tmp_path, ("3a", "3b", "3c", "4", "5"))
    assert READINGS.index(MIXED) == 2
    assert [claims[1].reading_headline(r) for r in ("like for like", "as published", MIXED)] == \
        ["contradicted", "supported", "contradicted"]
    assert [claims[2].reading_headline(r) for r in ("like for like", "as published", MIXED)] == \
        ["contradicted", "contradicted", "supported"]
    assert claims[3].reading_headline(MIXED) == claims[3].headline == "supported"  # the dense baselines live
    by_number = {c.number: c for c in CLAIMS}
    mixed_cells = {cell for n in (1, 2, 3, 6, 9, 10) for r in by_number[n].alternatives if r.name == MIXED
                   for t in r.tests for cell in (*t.a, *t.b)}
    assert {c[1] for c in mixed_cells if len(c) == 3} == {"her"} and all(c[2] == PUBLISHED for c in mixed_cells
                                                                        if len(c) == 3)
    assert ("5", "plain") in mixed_cells and ("5", "her", PUBLISHED) in mixed_cells


def test_the_as_published_reading_is_decided_again_with_last_step_success(tmp_path):
    """Both baselines as published reach the goal at some step of every episode (any-step 1.00, a tie with DHER)
    but end there in 40% (last-step 0.40): counted as stock Baselines logged them, DHER beats them."""
    from dherbench.analysis.last_step import SCORINGS, published_results, section_lines

    for seed in range(2):
        write_run(tmp_path, "dy-reaching", "dher", seed, np.ones(EPOCHS), velocity=0.011)
        for method in ("plain", "her"):
            write_run(tmp_path, "dy-reaching", method, seed, np.ones(EPOCHS), velocity=0.011,
                      hyperparameters={"goal_view": "initial"}, final_curve=np.full(EPOCHS, 0.4))
    figures = {"3a": figure_data(load(tmp_path), FIGURES["3a"])}
    label = "3a: DHER > DDPG+HER as published"
    verdicts = [{r.test.label: r.verdict for r in published_results(figures, which)[0].tests}[label]
                for _, _, which in SCORINGS]
    assert verdicts == ["contradicted", "supported", "supported"]
    text = "\n".join(section_lines(figures))
    assert "## The as-published reading with last-step success" in text
    assert f"| baselines at the last step | {label} | final success | 0.60 [0.60, 0.60] |" in text


def test_iqm_is_shown_from_4_seeds_and_tables_print_two_decimals(tmp_path):
    from dherbench.analysis.markdown import figure_table, format_test
    from dherbench.analysis.verdicts import evaluate_test

    for seed in range(4):
        write_run(tmp_path, "dy-reaching", "dher", seed, np.full(EPOCHS, 0.5 + 0.1 * seed), velocity=0.011)
        if seed < 3:
            write_run(tmp_path, "dy-reaching", "her", seed, np.full(EPOCHS, 0.1234), velocity=0.011)
    data = figure_data(load(tmp_path), FIGURES["3a"])
    rows = {line.split(" | ")[0].lstrip("| "): line for line in figure_table(data)}
    assert "IQM (from 4 seeds)" in rows["method"]
    assert rows["DHER"].startswith("| DHER | 4 / 5 | 0.65 [") and rows["DHER"].split(" | ")[3].startswith("0.65 [")
    assert rows["DDPG+HER (live goal)"].startswith("| DDPG+HER (live goal) | 3 / 5 | 0.12 [0.12, 0.12] | - |")
    from dherbench.analysis.claims import Test

    row = format_test(evaluate_test(Test("3a: DHER > DDPG+HER", "greater", "final", (("3a", "dher"),),
                                         (("3a", "her"),)), {"3a": data}))
    assert "| 0.53 [" in row and "0.527" not in row

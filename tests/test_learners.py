"""The learners grid (DHER and HER's replay under DDPG, TD3 and SAC): its runs, its settings, its figure, its
section and its claim, on synthetic stored runs (nothing is trained)."""

import numpy as np
import pytest

from dherbench.analysis import load, make_figures
from dherbench.analysis.claims import CLAIMS
from dherbench.analysis.curve_plots import curve_panels, panel_legend
from dherbench.analysis.figure_data import figure_data
from dherbench.analysis.figures import FIGURES
from dherbench.analysis.verdicts import evaluate_claims
from dherbench.analysis.why import SECTIONS
from dherbench.analysis.why import learners as why_learners
from dherbench.experiment import store
from dherbench.experiment.config import RunConfig
from dherbench.experiment.grid import expand, expand_cells, load_grid
from dherbench.experiment.train import stored_config

GRID = load_grid("learners")
EPOCHS = 50  # the grid's schedule: figures pick runs of the grid's own epochs


# --- the grid -------------------------------------------------------------------------------------------------


def test_the_grid_is_figure_3cs_ddpg_runs_and_twelve_td3_and_sac_runs_of_dherbench_train():
    cells, skipped = expand_cells(GRID)
    assert not skipped and len(cells) == 18
    # seed-major; within a seed DDPG's two cells, then TD3's, then SAC's (cell_order = "variants_last")
    assert [(cell.variant, cell.method, c.seed) for cell, c in cells[:6]] == [
        (None, "her", 0), (None, "dher", 0), ("td3", "her", 0), ("td3", "dher", 0), ("sac", "her", 0),
        ("sac", "dher", 0)]
    assert [c.seed for _, c in cells] == [0] * 6 + [1] * 6 + [2] * 6
    fig3 = {c.run_id for c in expand(load_grid("fig3"))[0]}
    ddpg = [c for cell, c in cells if cell.variant is None]
    assert len(ddpg) == 6 and all(c.run_id in fig3 and c.algo == "ddpg" for c in ddpg)  # Figure 3c's own runs
    for cell, c in cells:
        assert c.task == "dy-pushing" and c.velocity == 0.011 and c.hyperparameters == () and c.env_kwargs == ()
        assert (c.epochs, c.episodes_per_epoch, c.test_episodes) == (50, 100, 20)
        assert c.algo == (cell.variant or "ddpg")
        # the run `dherbench train --task dy-pushing --method M --algo A --seed S --epochs 50` computes
        assert c.run_id == RunConfig("dy-pushing", c.method, seed=c.seed, velocity=0.011, algo=c.algo,
                                     epochs=50).run_id


def _effective(algo, method):
    config = next(c for cell, c in expand_cells(GRID)[0] if c.algo == algo and c.method == method)
    return config.effective()


SHARED = {"learning_rate": 1e-3, "buffer_size": 1_000_000, "batch_size": 256, "tau": 0.05, "gamma": 0.98,
          "learning_starts": 0, "train_freq": (50, "step"), "gradient_steps": 40,
          "policy_kwargs": {"net_arch": [256, 256, 256]}}
OWN = {"td3": {"policy_delay": 2, "target_policy_noise": 0.2, "target_noise_clip": 0.5},
       "sac": {"ent_coef": "auto", "target_entropy": "auto", "target_update_interval": 1, "use_sde": False}}
NOISE = {"ddpg": 0.2, "td3": 0.2, "sac": None}
DDPG_ONLY = ("random_eps", "action_l2", "clip_return", "next_goal")


@pytest.mark.parametrize("algo", ["ddpg", "td3", "sac"])
def test_each_learner_runs_the_settings_the_grid_says_it_runs(algo):
    """The grid's comments, held against every learner's effective configuration."""
    her, dher = _effective(algo, "her"), _effective(algo, "dher")
    arguments = her["algorithm"]["arguments"]
    assert {k: arguments[k] for k in SHARED} == SHARED
    assert {k: arguments[k] for k in OWN.get(algo, {})} == OWN.get(algo, {})
    assert her["algorithm"]["noise_std"] == NOISE[algo]
    assert her["algorithm"]["n_envs"] == 2 and her["learner"] == {"goal_view": "live", "normalizer": "baselines"}
    assert her["algorithm"]["normalizer"] == {"kind": "baselines", "eps": 0.01, "clip": 5.0, "clip_obs": 200.0}
    assert all((k in arguments) == (algo == "ddpg") for k in DDPG_ONLY)  # DDPG's own additions stay DDPG's
    # both buffers of a learner share every setting but the buffer
    assert {k: v for k, v in her.items() if k != "replay"} == {k: v for k, v in dher.items() if k != "replay"}
    # and the buffers are the same under every learner (Figure 3c's)
    assert her["replay"] == _effective("ddpg", "her")["replay"]
    assert dher["replay"] == _effective("ddpg", "dher")["replay"]


def test_sacs_automatic_target_entropy_is_minus_the_action_dimension():
    """SB3 resolves target_entropy "auto" to -dim(A): -4 on Dy-Pushing's (dx, dy, dz, gripper) action."""
    from dherbench.experiment.train import build_run

    config = next(c for cell, c in expand_cells(GRID)[0] if c.algo == "sac" and c.method == "her")
    run = build_run(RunConfig.from_dict({**config.to_dict(), "hyperparameters": {"buffer_size": 1000}}))
    assert run.model.target_entropy == -float(np.prod(run.train_env.action_space.shape)) == -4.0
    assert run.model.ent_coef_optimizer is not None  # the coefficient is learned, from 1.0
    assert len(run.model.critic.q_networks) == 2
    td3 = build_run(RunConfig.from_dict({**config.to_dict(), "algo": "td3", "hyperparameters": {"buffer_size": 1000}}))
    assert (td3.model.policy_delay, td3.model.target_policy_noise, td3.model.target_noise_clip) == (2, 0.2, 0.5)
    assert len(td3.model.critic.q_networks) == 2


def test_a_variant_may_train_another_learner(tmp_path):
    """A variant's ``algo``: its own cells, with that algorithm's smoke schedule; a task the learner cannot act
    in is skipped with the reason, a bad name is a one-line error naming the choices."""
    text = ('tasks = ["dy-reaching", "dy-snake"]\nmethods = ["her"]\nseeds = 1\n[variants.sac]\nmethods = ["her"]\n'
            'algo = "{algo}"\n')
    (tmp_path / "mine.toml").write_text(text.format(algo="sac"))
    grid = load_grid(tmp_path / "mine.toml")
    cells, skipped = expand_cells(grid)
    assert [(cell.task, cell.variant, c.algo) for cell, c in cells] == [
        ("dy-reaching", None, "ddpg"), ("dy-snake", None, "dqn"), ("dy-reaching", "sac", "sac")]
    assert skipped == ["dy-snake, her with sac (variant sac): sac needs continuous actions"]
    # one learner's cells as a grid of their own are the same runs
    alone = {c.run_id for c in expand(grid.of_learner(grid.learners[0]))[0]}
    assert alone == {c.run_id for cell, c in cells if cell.variant == "sac"}
    assert {c.run_id for c in expand(grid.of_learner(None))[0]} == {c.run_id for cell, c in cells if not cell.variant}
    (tmp_path / "bad.toml").write_text(text.format(algo="ppo"))
    with pytest.raises(ValueError, match=r"bad.toml: unknown algo 'ppo'; choose one of ddpg, td3, sac, dqn$"):
        load_grid(tmp_path / "bad.toml")
    (tmp_path / "typed.toml").write_text(text.replace('"{algo}"', "3"))
    with pytest.raises(ValueError, match=r"'variants.sac.algo' must be an algorithm name"):
        load_grid(tmp_path / "typed.toml")


# --- figure, section, claim on synthetic runs -------------------------------------------------------------------


def write_run(root, method, algo, seed, curve, cpu_s=30.0):
    """A stored 50-epoch run of the learners grid as train() leaves it: config.json and a metrics row per epoch."""
    config = RunConfig("dy-pushing", method, seed=seed, velocity=0.011, algo=algo, epochs=len(curve)).resolved()
    folder = store.run_dir(root, config.run_id)
    store.write_json(folder / store.CONFIG, stored_config(config, config.effective()))
    rows = [{"run_id": config.run_id, "task": "dy-pushing", "method": method, "algo": algo, "velocity": 0.011,
             "seed": seed, "epoch": e, "episodes": (e + 1) * 100, "env_steps": (e + 1) * 5000, "updates": e,
             "train_success_rate": float(s), "test_success_rate": float(s), "test_final_success_rate": float(s),
             "test_final_distance": 0.1, "critic_loss": 0.0, "actor_loss": 0.0, "q_mean": -1.0, "dher_matches": 0,
             "dher_matches_found": 0, "dher_assembled_fraction": 0.0, "train_s": 1.0, "wall_s": 1.0, "n_envs": 2,
             "checkpoint_s": 0.0, "cpu_s": cpu_s} for e, s in enumerate(curve)]
    store.write_metrics(folder / store.METRICS, rows)
    return config.run_id


def curve(top, seed):
    rng = np.random.default_rng(seed)
    x = np.arange(1, EPOCHS + 1)
    return np.clip(top * (1 - np.exp(-x / 10)) + rng.normal(0, 0.02, EPOCHS), 0, 1)


# per learner: (HER's final level, DHER's): DDPG DHER ahead, TD3 level, SAC behind
LEVELS = {"ddpg": (0.3, 0.7), "td3": (0.5, 0.5), "sac": (0.8, 0.2)}


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    root = tmp_path_factory.mktemp("learners")
    for algo, (her, dher) in LEVELS.items():
        for seed in range(3):
            write_run(root, "her", algo, seed, curve(her, 10 * seed + 1), cpu_s=30.0 if algo == "ddpg" else 60.0)
            # TD3's DHER: HER's own curve shifted by a seed's noise only, so the two are not told apart
            write_run(root, "dher", algo, seed, curve(dher, 10 * seed + (1 if algo == "td3" else 2)) +
                      (0.0 if algo != "td3" else 0.01 * (seed - 1)), cpu_s=30.0 if algo == "ddpg" else 60.0)
    write_run(root, "her", "ddpg", 0, curve(0.9, 99)[:10])  # a 10-epoch DDPG run: another schedule, left out
    return root


def test_each_learner_is_selected_apart_and_drawn_in_its_own_panel(results):
    frame = load(results)
    data = figure_data(frame, FIGURES["learners"])
    assert [(m.method, m.variant, m.algo, len(m.run_ids)) for m in data.methods] == [
        ("her", None, "ddpg", 3), ("dher", None, "ddpg", 3), ("her", "td3", "td3", 3), ("dher", "td3", "td3", 3),
        ("her", "sac", "sac", 3), ("dher", "sac", "sac", 3)]
    runs = frame.drop_duplicates("run_id").set_index("run_id")["algo"]
    assert all(runs[r] == m.algo for m in data.methods for r in m.run_ids)  # no learner's runs in another's cell
    assert [m.legend for m in data.methods] == ["DDPG+HER", "DHER (DDPG)", "TD3+HER", "DHER (TD3)", "SAC+HER",
                                                "DHER (SAC)"]
    panels = curve_panels(data)
    assert [(title, [m.legend for m in cells]) for title, cells in panels] == [
        ("DDPG", ["DDPG+HER", "DHER (DDPG)"]), ("TD3", ["TD3+HER", "DHER (TD3)"]), ("SAC", ["SAC+HER", "DHER (SAC)"])]
    assert [panel_legend(m, "ddpg", title) for title, cells in panels for m in cells] == [
        "DDPG+HER", "DHER", "TD3+HER", "DHER", "SAC+HER", "DHER"]
    assert not data.partial and "ddpg, td3, sac" in data.selection.schedule
    assert any("DDPG: 1 run(s) at other settings" in note for note in data.notes)
    [drawn] = make_figures(results, ["learners"])
    assert drawn.path.exists() and drawn.state == ""


def test_the_section_answers_per_learner_by_the_claims_rule_with_cpu_time(results):
    frame = load(results)
    figures = {fid: figure_data(frame, spec) for fid, spec in FIGURES.items() if spec.kind == "curves"}
    section = why_learners.section(frame, figures)
    assert section.title == "Does DHER still matter with TD3 and SAC?" and why_learners.section in SECTIONS
    assert section.headline == "With DDPG, not with TD3 and SAC."
    assert "DDPG: DHER leads; TD3: DHER ties; SAC: DHER trails." in section.finding
    text = "\n".join(section.lines)
    assert "| DDPG | HER | 3 / 3 |" in text and "| 25 |" in text  # 50 epochs x 30 CPU-s: 25 CPU-minutes a run
    assert "| SAC | DHER | 3 / 3 |" in text and "| 50 |" in text
    assert "Missing" not in section.finding


def test_the_claim_tests_dher_against_her_under_each_learner(results):
    claim = next(c for c in CLAIMS if c.text.startswith("Abstract: DHER \"can be used to enhance"))
    assert [t.a + t.b for t in claim.tests] == [
        (("learners", "dher"), ("learners", "her")), (("learners", "dher", "td3"), ("learners", "her", "td3")),
        (("learners", "dher", "sac"), ("learners", "her", "sac"))]
    # the section decides with the same tests
    assert list(claim.tests) == [why_learners.learner_test(a, v, "final") for a, v in
                                 (("ddpg", None), ("td3", "td3"), ("sac", "sac"))]
    frame = load(results)
    figures = {fid: figure_data(frame, spec) for fid, spec in FIGURES.items() if spec.kind == "curves"}
    [result] = evaluate_claims(figures, (claim,))
    assert [t.verdict for t in result.tests] == ["supported", "inconclusive", "contradicted"]
    assert result.verdict == "contradicted"


def test_before_the_runs_land_the_section_names_them_and_the_command(tmp_path):
    for seed in range(3):  # Figure 3c's DDPG runs only
        write_run(tmp_path, "her", "ddpg", seed, curve(0.3, seed))
        write_run(tmp_path, "dher", "ddpg", seed, curve(0.7, 10 + seed))
    frame = load(tmp_path)
    section = why_learners.section(frame, {"learners": figure_data(frame, FIGURES["learners"])})
    assert section.headline == "Not decided yet."
    assert "DDPG: DHER leads; TD3: no data; SAC: no data." in section.finding
    assert "TD3+HER: 3 of 3 seeds missing" in section.finding and "DHER (SAC): 3 of 3 seeds missing" in section.finding
    assert "`dherbench run learners` trains them" in section.finding
    [drawn] = make_figures(tmp_path, ["learners"])
    assert drawn.state == "partial" and drawn.path.exists()

"""Where a Dy-Snake epoch ends (protocol 2), and the companion geometry as a named setting.

An epoch of a task whose episodes end on success stops after a number of
episodes. SB3 asks a callback's ``on_step`` before it stores the step, so
stopping there dropped every epoch's last transition (a terminal one), its
gradient step, and left an episode buffer's episode open across the next
epoch's reset (fixed in 0.3.0).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dherbench.environments import SNAKE_PRESETS, TASKS, get_task, make_env
from dherbench.experiment import store
from dherbench.experiment.config import RunConfig
from dherbench.experiment.train import begin_epoch, build_run, train_epoch
from dherbench.seam import sb3

LEARNING_STARTS = 120  # past the first episodes (HER buffers sample only once one has ended), inside epoch 0


@pytest.mark.parametrize("method", ["plain", "her", "dher"])
def test_every_epoch_stores_all_its_steps_and_ends_on_a_closed_terminal_episode(method):
    config = RunConfig("dy-snake", method, seed=3, epochs=3, episodes_per_epoch=4, test_episodes=1,
                       hyperparameters=(("learning_starts", LEARNING_STARTS),))
    run = build_run(config)
    buffer = run.model.replay_buffer
    for epoch in range(3):
        begin_epoch(run, epoch)
        row = train_epoch(run, epoch)
        stored = buffer.size()
        assert stored == row["env_steps"] == run.model.num_timesteps  # no step taken and left out
        assert buffer.dones[stored - 1, 0] == 1  # the epoch's last transition is its last episode's end
        assert int(buffer.dones[:stored, 0].sum()) == (epoch + 1) * config.episodes_per_epoch
        assert row["updates"] == row["env_steps"] - LEARNING_STARTS  # one gradient step per step, the last included
        if method != "plain":  # the episode buffer closed the episode: nothing in progress at the reset
            assert sb3.current_episode_starts(buffer)[0] == stored
            assert buffer.ep_length[stored - 1, 0] > 0


def test_only_dy_snake_runs_record_protocol_2():
    assert RunConfig("dy-snake", "plain").resolved().effective()["protocol"] == 2
    for task in set(TASKS) - {"dy-snake"}:
        assert RunConfig(task, "her").resolved().effective()["protocol"] == 1


def test_committed_fetch_runs_keep_their_ids_and_no_protocol_1_snake_run_is_left_in_the_reference_set():
    """The epoch-end fix (0.3.0) changed what Dy-Snake's epochs compute only: today's code gives every committed
    Fetch run the id it is stored under; the Dy-Snake runs of protocol 1 moved to benchmarks/results/."""
    root = Path(__file__).resolve().parents[1] / "results"
    folders = store.run_folders(root)
    fetch = 0
    for folder in folders:
        saved = store.read_json(folder / store.CONFIG)
        if saved["task"] == "dy-snake":
            assert saved["effective"]["protocol"] == 2, folder
        else:
            assert RunConfig.reproducing(saved).run_id == folder.name, folder
            fetch += 1
    assert fetch > 0


def test_companion_geometry_is_a_named_setting_with_the_ids_of_its_parameters():
    named = RunConfig("dy-snake", "her", env_kwargs=(("geometry", "companion"),))
    spelled = RunConfig("dy-snake", "her", env_kwargs=(("height", 20), ("n_actions", 5), ("width", 20)))
    assert named.run_id == spelled.run_id != RunConfig("dy-snake", "her").run_id
    paper_geometry = RunConfig("dy-snake", "her", env_kwargs=(("geometry", "paper"),))
    assert paper_geometry.run_id == RunConfig("dy-snake", "her").run_id
    parameters = named.resolved().effective()["task"]["parameters"]
    assert (parameters["width"], parameters["height"], parameters["n_actions"]) == (20, 20, 5)
    env = make_env("dy-snake", geometry="companion").unwrapped
    assert (env.width, env.height, env.action_space.n) == (20, 20, 5)
    assert SNAKE_PRESETS["paper"] == {k: get_task("dy-snake").parameters()[k] for k in SNAKE_PRESETS["paper"]}


@pytest.mark.parametrize("env_kwargs, message", [
    ((("geometry", "square"),), "unknown geometry 'square' for dy-snake; choose one of companion, paper"),
    ((("geometry", "companion"), ("width", 30)), "width=30 contradicts geometry=companion (width=20)"),
    ((("geometry_x", "companion"),), "geometry"),  # the unknown-parameter error names the setting
])
def test_bad_geometry_is_a_one_line_error(env_kwargs, message):
    with pytest.raises(ValueError, match=r"^[^\n]*$") as error:
        RunConfig("dy-snake", "plain", env_kwargs=env_kwargs).resolved()
    assert message in str(error.value)


def test_geometry_applies_to_the_snake_only():
    with pytest.raises(ValueError, match="unknown task parameter geometry for dy-reaching"):
        RunConfig("dy-reaching", "her", env_kwargs=(("geometry", "companion"),)).resolved()
    # a geometry that only restates parameters already given is accepted
    assert RunConfig("dy-snake", "plain", env_kwargs=(("geometry", "companion"), ("width", 20))).run_id == \
        RunConfig("dy-snake", "plain", env_kwargs=(("geometry", "companion"),)).run_id
    assert np.array_equal(make_env("dy-snake").unwrapped.observation_space["observation"].high,
                          np.array([29, 39, 29, 39, 29, 39], np.float32))


def test_migrate_names_a_protocol_1_snake_run_and_leaves_it_as_it_is(tmp_path):
    from dherbench.experiment.config import canonical, config_hash
    from dherbench.experiment.migrate import migrate_folder

    today = RunConfig("dy-snake", "plain", epochs=2).resolved()
    earlier = {**canonical(today.effective()), "protocol": 1}
    old_id = config_hash(earlier)
    folder = store.run_dir(tmp_path, old_id)
    store.write_json(folder / store.CONFIG, {"run_id": old_id, **today.to_dict(), "effective": earlier})
    store.write_metrics(folder / store.METRICS, [{"run_id": old_id, "epoch": 0}])
    (m,) = migrate_folder(tmp_path)
    assert m.action == "refused" and "protocol 1, today's for dy-snake is 2" in m.detail and folder.exists()


def test_envs_lists_the_geometry_choices():
    from typer.testing import CliRunner

    from dherbench.cli import app

    output = CliRunner().invoke(app, ["envs"]).output
    assert "geometry='companion': width=20, height=20, n_actions=5" in output
    assert "geometry='paper': width=30, height=40, n_actions=4" in output


def test_the_report_states_the_dy_snake_findings_in_figure_6s_section(tmp_path):
    from dherbench.analysis import write_report
    from dherbench.analysis.findings import FIGURE_FINDINGS

    text = write_report(tmp_path / "empty").path.read_text()
    section = text.split("## Figure 6: Dy-Snake", 1)[1].split("\n## ", 1)[0]
    assert FIGURE_FINDINGS["6"] and all(paragraph in section for paragraph in FIGURE_FINDINGS["6"])
    assert "How plain DQN's Q was found to drift" not in text.replace(section, "")
    assert "## Why Dy-Snake's DQN fails" in text.split("## Figure 6: Dy-Snake", 1)[0]  # the section it points up to

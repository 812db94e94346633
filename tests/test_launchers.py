"""The Ray and Slurm (submitit) launchers run the same runs as the local pool."""

import pytest

from dherbench.experiment.config import RunConfig
from dherbench.experiment.launchers import launch
from dherbench.experiment.runner import run_state


def _smoke_runs():
    return [RunConfig(task, method, epochs=1, episodes_per_epoch=ep, test_episodes=1, hyperparameters=hp).resolved()
            for task, method, ep, hp in [("dy-reaching", "dher", 2, ()),
                                         ("dy-snake", "her", 4, (("learning_starts", 60),))]]


def test_ray_launcher_on_a_local_two_cpu_cluster(tmp_path):
    pytest.importorskip("ray")
    runs = _smoke_runs()
    results = launch(runs, tmp_path, jobs=2, launcher="ray")
    assert sorted(r["status"] for r in results) == ["done", "done"]
    assert all(run_state(r, tmp_path).state == "done" for r in runs)
    again = launch(runs, tmp_path, jobs=2, launcher="ray")
    assert sorted(r["status"] for r in again) == ["skipped", "skipped"]


def test_slurm_launcher_through_submitit_local_executor(tmp_path):
    pytest.importorskip("submitit")
    runs = _smoke_runs()
    results = launch(runs, tmp_path, jobs=2, launcher="slurm", slurm_cluster="local")
    assert sorted(r["status"] for r in results) == ["done", "done"]
    assert all(run_state(r, tmp_path).state == "done" for r in runs)

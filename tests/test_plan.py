"""The plan's CPU estimate: added up from measured CPU time, not from wall time that other work inflated."""

from __future__ import annotations

import pytest

from dherbench.experiment import plan, store
from dherbench.experiment.config import RunConfig


def _store_run(out, config: RunConfig, epochs: int, cpu_s: float | None, wall_s: float,
               cpu_type: str | None = None, checkpoint: bool = True) -> None:
    """A run's metrics after ``epochs`` epochs; short of its end, with the checkpoint a run in progress keeps
    (unless ``checkpoint`` is False: a run whose checkpoint was lost)."""
    rows = [{"run_id": config.run_id, "task": config.task, "method": config.method, "algo": config.algo,
             "epoch": e, "episodes": (e + 1) * config.episodes_per_epoch, "cpu_s": cpu_s, "wall_s": wall_s}
            for e in range(epochs)]
    folder = store.run_dir(out, config.run_id)
    store.write_metrics(folder / store.METRICS, rows)
    (folder / store.CHECKPOINT).unlink(missing_ok=True)
    if checkpoint and epochs < config.epochs:
        (folder / store.CHECKPOINT).write_bytes(b"")  # the plan reads only that it is there
    if cpu_type is not None:  # what a real run's config.json records of the machine
        store.write_json(folder / store.CONFIG, {**config.to_dict(), "run_id": config.run_id,
                                                 "provenance": {"cpu": {"model": cpu_type}}})


def _config(method="her", seed=0, task="dy-reaching"):
    return RunConfig(task, method, seed=seed, epochs=10).resolved()


def test_speed_comes_from_cpu_time_and_ignores_wall_time(tmp_path):
    # two runs that shared a core: wall time twice the CPU time
    _store_run(tmp_path, _config(seed=0), epochs=4, cpu_s=30.0, wall_s=60.0)
    speed = plan.measured_speed(tmp_path)
    assert speed[("dy-reaching", "ddpg", "her")] == pytest.approx(0.30)
    assert speed[("dy-reaching", "ddpg")] == pytest.approx(0.30)


def test_epochs_without_cpu_time_are_left_out_and_the_fallback_applies(tmp_path):
    _store_run(tmp_path, _config(seed=0), epochs=4, cpu_s=None, wall_s=90.0)
    assert plan.measured_speed(tmp_path) == {}
    todo = _config(seed=1)
    _, _, left = plan.plan([todo], tmp_path)
    assert left == pytest.approx(10 * 100 * plan.FALLBACK_S_PER_EPISODE["ddpg"])


def test_a_method_is_planned_at_its_own_speed_where_measured_else_at_its_task_s(tmp_path):
    _store_run(tmp_path, _config("her", seed=0), epochs=10, cpu_s=20.0, wall_s=20.0)
    _store_run(tmp_path, _config("dher", seed=0), epochs=10, cpu_s=40.0, wall_s=40.0)
    speed = plan.measured_speed(tmp_path)
    assert plan.seconds_per_episode(speed, _config("dher", seed=1)) == pytest.approx(0.40)
    assert plan.seconds_per_episode(speed, _config("plain", seed=1)) == pytest.approx(0.30)  # her and dher pooled
    assert plan.seconds_per_episode(speed, _config("her", task="dy-pushing")) == plan.FALLBACK_S_PER_EPISODE["ddpg"]


def test_a_run_is_planned_from_the_runs_made_on_its_cpu_type_where_there_are_any(tmp_path, monkeypatch):
    _store_run(tmp_path, _config("her", seed=0), epochs=10, cpu_s=20.0, wall_s=20.0, cpu_type="fast cpu")
    _store_run(tmp_path, _config("her", seed=1), epochs=10, cpu_s=40.0, wall_s=40.0, cpu_type="slow cpu")
    _store_run(tmp_path, _config("dher", seed=0), epochs=10, cpu_s=60.0, wall_s=60.0, cpu_type="slow cpu")
    speed = plan.measured_speed(tmp_path)
    her, dher = _config("her", seed=2), _config("dher", seed=1)
    assert plan.seconds_per_episode(speed, her, "fast cpu") == pytest.approx(0.20)
    assert plan.seconds_per_episode(speed, her, "slow cpu") == pytest.approx(0.40)
    assert plan.seconds_per_episode(speed, dher, "fast cpu") == pytest.approx(0.20)  # this CPU's DDPG runs
    assert plan.seconds_per_episode(speed, dher, "another cpu") == pytest.approx(0.60)  # every CPU's DHER runs
    assert plan.seconds_per_episode(speed, her, None) == pytest.approx(0.30)
    monkeypatch.setattr(plan, "cpu_model", lambda: "fast cpu")  # --dry-run plans on the machine it runs on
    assert plan.plan([her], tmp_path)[2] == pytest.approx(10 * 100 * 0.20)


def test_the_plan_counts_only_the_epochs_a_run_has_left(tmp_path):
    partial = _config(seed=0)
    _store_run(tmp_path, partial, epochs=4, cpu_s=30.0, wall_s=30.0)
    states, counts, left = plan.plan([partial, _config(seed=1)], tmp_path)
    assert [s.epochs_done for s in states] == [4, 0] and counts["partial"] == 1
    assert left == pytest.approx((6 + 10) * 100 * 0.30)


def test_a_partial_run_whose_checkpoint_was_lost_is_planned_from_epoch_0(tmp_path):
    # the metrics of a run cut off on another machine, committed without its checkpoint: a resume starts again
    lost, kept = _config(seed=0), _config(seed=1)
    _store_run(tmp_path, lost, epochs=4, cpu_s=30.0, wall_s=30.0, checkpoint=False)
    _store_run(tmp_path, kept, epochs=4, cpu_s=30.0, wall_s=30.0)
    states, counts, left = plan.plan([lost, kept], tmp_path)
    assert [(s.state, s.epochs_done, s.resumable) for s in states] == [("partial", 4, 0), ("partial", 4, 4)]
    assert left == pytest.approx((10 + 6) * 100 * 0.30)


def test_the_eta_of_a_run_trained_again_from_epoch_0_counts_its_new_epochs(tmp_path):
    run = _config(seed=0)
    _store_run(tmp_path, run, epochs=4, cpu_s=30.0, wall_s=30.0, checkpoint=False)
    clock = _Clock()
    pace = plan.Pace([run], tmp_path, jobs=1, clock=clock)
    pace.REFRESH_S = 0.0
    clock.now = 60.0
    _store_run(tmp_path, run, epochs=2, cpu_s=30.0, wall_s=30.0)  # trained again: 2 epochs in 60 s, 8 left
    assert pace.minutes_left({}) == (pytest.approx(4.0), True)


def test_status_cpu_time_is_the_recorded_cpu_time(tmp_path):
    config = _config()
    _store_run(tmp_path, config, epochs=3, cpu_s=25.0, wall_s=80.0)
    assert store.metrics_summary(store.run_dir(tmp_path, config.run_id) / store.METRICS) == (3, 75.0)


class _Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_the_eta_follows_finished_epochs_not_finished_runs(tmp_path):
    # a run resumed at epoch 8 of 10 finishes first: half the runs done, a sixth of the work
    resumed, fresh = _config(seed=0), _config(seed=1)
    _store_run(tmp_path, resumed, epochs=8, cpu_s=30.0, wall_s=30.0)
    clock = _Clock()
    pace = plan.Pace([resumed, fresh], tmp_path, jobs=2, clock=clock)
    assert pace.minutes_left({}) == (pytest.approx((2 + 10) * 30.0 / 2 / 60), False)  # nothing finished yet
    clock.now = 60.0
    _store_run(tmp_path, resumed, epochs=10, cpu_s=30.0, wall_s=30.0)
    _store_run(tmp_path, fresh, epochs=2, cpu_s=30.0, wall_s=30.0)
    # 4 epochs in 60 s; 8 epochs left: 120 s
    assert pace.minutes_left({resumed.run_id: "done"}) == (pytest.approx(2.0), True)


def test_the_eta_keeps_counting_between_finishes_and_drops_a_failed_runs_work(tmp_path):
    first, second = _config(seed=0), _config(seed=1)
    clock = _Clock()
    pace = plan.Pace([first, second], tmp_path, jobs=1, clock=clock)
    pace.REFRESH_S = 0.0
    clock.now = 100.0
    _store_run(tmp_path, first, epochs=5, cpu_s=30.0, wall_s=30.0)
    assert pace.minutes_left({}) == (pytest.approx(100 * 15 / 5 / 60), True)
    clock.now = 120.0
    _store_run(tmp_path, first, epochs=6, cpu_s=30.0, wall_s=30.0)  # failed after epoch 6: its 4 never run
    assert pace.minutes_left({first.run_id: "failed"}) == (pytest.approx(120 * 10 / 6 / 60), True)


def test_a_run_is_planned_from_the_runs_of_todays_speed_revision_where_there_are_any(tmp_path, monkeypatch):
    """After a change that makes runs cheaper (``provenance.SPEED_REVISION``), the first faster runs decide the
    plan on their CPU type; runs of older revisions still count where there are none."""
    from dherbench.experiment.provenance import SPEED_REVISION

    def store_with_revision(config, cpu_s, revision):
        _store_run(tmp_path, config, epochs=10, cpu_s=cpu_s, wall_s=cpu_s, cpu_type="this cpu")
        path = store.run_dir(tmp_path, config.run_id) / store.CONFIG
        saved = store.read_json(path)
        if revision is not None:
            saved["provenance"]["speed_revision"] = revision
        store.write_json(path, saved)

    store_with_revision(_config("her", seed=0), 40.0, None)  # recorded before revisions were: revision 1
    store_with_revision(_config("her", seed=1), 40.0, 1)
    store_with_revision(_config("her", seed=2), 20.0, SPEED_REVISION)
    store_with_revision(_config("dher", seed=0), 60.0, 1)
    speed = plan.measured_speed(tmp_path)
    assert plan.seconds_per_episode(speed, _config("her", seed=3), "this cpu") == pytest.approx(0.20)
    assert plan.seconds_per_episode(speed, _config("dher", seed=1), "this cpu") == pytest.approx(0.20)  # task's
    assert plan.seconds_per_episode(speed, _config("her", seed=3), "this cpu", revision=1) == pytest.approx(0.40)
    assert plan.seconds_per_episode(speed, _config("her", seed=3), "other cpu") == pytest.approx(100 / 3 / 100)
    monkeypatch.setattr(plan, "cpu_model", lambda: "this cpu")
    assert plan.plan([_config("plain", seed=0)], tmp_path)[2] == pytest.approx(10 * 100 * 0.20)


def test_every_new_run_records_the_speed_revision_of_its_code():
    from dherbench.experiment.provenance import SPEED_REVISION, provenance, recorded_speed_revision

    assert recorded_speed_revision({"provenance": provenance()}) == SPEED_REVISION >= 2
    assert recorded_speed_revision({"provenance": {}}) == recorded_speed_revision({}) == 1

"""flush_subnormals: subnormals flushed inside optimiser steps only, the same parameters, off by default."""

import pandas as pd
import pytest
import torch as th
from typer.testing import CliRunner

from dherbench.baselines.flat_adam import FlatAdam
from dherbench.baselines.subnormals import count_subnormals, flush_subnormals_in_steps
from dherbench.cli import app
from dherbench.experiment import store
from dherbench.experiment.config import RunConfig
from dherbench.experiment.train import build_run, train

TINY = th.finfo(th.float32).tiny  # the smallest normal float32, 2**-126


def _flushing() -> bool:
    """Whether this thread flushes subnormals now: a subnormal times one reads as zero."""
    return float(th.tensor([TINY / 8]) * 1.0) == 0.0


def test_count_subnormals():
    values = th.tensor([0.0, TINY, TINY / 2, -TINY / 4, 1e-3, -1.0])
    assert count_subnormals(values) == 2


def test_the_flush_is_on_inside_each_step_and_off_after_it():
    seen = []

    class Recording(th.optim.SGD):
        def step(self, closure=None):
            seen.append(_flushing())
            return super().step(closure)

    weight = th.nn.Parameter(th.ones(3))
    optimizer = Recording([weight], lr=0.1)
    assert not _flushing()
    optimizer.step()
    assert seen == [False] and not _flushing()  # no hooks: nothing changes
    flush_subnormals_in_steps(optimizer)
    for _ in range(2):
        weight.grad = th.ones(3)
        optimizer.step()
    assert seen == [False, True, True] and not _flushing()


def _network(seed):
    th.manual_seed(seed)
    return th.nn.Sequential(th.nn.Linear(8, 64), th.nn.ReLU(), th.nn.Linear(64, 64), th.nn.ReLU(), th.nn.Linear(64, 2))


def test_flushed_flat_adam_steps_give_the_same_parameters_with_subnormal_moments():
    """A late run's state: a block of units whose gradient is zero, their moments decaying through the
    subnormal range, beside units that keep learning (and a unit that revives with a small gradient)."""
    nets = [_network(0), _network(0)]
    optimizers = [FlatAdam(net.parameters(), lr=1e-3) for net in nets]
    flush_subnormals_in_steps(optimizers[1])
    generator = th.Generator().manual_seed(1)
    dead = slice(0, 4000)
    for opt in optimizers:  # both start from the same planted moments, 1e-36 .. 1e-41 in the dead block
        opt._exp_avg[dead] = th.logspace(-36, -41, 4000) * th.sign(th.randn(4000, generator=th.Generator()))
        opt._exp_avg_sq[dead] = th.logspace(-34, -44, 4000)
        opt._step.fill_(5000.0)
    for step in range(300):
        x = th.randn(32, 8, generator=generator)
        grads = []
        for net, opt in zip(nets, optimizers):
            opt.zero_grad()
            net(x).pow(2).mean().backward()
            opt._grad[dead] = 0.0
            if step == 200:
                opt._grad[dead.start] = 1e-20  # one dead unit revives with a tiny gradient
            grads.append(opt._grad.clone())
            opt.step()
        assert th.equal(*grads)
        for a, b in zip(nets[0].parameters(), nets[1].parameters()):
            assert th.equal(a, b), step
    assert count_subnormals(optimizers[0]._exp_avg) + count_subnormals(optimizers[0]._exp_avg_sq) > 1000
    assert count_subnormals(optimizers[1]._exp_avg) == count_subnormals(optimizers[1]._exp_avg_sq) == 0


@pytest.mark.parametrize("task, algo, names", [("dy-reaching", "ddpg", ["actor", "critic"]),
                                               ("dy-reaching", "sac", ["actor", "critic", "ent_coef"]),
                                               ("dy-snake", "dqn", ["policy"])])
def test_every_optimiser_of_the_model_flushes_when_asked_and_none_by_default(task, algo, names):
    def hooked(model):
        return [bool(o._optimizer_step_pre_hooks) and bool(o._optimizer_step_post_hooks) for o in model.optimizers()]

    default = build_run(RunConfig(task, "her", algo=algo, epochs=1, episodes_per_epoch=2, test_episodes=1)).model
    asked = build_run(RunConfig(task, "her", algo=algo, epochs=1, episodes_per_epoch=2, test_episodes=1,
                                hyperparameters=(("flush_subnormals", True),))).model
    assert len(asked.optimizers()) == len(names) and all(hooked(asked))
    assert not any(hooked(default)) and len(default.optimizers()) == len(names)


@pytest.mark.parametrize("task, method", [("dy-reaching", "dher"), ("dy-snake", "plain")])
def test_a_short_run_learns_the_same_metrics_with_the_flush(task, method, tmp_path):
    hp = (("learning_starts", 60),) if task == "dy-snake" else ()
    rows = {}
    for flush in (False, True):
        config = RunConfig(task, method, epochs=2, episodes_per_epoch=4, test_episodes=2,
                           hyperparameters=hp + ((("flush_subnormals", True),) if flush else ()))
        rows[flush] = [{k: v for k, v in r.items() if k not in store.TIMING_COLUMNS + ("run_id",)}
                       for r in train(config, out=tmp_path / str(flush))]
    assert pd.DataFrame(rows[True]).equals(pd.DataFrame(rows[False])) and rows[True][-1]["updates"] > 0


def test_the_setting_is_recorded_and_in_the_run_id_only_when_on():
    default = RunConfig("dy-reaching", "her").resolved()
    assert default.effective()["algorithm"]["arguments"]["flush_subnormals"] is False
    assert default.run_id == "8d111654233c"  # the id of before the setting existed
    assert RunConfig("dy-snake", "plain").resolved().run_id == "791a32f3ebe0"
    assert RunConfig("dy-reaching", "her", hyperparameters=(("flush_subnormals", False),)).resolved() == default
    flushed = RunConfig("dy-reaching", "her", hyperparameters=(("flush_subnormals", True),)).resolved()
    assert flushed.run_id != default.run_id


def test_a_value_that_is_not_true_or_false_is_a_one_line_error(tmp_path):
    with pytest.raises(ValueError, match="flush_subnormals is true or false, not 'yes'"):
        RunConfig("dy-reaching", "her", hyperparameters=(("flush_subnormals", "yes"),)).resolved()
    result = CliRunner().invoke(app, ["train", "--hp", "flush_subnormals=yes", "--results", str(tmp_path)])
    assert result.exit_code == 2 and "flush_subnormals is true or false, not 'yes'" in result.output
    assert not (tmp_path / "runs").exists()


def test_the_command_line_reads_true_and_false_as_a_grid_file_does():
    from dherbench.cli import _parse_overrides

    assert _parse_overrides(["flush_subnormals=true", "clip_return=False", "batch_size=256", "x=yes"], "--hp") == (
        ("batch_size", 256), ("clip_return", False), ("flush_subnormals", True), ("x", "yes"))

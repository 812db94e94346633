"""Stopping work: Ctrl-C and SIGTERM end a grid within seconds, and no worker outlives its owner.

Each test runs the real command line in its own process group, with SIGINT
and SIGTERM as a shell gives a foreground job whatever started the tests
(``processes.start_dherbench``), on a grid slow enough (6 runs x 30 epochs)
that "it went on training" cannot pass for "it stopped".
"""

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from processes import SLOW_GRID, process_group, start_dherbench, start_foreground

from dherbench.experiment import store

EXIT_WITHIN_S = 15.0


def _start(tmp_path, *args):
    return start_dherbench(tmp_path, *args, text=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def _start_grid(tmp_path):
    (tmp_path / "slow.toml").write_text(SLOW_GRID)
    return _start(tmp_path, "run", "slow.toml", "--jobs", "2", "--results", "r")


def _wait_for(predicate, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}")


def _first_checkpoint(root: Path) -> bool:
    """An epoch is finished and stored: its checkpoint, then its metrics (train writes them in that order)."""
    return any((root / "r" / "runs").glob(f"*/{store.METRICS}"))


def _signal_mask(pid: int, field: str) -> int:
    """A signal bit mask of /proc/PID/status (SigIgn: ignored, SigBlk: blocked); bit n-1 is signal n."""
    line = next(line for line in Path(f"/proc/{pid}/status").read_text().splitlines() if line.startswith(field + ":"))
    return int(line.split()[1], 16)


def test_a_signalled_child_can_be_interrupted_even_when_the_tests_were_started_with_sigint_ignored():
    """As under `nohup`, a CI runner or a batch job: the child must not inherit the ignored SIGINT."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})
    try:
        child = start_foreground(["sleep", "30"])
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
        signal.signal(signal.SIGINT, previous)
    try:
        bits = 1 << (signal.SIGINT - 1) | 1 << (signal.SIGTERM - 1)
        assert _signal_mask(child.pid, "SigIgn") & bits == 0 and _signal_mask(child.pid, "SigBlk") & bits == 0
        os.killpg(child.pid, signal.SIGINT)
        assert child.wait(10) == -signal.SIGINT
    finally:
        child.kill()
        child.wait()


def _stop_group(proc):
    """Clean up whatever a failing test left behind (only this test's own process group)."""
    for pid in process_group(proc.pid):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


@pytest.fixture()
def grid_process(tmp_path):
    proc = _start_grid(tmp_path)
    try:
        _wait_for(lambda: _first_checkpoint(tmp_path), 180, "the first checkpoint")
        yield proc
    finally:
        _stop_group(proc)


@pytest.mark.parametrize("signum, to_group, code", [(signal.SIGINT, True, 130), (signal.SIGTERM, False, 143)])
def test_ctrl_c_or_sigterm_stops_a_grid_within_seconds_and_says_what_resumes(tmp_path, grid_process, signum,
                                                                              to_group, code):
    proc = grid_process
    start = time.monotonic()
    if to_group:  # Ctrl-C in a terminal: the whole foreground group gets SIGINT
        os.killpg(proc.pid, signum)
    else:  # a scheduler or `kill`: only the owner
        os.kill(proc.pid, signum)
    out, _ = proc.communicate(timeout=EXIT_WITHIN_S + 30)
    elapsed = time.monotonic() - start
    assert elapsed < EXIT_WITHIN_S, f"took {elapsed:.1f} s to stop"
    assert proc.returncode == code, out
    assert f"stopped by {signal.Signals(signum).name}" in out and "resumable from their last finished epoch" in out
    assert "Traceback" not in out, out
    _wait_for(lambda: not process_group(proc.pid), 5, "the workers to exit")
    runs = tmp_path / "r" / "runs"
    assert len(list(runs.glob("*/metrics.parquet"))) < 6  # the queued runs were not trained
    assert not list(runs.glob("*/.*.tmp"))  # nothing half-written left behind


def test_workers_die_with_a_killed_owner(tmp_path, grid_process):
    proc = grid_process
    workers = [pid for pid in process_group(proc.pid) if pid != proc.pid]
    assert workers
    proc.kill()  # SIGKILL, as the OOM killer would
    proc.wait(10)
    _wait_for(lambda: not process_group(proc.pid), 10, f"orphaned workers {workers} to exit")


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_ctrl_c_or_sigterm_during_train_says_it_resumes_and_the_rerun_says_from_where(tmp_path, signum, code):
    args = ("train", "--task", "dy-reaching", "--method", "her", "--epochs", "30", "--episodes-per-epoch", "4",
            "--test-episodes", "1", "--results", "r")
    proc = _start(tmp_path, *args)
    try:
        _wait_for(lambda: _first_checkpoint(tmp_path), 180, "the first checkpoint")
        os.killpg(proc.pid, signum)
        out, _ = proc.communicate(timeout=30)
    finally:
        _stop_group(proc)
    assert proc.returncode == code, out
    assert "is resumable" in out and "resumes it from epoch" in out and "Traceback" not in out, out

    again = _start(tmp_path, *args)
    try:
        lines = []
        for line in again.stdout:
            lines.append(line)
            if line.startswith("resuming from epoch"):
                break
        os.killpg(again.pid, signal.SIGINT)
        rest, _ = again.communicate(timeout=30)
    finally:
        _stop_group(again)
    assert any(line.startswith("resuming from epoch ") and "already done" in line for line in lines), lines


def test_a_signal_just_after_an_epochs_checkpoint_says_the_epoch_that_resume_starts_from(tmp_path, monkeypatch):
    """train stores an epoch's checkpoint, then its metrics: a signal between the two leaves the checkpoint ahead,
    and resume reads the checkpoint."""
    from typer.testing import CliRunner

    from dherbench.cli import app
    from dherbench.experiment import checkpoint

    save = checkpoint.save

    def save_then_interrupt(*args, **kwargs):
        save(*args, **kwargs)
        raise KeyboardInterrupt  # Ctrl-C, just after the checkpoint of epoch 0 is written

    args = ["train", "--task", "dy-snake", "--method", "plain", "--epochs", "2", "--episodes-per-epoch", "2",
            "--test-episodes", "1", "--results", str(tmp_path)]
    monkeypatch.setattr(checkpoint, "save", save_then_interrupt)
    interrupted = CliRunner().invoke(app, args)
    assert interrupted.exit_code == 130, interrupted.output
    assert "is resumable, 1 of 2 epochs stored; the same command resumes it from epoch 1" in interrupted.output
    monkeypatch.undo()
    again = CliRunner().invoke(app, args)
    assert again.exit_code == 0, again.output
    assert "resuming from epoch 1 (1 of 2 epochs already done)" in again.output
    assert [line.split()[1] for line in again.output.splitlines() if line.startswith("epoch ")] == ["1"]


def test_a_worker_killed_under_a_run_stops_the_grid_in_one_line(tmp_path, grid_process):
    proc = grid_process
    worker = next(pid for pid in process_group(proc.pid) if pid != proc.pid and "spawn_main" in
                  Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace"))
    os.kill(worker, signal.SIGKILL)  # as the OOM killer would
    out, _ = proc.communicate(timeout=EXIT_WITHIN_S + 30)
    assert proc.returncode == 1, out
    assert "a worker process died" in out and "the same command resumes" in out and "Traceback" not in out, out
    _wait_for(lambda: not process_group(proc.pid), 10, "the other workers to exit")

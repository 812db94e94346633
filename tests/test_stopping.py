"""Stopping work: Ctrl-C and SIGTERM end a grid within seconds, and no worker outlives its owner.

Each test runs the real command line in its own process group, as a shell
would, on a grid slow enough (6 runs x 30 epochs) that "it went on training"
cannot pass for "it stopped".
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dherbench.experiment import store

REPO = Path(__file__).resolve().parents[1]
GRID = """tasks = ["dy-reaching"]
methods = ["plain", "her", "dher"]
velocities = [0.011]
seeds = 2
[schedule]
epochs = 30
episodes_per_epoch = 4
test_episodes = 1
"""
EXIT_WITHIN_S = 15.0


def _env():
    return dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""), MUJOCO_GL="egl")


def _start(tmp_path, *args):
    return subprocess.Popen([sys.executable, "-m", "dherbench", *args], cwd=tmp_path, env=_env(), text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)


def _start_grid(tmp_path):
    (tmp_path / "slow.toml").write_text(GRID)
    return _start(tmp_path, "run", "slow.toml", "--jobs", "2", "--results", "r")


def _group(pgid: int) -> list[int]:
    """Live processes of a process group (zombies excluded), from /proc."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            pids.append(int(stat.parent.name))
    return pids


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


def _stop_group(proc):
    """Clean up whatever a failing test left behind (only this test's own process group)."""
    for pid in _group(proc.pid):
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
    _wait_for(lambda: not _group(proc.pid), 5, "the workers to exit")
    runs = tmp_path / "r" / "runs"
    assert len(list(runs.glob("*/metrics.parquet"))) < 6  # the queued runs were not trained
    assert not list(runs.glob("*/.*.tmp"))  # nothing half-written left behind


def test_workers_die_with_a_killed_owner(tmp_path, grid_process):
    proc = grid_process
    workers = [pid for pid in _group(proc.pid) if pid != proc.pid]
    assert workers
    proc.kill()  # SIGKILL, as the OOM killer would
    proc.wait(10)
    _wait_for(lambda: not _group(proc.pid), 10, f"orphaned workers {workers} to exit")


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


def test_a_worker_killed_under_a_run_stops_the_grid_in_one_line(tmp_path, grid_process):
    proc = grid_process
    worker = next(pid for pid in _group(proc.pid) if pid != proc.pid and "spawn_main" in
                  Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace"))
    os.kill(worker, signal.SIGKILL)  # as the OOM killer would
    out, _ = proc.communicate(timeout=EXIT_WITHIN_S + 30)
    assert proc.returncode == 1, out
    assert "a worker process died" in out and "the same command resumes" in out and "Traceback" not in out, out
    _wait_for(lambda: not _group(proc.pid), 10, "the other workers to exit")

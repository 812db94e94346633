"""What a local pool's worker does so that it never outlives, or outruns, its owner.

A worker ignores Ctrl-C (the terminal sends SIGINT to the whole process
group; the owner decides what happens), unwinds cleanly on SIGTERM (locks
released, half-written temporary files removed; the last finished epoch's
checkpoint is already on disk) and then exits at once instead of taking the
next queued run. On Linux it also asks the kernel for that SIGTERM when its
owner dies, even by SIGKILL or the OOM killer, so no worker is left training
under PID 1.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
STOPPED_EXIT = 128 + signal.SIGTERM


class Stopped(SystemExit):
    """Raised in a worker by SIGTERM; a SystemExit so that an idle worker exits quietly."""

    def __init__(self) -> None:
        super().__init__(STOPPED_EXIT)


def _raise_stopped(signum, frame) -> None:
    raise Stopped()


def die_with_parent(parent_pid: int) -> None:
    """SIGTERM this process when its parent dies (Linux); exit now if the parent is already gone."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        except (OSError, AttributeError):  # no prctl: the parent-pid check below still covers startup
            pass
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(STOPPED_EXIT)


def init_worker(parent_pid: int) -> None:
    """A process pool's initializer (see the module docstring)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _raise_stopped)
    die_with_parent(parent_pid)


def run_in_worker(*args, **kwargs) -> dict:
    """``runner.run_one`` in a pool worker; on SIGTERM, unwind its ``finally`` blocks, then exit."""
    from .runner import run_one

    try:
        return run_one(*args, **kwargs)
    except Stopped:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(STOPPED_EXIT)  # not back to the pool's loop: it would start the next queued run

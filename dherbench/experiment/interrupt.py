"""Stopping a grid on Ctrl-C or SIGTERM: the owner's side.

The first SIGINT or SIGTERM only sets a flag; the launcher's wait loop sees it
within a fraction of a second, stops scheduling, stops the runs in flight
(each resumes from its last finished epoch) and raises ``Interrupted``, which
the command line turns into one line and a non-zero exit. A second signal
while that happens is absorbed rather than breaking the shutdown halfway.
"""

from __future__ import annotations

import contextlib
import signal
import threading

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(Exception):
    """The grid was stopped by a signal; ``results`` holds the runs that finished before it."""

    def __init__(self, signum: int, results: list[dict]):
        self.signum = signum
        self.results = results
        super().__init__(f"stopped by {signal.Signals(signum).name}")

    @property
    def exit_code(self) -> int:
        return 128 + self.signum  # the shell's convention: 130 for SIGINT, 143 for SIGTERM


class WorkerLost(Exception):
    """A worker died under a run (the OOM killer, a stray SIGKILL): the pool is broken, so the grid stops.

    Runs in flight resume from their last finished epoch, like after Ctrl-C.
    """

    exit_code = 1

    def __init__(self, results: list[dict]):
        self.results = results
        super().__init__("a worker process died")


class StopFlag:
    """Which stop signal arrived first (None: none yet)."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __bool__(self) -> bool:
        return self.signum is not None

    def set(self, signum, frame=None) -> None:
        if self.signum is None:
            self.signum = signum

    def raise_if_set(self, results: list[dict]) -> None:
        if self.signum is not None:
            raise Interrupted(self.signum, results)


@contextlib.contextmanager
def stop_signals():
    """Catch SIGINT and SIGTERM into a ``StopFlag`` for the duration (main thread only; elsewhere a dummy)."""
    flag = StopFlag()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return
    previous = {s: signal.signal(s, flag.set) for s in STOP_SIGNALS}
    try:
        yield flag
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


@contextlib.contextmanager
def sigint_ignored():
    """SIGINT ignored while child processes are started: they inherit SIG_IGN through exec.

    Python leaves an ignored SIGINT alone at start-up, so a Ctrl-C that comes
    while a worker imports torch does not print a KeyboardInterrupt traceback.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class Terminated(KeyboardInterrupt):
    """SIGTERM, unwinding like Ctrl-C; exit status 143 rather than 130."""

    exit_code = 128 + signal.SIGTERM


def _raise_interrupt(signum, frame) -> None:
    raise Terminated


@contextlib.contextmanager
def sigterm_as_interrupt():
    """SIGTERM handled like Ctrl-C (one training run in this process: it unwinds and says what is kept)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)

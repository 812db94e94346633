"""`dherbench` as a shell's foreground job, for the tests and benchmarks that signal it.

A process started in the background of a non-interactive shell (a CI runner,
``nohup``, a batch job) inherits SIGINT ignored, which is POSIX, and ``exec``
keeps an ignored signal ignored (a blocked one stays blocked). A child that is
to be sent Ctrl-C therefore gets its dispositions here, as a shell gives a
foreground job, whatever started the tests: SIGINT and SIGTERM at their
defaults and unblocked, in a session (and process group) of its own, so that
the whole group can be signalled without touching the test runner.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FOREGROUND_SIGNALS = (signal.SIGINT, signal.SIGTERM)
# 6 runs x 30 epochs: slow enough that "it went on training" cannot pass for "it stopped"
SLOW_GRID = """tasks = ["dy-reaching"]
methods = ["plain", "her", "dher"]
velocities = [0.011]
seeds = 2
[schedule]
epochs = 30
episodes_per_epoch = 4
test_episodes = 1
"""


def _foreground_dispositions() -> None:
    """In the child, before exec: the signals a test sends, at their defaults and unblocked."""
    for signum in FOREGROUND_SIGNALS:
        signal.signal(signum, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, FOREGROUND_SIGNALS)


def start_foreground(argv: list[str], **popen_kwargs) -> subprocess.Popen:
    """``subprocess.Popen(argv)`` as a foreground job in a session of its own (its pid is its group's id)."""
    return subprocess.Popen(argv, start_new_session=True, preexec_fn=_foreground_dispositions, **popen_kwargs)


def start_dherbench(cwd: Path, *args: str, **popen_kwargs) -> subprocess.Popen:
    """``python -m dherbench ARGS`` in ``cwd``, this checkout first on the path, as a foreground job."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, (str(REPO), os.environ.get("PYTHONPATH")))),
               MUJOCO_GL="egl")
    return start_foreground([sys.executable, "-m", "dherbench", *args], cwd=cwd, env=env, **popen_kwargs)


def process_group(pgid: int) -> list[int]:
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

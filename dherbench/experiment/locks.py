"""Asking whether a run's lock is held without writing anything.

``filelock`` opens a lock file read-write (creating it), which fails on
read-only storage; ``status`` only needs to know whether another process
holds the lock. A shared ``flock`` on a read-only descriptor answers that:
it conflicts with the trainer's exclusive lock and needs no write access.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path


def is_held(path: str | Path) -> bool:
    """True if some process holds an exclusive flock on ``path`` (False if there is no such file)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)  # closing drops the shared lock if we took it
    return False

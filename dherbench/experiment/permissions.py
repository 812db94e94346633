"""The mode a new stored file gets: what the umask allows, as for any file a program creates.

``tempfile.mkstemp`` (behind every atomic write) creates 0600 files whatever
the umask, which would make results on shared storage unreadable to
colleagues; the store sets ``0666 & ~umask`` instead.
"""

from __future__ import annotations

import os
import threading

_LOCK = threading.Lock()


def current_umask() -> int:
    """The process umask, read from /proc on Linux (no change, even for a moment), else set and restored."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    with _LOCK:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def file_mode() -> int:
    return 0o666 & ~current_umask()

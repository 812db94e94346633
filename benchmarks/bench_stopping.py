"""How fast `dherbench run` stops: Ctrl-C / SIGTERM to exit, and SIGKILL of the owner to its workers' exit.

Each trial starts a 6-run grid (Dy-Reaching, 2 workers) in a scratch folder,
as a shell's foreground job whatever started the benchmark (``tests/processes.py``),
waits for the first checkpoint, sends the signal and times until the owner
has exited (and, for SIGKILL, until no process of its group is left).

    python benchmarks/bench_stopping.py [--trials 3]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # processes.py, shared with the tests
from processes import SLOW_GRID, process_group, start_dherbench


def trial(signum: int, to_group: bool) -> tuple[float, int]:
    with tempfile.TemporaryDirectory() as scratch:
        root = Path(scratch)
        (root / "g.toml").write_text(SLOW_GRID)
        proc = start_dherbench(root, "run", "g.toml", "--jobs", "2", "--results", "r", stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
        while not list((root / "r" / "runs").glob("*/checkpoint.pkl")):
            time.sleep(0.1)
        start = time.monotonic()
        (os.killpg if to_group else os.kill)(proc.pid, signum)
        proc.wait()
        while process_group(proc.pid):
            time.sleep(0.05)
        return time.monotonic() - start, proc.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=3)
    args = parser.parse_args()
    for label, signum, to_group in (("Ctrl-C (SIGINT to the group)", signal.SIGINT, True),
                                    ("SIGTERM to the owner", signal.SIGTERM, False),
                                    ("SIGKILL of the owner", signal.SIGKILL, False)):
        times, codes = zip(*(trial(signum, to_group) for _ in range(args.trials)))
        print(f"{label}: every process gone after {min(times):.1f} .. {max(times):.1f} s "
              f"({args.trials} trials), exit status {sorted(set(codes))}")


if __name__ == "__main__":
    main()

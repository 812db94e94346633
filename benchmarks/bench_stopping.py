"""How fast `dherbench run` stops: Ctrl-C / SIGTERM to exit, and SIGKILL of the owner to its workers' exit.

Each trial starts a 6-run grid (Dy-Reaching, 2 workers) in a scratch folder,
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


def group(pgid: int) -> list[int]:
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            pids.append(int(stat.parent.name))
    return pids


def trial(signum: int, to_group: bool) -> tuple[float, int]:
    with tempfile.TemporaryDirectory() as scratch:
        root = Path(scratch)
        (root / "g.toml").write_text(GRID)
        env = dict(os.environ, PYTHONPATH=str(REPO), MUJOCO_GL="egl")
        proc = subprocess.Popen([sys.executable, "-m", "dherbench", "run", "g.toml", "--jobs", "2", "--results", "r"],
                                cwd=root, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
        while not list((root / "r" / "runs").glob("*/checkpoint.pkl")):
            time.sleep(0.1)
        start = time.monotonic()
        (os.killpg if to_group else os.kill)(proc.pid, signum)
        proc.wait()
        while group(proc.pid):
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

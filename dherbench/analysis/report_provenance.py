"""What made a report: the package versions, the CPU types that made its runs, and the analysis code's commit.

The report is a function of the stored runs and the code: the commit named is the last one that changed the
analysis code or the grids, not the checkout's head, so committing a run does not change what a report of the
same runs says.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pandas as pd

from ..experiment import provenance

# The report names the packages that made the runs (provenance's list) and those that made the report itself.
PACKAGES = (*provenance.PACKAGES, "pandas", "pyarrow", "matplotlib")


def versions() -> dict[str, str]:
    return {name: provenance.package_version(name) or "not installed" for name in PACKAGES}


def cpu_types(frame: pd.DataFrame) -> list[tuple[str, int]]:
    """(CPU type, number of runs) over the stored runs, most runs first: a run's bits are reproducible on its own
    CPU type only (torch picks its float kernels by CPU). Runs written before provenance named the CPU (0.3.0)
    count as "not recorded"."""
    if frame.empty:
        return []
    counts: dict[str, int] = {}
    for config in frame.drop_duplicates("run_id")["config"]:
        cpu = (config.get("provenance") or {}).get("cpu") or {}
        name = (f"{cpu.get('model') or 'unknown model'}, torch kernels {cpu.get('torch_capability') or 'unknown'}"
                if cpu else "not recorded (written before 0.3.0)")
        counts[name] = counts.get(name, 0) + 1
    return sorted(counts.items(), key=lambda item: (-item[1], item[0]))


ANALYSIS_PATHS = ("dherbench/analysis", "dherbench/sweeps", "dherbench/baselines/methods.py",
                  "dherbench/environments/registry.py")  # the code a report is a function of (besides the runs)


def git_commit() -> str:
    """The last commit that changed the analysis code or the grids (not HEAD: committing a run does not change
    what a report of the same runs says), and whether the code has uncommitted changes."""
    root = Path(__file__).resolve().parents[2]
    if not (root / "pyproject.toml").is_file():  # an installed package: any repository around it is not ours
        return "unknown (an installed package, not a checkout)"
    try:
        sha = subprocess.run(["git", "log", "-1", "--format=%H", "--", *ANALYSIS_PATHS], cwd=root,
                             capture_output=True, text=True, timeout=10)
        if sha.returncode != 0 or not sha.stdout.strip():
            return "unknown (not a git checkout)"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", "dherbench", "sweeps",
                                "pyproject.toml"], cwd=root, capture_output=True, text=True, timeout=10)
        note = " (with uncommitted changes to the code)" if dirty.stdout.strip() else ""
        return sha.stdout.strip() + note
    except (OSError, subprocess.SubprocessError):
        return "unknown (git not available)"

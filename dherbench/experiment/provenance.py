"""Where and with what a run was computed: recorded in its config.json, never hashed into its id.

Package versions, Python, platform, the CPU (its bits decide a run's bits:
torch picks its float kernels by CPU type), and the git commit of the dherbench
checkout (with whether its tree had uncommitted changes), so that a stored
run says which code made it even where its configuration cannot.
"""

from __future__ import annotations

import platform
import subprocess
import sys
from datetime import UTC, datetime
from functools import lru_cache
from importlib import metadata
from pathlib import Path

from ..checks import as_integer, is_integer

# The training code's speed revision, recorded with every run: bumped by a change after which the same run
# costs markedly less (or more) CPU, so that the plan reads its speed from runs trained as the next ones will
# be (``plan.speed_keys``). 1: every run stored before it was recorded; 2: ``FlatAdam.floor_sqrt`` (the late
# epochs no longer slow down on Adam's square root of zero and subnormal moments).
SPEED_REVISION = 2

PACKAGES = ("dherbench", "stable-baselines3", "torch", "gymnasium", "gymnasium-robotics", "mujoco", "numpy",
            "scipy")


def installed_version(package: str) -> str | None:
    """The installed version of a distribution, None where it is not installed."""
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def package_version(package: str) -> str | None:
    """``installed_version``, but for dherbench the code that runs: the two differ when a checkout on PYTHONPATH
    runs beside another install (runs of 4cd9712, 0.2.0 code, recorded "dherbench": "0.3.0")."""
    if package == "dherbench":
        from .. import __version__

        return __version__
    return installed_version(package)


def cpu() -> dict:
    """The CPU's model name (``cpu_model``) and the kernels torch picked for it (e.g. AVX2, AVX512)."""
    import torch

    return {"model": cpu_model(), "torch_capability": torch.backends.cpu.get_cpu_capability()}


def recorded_cpu_model(saved: dict) -> str | None:
    """The CPU model a stored run's config.json (``saved``) records under ``provenance.cpu``; None where it
    records none (runs written before 0.3.0)."""
    record = saved.get("provenance") if isinstance(saved, dict) else None
    cpu_record = record.get("cpu") if isinstance(record, dict) else None
    model = cpu_record.get("model") if isinstance(cpu_record, dict) else None
    return model if isinstance(model, str) else None


def recorded_speed_revision(saved: dict) -> int:
    """The speed revision a stored run's config.json records (``SPEED_REVISION``); 1 where it records none."""
    record = saved.get("provenance") if isinstance(saved, dict) else None
    revision = record.get("speed_revision") if isinstance(record, dict) else None
    return as_integer(revision) if is_integer(revision) else 1


@lru_cache(maxsize=1)
def cpu_model() -> str | None:
    """The CPU's model name: Linux's /proc/cpuinfo, the platform's processor name elsewhere (no torch import:
    the plan reads it too)."""
    model = platform.processor() or None
    try:
        return next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                     if line.startswith("model name")), model)
    except OSError:
        return model


@lru_cache(maxsize=1)
def _git() -> dict:
    """The checkout's commit and dirtiness, or nulls when dherbench is not run from a git checkout."""
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip()
        status = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, timeout=10, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return {"git_commit": None, "git_dirty": None}
    return {"git_commit": commit, "git_dirty": bool(status.strip())}


def provenance() -> dict:
    from .. import __version__

    return {
        "dherbench_version": __version__,
        "packages": {p: package_version(p) for p in PACKAGES},
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cpu": cpu(),
        "speed_revision": SPEED_REVISION,
        "written_at": datetime.now(UTC).isoformat(timespec="seconds"),
        **_git(),
    }

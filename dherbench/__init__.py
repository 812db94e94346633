"""dherbench: a reproducibility suite for Dynamic Hindsight Experience Replay.

Importing the package registers the four tasks with Gymnasium
(``dherbench/DyReaching-v0`` and friends; ``TASK_IDS`` maps the CLI's names to
them). The library API for your own stable-baselines3 code (``DHERReplayBuffer``,
``HerPlusReplayBuffer``, ``sb3_replay``, ``reward_type``, ``METHOD_NAMES``; see
``dherbench.api``) needs torch, so it is imported on first use: ``import
dherbench`` stays as light as Gymnasium's own registration.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

__version__ = "0.4.0"  # the one place the version is written; pyproject.toml reads it (set first: any
# module may import it, during the package's own import too)

from . import environments  # registers the tasks

TASK_IDS: dict[str, str] = {spec.name: spec.env_id for spec in environments.TASKS.values()}
"""CLI task name -> Gymnasium id, e.g. ``TASK_IDS["dy-reaching"] == "dherbench/DyReaching-v0"``."""

_LAZY = ("DHERReplayBuffer", "HerPlusReplayBuffer", "METHOD_NAMES", "reward_type", "sb3_replay")

__all__ = ["__version__", "TASK_IDS", *_LAZY]

if TYPE_CHECKING:
    from .api import METHOD_NAMES, DHERReplayBuffer, HerPlusReplayBuffer, reward_type, sb3_replay  # noqa: F401


def __getattr__(name: str):
    if name in _LAZY:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'dherbench' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))

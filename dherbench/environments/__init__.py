"""The four dynamic-goal tasks of the DHER paper as Gymnasium goal environments.

One file per task (``dy_reaching``, ``dy_circling``, ``dy_pushing``,
``dy_snake``), the contract they keep in ``base``, and one registry entry each
in ``registry``.
"""

from .base import HORIZON, check_task
from .dy_circling import DyCirclingEnv
from .dy_pushing import DyPushingEnv
from .dy_reaching import DyReachingEnv
from .dy_snake import SNAKE_PRESETS, DySnakeEnv
from .laws import CircleLaw, GridStepLaw, LineLaw
from .registry import TASKS, TaskSpec, get_task, make_env, register_all

register_all()

__all__ = [
    "TASKS", "TaskSpec", "get_task", "make_env", "register_all", "check_task", "HORIZON",
    "DyReachingEnv", "DyCirclingEnv", "DyPushingEnv", "DySnakeEnv", "SNAKE_PRESETS",
    "LineLaw", "CircleLaw", "GridStepLaw",
]

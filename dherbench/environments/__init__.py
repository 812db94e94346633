"""The four dynamic-goal tasks of the DHER paper as Gymnasium goal environments."""

from .fetch import DyCirclingEnv, DyPushingEnv, DyReachingEnv
from .laws import CircleLaw, GridStepLaw, LineLaw
from .registry import TASKS, TaskSpec, get_task, make_env, register_all
from .snake import SNAKE_PRESETS, DySnakeEnv

register_all()

__all__ = [
    "TASKS", "TaskSpec", "get_task", "make_env", "register_all",
    "DyReachingEnv", "DyCirclingEnv", "DyPushingEnv", "DySnakeEnv", "SNAKE_PRESETS",
    "LineLaw", "CircleLaw", "GridStepLaw",
]

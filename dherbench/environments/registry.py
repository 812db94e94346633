"""The four tasks by name: one entry each, read by registration, the CLI and grids.

Adding a task is one ``TaskSpec`` here; nothing else needs a new code path.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass

import gymnasium as gym

from .fetch import HORIZON, REACH_REGION, TABLE_REGION, DyCirclingEnv, DyPushingEnv, DyReachingEnv, max_line_velocity
from .snake import DySnakeEnv


@dataclass(frozen=True)
class TaskSpec:
    name: str  # short name used by the CLI and grids
    env_id: str  # Gymnasium id
    env_class: type
    paper_name: str
    discrete: bool  # Dy-Snake: DQN instead of DDPG
    velocity_applies: bool  # does the velocity sweep (metres/step) apply?
    max_velocity: float | None  # largest default-direction velocity whose path fits; None: any

    @property
    def entry_point(self) -> str:
        return f"{self.env_class.__module__}:{self.env_class.__name__}"

    def parameters(self) -> dict[str, object]:
        """Constructor parameters and their defaults, for `dherbench envs`."""
        sig = inspect.signature(self.env_class.__init__)
        return {
            name: p.default
            for name, p in sig.parameters.items()
            if name != "self" and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
        }


TASKS: dict[str, TaskSpec] = {
    spec.name: spec
    for spec in (
        TaskSpec("dy-reaching", "dherbench/DyReaching-v0", DyReachingEnv, "Dy-Reaching", False, True,
                 max_line_velocity((0, 1, 0), REACH_REGION)),
        TaskSpec("dy-circling", "dherbench/DyCircling-v0", DyCirclingEnv, "Dy-Circling", False, True, None),
        TaskSpec("dy-pushing", "dherbench/DyPushing-v0", DyPushingEnv, "Dy-Pushing", False, True,
                 max_line_velocity((0, 1, 0), TABLE_REGION)),
        TaskSpec("dy-snake", "dherbench/DySnake-v0", DySnakeEnv, "Dy-Snake", True, False, None),
    )
}


def get_task(name: str) -> TaskSpec:
    """Look a task up by short name or Gymnasium id; a one-line error names the choices."""
    for spec in TASKS.values():
        if name in (spec.name, spec.env_id):
            return spec
    raise ValueError(f"unknown task {name!r}; choose one of {', '.join(TASKS)}")


def register_all() -> None:
    for spec in TASKS.values():
        if spec.env_id not in gym.registry:
            gym.register(id=spec.env_id, entry_point=spec.entry_point, max_episode_steps=HORIZON)


def make_env(task: str, **kwargs) -> gym.Env:
    """``gymnasium.make`` by short name, with the TimeLimit of the paper's horizon."""
    register_all()
    return gym.make(get_task(task).env_id, **kwargs)

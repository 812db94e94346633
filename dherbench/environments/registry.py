"""The four tasks by name: one entry each, read by registration, the CLI, grids and rendering.

Adding a task is one file (its env class, keeping ``base``'s contract) and one
``TaskSpec`` here; nothing else needs a new code path.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from .dy_circling import DyCirclingEnv
from .dy_pushing import DyPushingEnv
from .dy_reaching import DyReachingEnv
from .dy_snake import SNAKE_PRESETS, DySnakeEnv
from .fetch_base import REACH_REGION, TABLE_REGION, check_direction, max_line_velocity

# The Fetch tasks render through MuJoCo at the requested size, with this camera: closer than
# gymnasium-robotics' default (distance 2.5), looking across the table so the goal's path
# along +y runs left to right and the goal stays visible at 240 x 240.
FETCH_CAMERA = {"distance": 1.5, "azimuth": 160.0, "elevation": -30.0, "lookat": np.array([1.3, 0.75, 0.5])}


@dataclass(frozen=True)
class TaskSpec:
    name: str  # short name used by the CLI and grids
    env_id: str  # Gymnasium id
    env_class: type
    paper_name: str
    default_algo: str  # key of baselines.methods.ALGOS: DDPG on the robotic tasks, DQN on Dy-Snake
    velocity_applies: bool  # does the velocity sweep (metres/step) apply?
    max_velocity: float | None  # largest velocity whose path fits with goal_start="ours"; None: any
    render_kwargs: dict = field(default_factory=dict)  # constructor arguments for a rendered env ("{size}": pixels)
    grid_env_kwargs: bool = True  # do a grid's shared task parameters apply to this task?
    # the task's own choices for replay-buffer options, by replay key (between the method's and the
    # run's overrides, so they show in the effective configuration and the id)
    replay_defaults: dict = field(default_factory=dict)
    # the train loop's protocol for this task (hashed into its run ids; experiment.config): bumped for a
    # task whose runs a train-loop change makes compute something else, so other tasks' ids stay
    protocol: int = 1
    # named settings that stand for several parameters at once, {name: {choice: {parameter: value}}}
    # (Dy-Snake's geometry: the paper's grid and actions or the companion code's); ``expand`` replaces
    # them before anything is built or hashed, so a named setting and its parameters give one run id
    named_settings: dict = field(default_factory=dict)
    # {parameter: the env's own checker}, for a parameter whose default does not show the form of its values
    # (Dy-Reaching's direction=None): resolution stores a value as the checker returns it, so two spellings
    # of one value (direction=0,1,0 and 0.,1.,0.) give one run id. Every other number is stored in its
    # default's type (experiment.config.in_form_of)
    parameter_forms: dict = field(default_factory=dict)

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

    def expand(self, kwargs: dict) -> dict:
        """``kwargs`` with each named setting replaced by the parameters it stands for.

        One-line errors for an unknown choice, and for a parameter given beside a
        named setting that sets it to another value (which of the two was meant?).
        """
        expanded = {k: v for k, v in kwargs.items() if k not in self.named_settings}
        for name in sorted(set(kwargs) & set(self.named_settings)):
            choices, choice = self.named_settings[name], kwargs[name]
            if not isinstance(choice, str) or choice not in choices:
                raise ValueError(f"unknown {name} {choice!r} for {self.name}; "
                                 f"choose one of {', '.join(sorted(choices))}")
            for parameter, value in choices[choice].items():
                if parameter in expanded and expanded[parameter] != value:
                    raise ValueError(f"{parameter}={expanded[parameter]!r} contradicts {name}={choice} "
                                     f"({parameter}={value!r}); give one or the other")
                expanded[parameter] = value
        return expanded

    def velocity_limit(self, overrides: dict | None = None) -> float | None:
        """Largest velocity the task takes with these parameters (None: any).

        Only a goal start fitted to the workspace (``goal_start="ours"``) bounds
        it; the companion's start lets the path leave the workspace.
        """
        parameters = {**self.parameters(), **(overrides or {})}
        return None if parameters.get("goal_start") == "companion" else self.max_velocity

    def rendering(self, size: int) -> dict:
        """Keyword arguments that make this task render ``size``-pixel frames."""
        return {k: (size if v == "{size}" else v) for k, v in self.render_kwargs.items()}


_FETCH_RENDER = {"width": "{size}", "height": "{size}", "default_camera_config": FETCH_CAMERA}
_LINE_FORMS = {"direction": check_direction}  # the straight-line tasks' direction, None by default on Dy-Reaching

# Dy-Snake is trained with the companion's DQN (OpenAI Baselines deepq, dher_deepq.py), which stores
# gym's time-limit done as terminal (SB3 bootstraps past it); its DHER assembles experience as the
# companion's DQN version does (dqn_dher/dher_sample.py). Measured with gamma = 1.0:
# plain DQN's mean max-Q falls about 1 per target update either way (-140 after 75 epochs
# bootstrapping past the limit; -225 after 123 epochs with it terminal).
_DEEPQ_TIMEOUTS = {"handle_timeout_termination": False}
_SNAKE_REPLAY = {"plain": _DEEPQ_TIMEOUTS, "her": _DEEPQ_TIMEOUTS, "herplus": _DEEPQ_TIMEOUTS,
                 "dher": {**_DEEPQ_TIMEOUTS, "assembly": "companion"}}

TASKS: dict[str, TaskSpec] = {
    spec.name: spec
    for spec in (
        TaskSpec("dy-reaching", "dherbench/DyReaching-v0", DyReachingEnv, "Dy-Reaching", "ddpg", True,
                 max_line_velocity((0, 1, 0), REACH_REGION), _FETCH_RENDER,
                 parameter_forms=_LINE_FORMS),
        TaskSpec("dy-circling", "dherbench/DyCircling-v0", DyCirclingEnv, "Dy-Circling", "ddpg", True, None,
                 _FETCH_RENDER),
        TaskSpec("dy-pushing", "dherbench/DyPushing-v0", DyPushingEnv, "Dy-Pushing", "ddpg", True,
                 max_line_velocity((0, 1, 0), TABLE_REGION), _FETCH_RENDER,
                 parameter_forms=_LINE_FORMS),
        # protocol 2: an epoch ends after its last episode's final (terminal) step is stored and
        # trained on; protocol 1 dropped that step (CHANGELOG, 0.3.0)
        TaskSpec("dy-snake", "dherbench/DySnake-v0", DySnakeEnv, "Dy-Snake", "dqn", False, None,
                 grid_env_kwargs=False, replay_defaults=_SNAKE_REPLAY, protocol=2,
                 named_settings={"geometry": SNAKE_PRESETS}),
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
            # no TimeLimit: every task truncates its own episodes at its ``horizon`` parameter
            gym.register(id=spec.env_id, entry_point=spec.entry_point)


def make_env(task: str, **kwargs) -> gym.Env:
    """``gymnasium.make`` by short name; episodes last the task's ``horizon`` (default: the companion code's 50;
    the paper states none).

    Named settings (``TaskSpec.named_settings``, e.g. ``geometry="companion"`` on
    Dy-Snake) are expanded into the parameters they stand for.
    """
    register_all()
    spec = get_task(task)
    return gym.make(spec.env_id, **spec.expand(kwargs))

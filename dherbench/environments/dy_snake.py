"""Dy-Snake: a one-cell snake chasing food that drifts across a grid.

The paper's only discrete DHER task (Fang et al., ICLR 2019, Sec. 5). It is a
goal environment like the Fetch tasks, so the same replay buffers, HER/DHER
relabelling and reward code serve both; the differences a buffer must know
about are exposed as data (``terminates_on_success``, ``info["goal_law"]``).
Numpy only, so it runs and renders on any machine without pygame.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dherbench.checks import as_integer, check_integer
from dherbench.environments.base import HORIZON
from dherbench.environments.laws import GridStepLaw
from dherbench.environments.rewards import (
    check_positive,
    check_reward_type,
    goal_distance,
    is_success,
    reward_from_distance,
)

# Two sources disagree on the grid and the action set; keep both runnable. Registered as Dy-Snake's
# named setting ``geometry`` (``--env geometry=companion``; registry.TaskSpec.named_settings). The food's
# drift is the same in both: one cell per step "down" (+y), wrapping (companion: reward_dir=2).
SNAKE_PRESETS = {
    "paper": dict(width=30, height=40, n_actions=4),
    "companion": dict(width=20, height=20, n_actions=5),
}

# (dx, dy) per action; y grows downwards, as in the companion's screen
# coordinates, so the food's default "down" drift is +y.
_MOVES_4 = ((0, -1), (0, 1), (-1, 0), (1, 0))  # up, down, left, right
_MOVES_5 = ((0, 0),) + _MOVES_4  # the companion code puts a no-op first

# Within one step: "snake_first" (companion code, dygym/envs/snake/snake.py): the snake moves, a catch is
# checked, and only if there is none the food moves and the catch is checked again. "food_first" (the
# default in 0.1.0, which called it the companion's order by mistake): the food moves, then the
# snake. With 4 actions, food_first keeps the parity of the snake-food L1 distance on every step away
# from a wall, so about half the starts can only be caught by bumping into a wall (benchmarks/README.md).
STEP_ORDERS = ("snake_first", "food_first")

CELL_PX = 8
BACKGROUND = (240, 240, 240)
GRID_LINE = (210, 210, 210)
SNAKE_COLOR = (0, 170, 0)
FOOD_COLOR = (220, 0, 0)


def _check_grid_size(name: str, value) -> int:
    size = as_integer(value)
    if size is None or size < 2:
        raise ValueError(f"{name} must be an integer >= 2 (grid cells), got {value!r}")
    return size


def _check_velocity(value) -> int:
    """The food moves whole cells, so a fractional speed would silently round."""
    message = f"velocity on Dy-Snake is cells per step, a positive integer (>= 1), got {value!r}"
    try:
        check_positive("velocity", value)
    except (TypeError, ValueError):
        raise ValueError(message) from None
    velocity = as_integer(value)
    if velocity is None:
        raise ValueError(message)
    return velocity


def _check_direction(value) -> tuple[int, int]:
    message = f"direction must be a non-zero integer 2-vector such as (0, 1), got {value!r}"
    try:
        items = list(value)
    except TypeError:
        raise ValueError(message) from None
    components = [as_integer(x) for x in items]
    if len(components) != 2 or None in components or components == [0, 0]:
        raise ValueError(message)
    return tuple(components)


class DySnakeEnv(gym.Env):
    """Dy-Snake (paper Sec. 5): reach food that moves every step.

    Defaults follow the paper where it speaks (grid, actions, the food's motion)
    and the companion code elsewhere (horizon, step order);
    ``SNAKE_PRESETS["companion"]`` gives the companion code's grid and action set.

    Args:
        width, height: grid size in cells. Paper: 30 x 40; companion code: 20 x 20.
        n_actions: 4 (paper: up, down, left, right) or 5 (companion: a no-op first).
        velocity: cells the food moves per step. Paper: food velocity (0, 1).
        direction: integer direction of the food's drift, scaled by ``velocity``
            (not normalised). Paper and companion: "down", i.e. +y.
        reward_type: "sparse", "dense" or "dense2" (see ``rewards``). Paper: sparse.
        distance_threshold: success when the L1 distance is <= this; 0 means the
            snake's cell is the food's cell, as in the paper.
        freeze_on_success: stop the food once reached. Kept for uniformity with
            the robotic tasks; Snake ends the episode on success anyway.
        horizon: episode length in steps (truncated there). The companion code's 50
            (the paper states none).
        step_order: "snake_first" (companion code: the snake moves, the catch is checked,
            then the food moves and the catch is checked again) or "food_first" (the
            order this project used before: food, then snake). See ``STEP_ORDERS``.
        render_mode: None or "rgb_array".
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    # Unlike the Fetch tasks, reaching the goal ends the episode; replay
    # buffers read this to store true terminals for relabelled successes.
    terminates_on_success = True

    def __init__(
        self,
        *,
        width: int = 30,
        height: int = 40,
        n_actions: int = 4,
        velocity: int = 1,
        direction=(0, 1),
        reward_type: str = "sparse",
        distance_threshold: float = 0.0,
        freeze_on_success: bool = True,
        horizon: int = HORIZON,
        step_order: str = "snake_first",
        render_mode: str | None = None,
    ):
        self.width = _check_grid_size("width", width)
        self.height = _check_grid_size("height", height)
        if as_integer(n_actions) not in (4, 5):
            raise ValueError(
                f"n_actions must be 4 (paper: up, down, left, right) or 5 (companion: no-op first), got {n_actions!r}"
            )
        self.n_actions = as_integer(n_actions)
        self.velocity = _check_velocity(velocity)
        self.direction = _check_direction(direction)
        self.reward_type = check_reward_type(reward_type)
        self.distance_threshold = check_positive("distance_threshold", distance_threshold, allow_zero=True)
        self.freeze_on_success = bool(freeze_on_success)
        self.horizon = check_integer("horizon", horizon)
        if step_order not in STEP_ORDERS:
            raise ValueError(f"step_order must be one of {', '.join(STEP_ORDERS)}, got {step_order!r}")
        self.step_order = step_order
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.render_mode = render_mode

        self._law = GridStepLaw(self.direction, self.velocity, (self.width, self.height))
        self._moves = np.asarray(_MOVES_4 if self.n_actions == 4 else _MOVES_5, dtype=np.int64)
        self._upper = np.array([self.width - 1, self.height - 1], dtype=np.int64)

        w, h = float(self.width - 1), float(self.height - 1)
        cell = spaces.Box(low=np.zeros(2, np.float32), high=np.array([w, h], np.float32), dtype=np.float32)
        self.action_space = spaces.Discrete(self.n_actions)
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(
                    low=np.array([0, 0, 0, 0, -w, -h], np.float32),
                    high=np.array([w, h, w, h, w, h], np.float32),
                    dtype=np.float32,
                ),
                "achieved_goal": cell,
                "desired_goal": cell,
            }
        )

        self._snake = np.zeros(2, dtype=np.int64)
        self._food = np.array([1, 0], dtype=np.int64)
        self._reached = False
        self._steps = 0

    @property
    def goal_law(self) -> GridStepLaw:
        """How the food moves; HER+ rebuilds food paths with its ``backward``."""
        return self._law

    # ------------------------------------------------------------------ goal API
    def compute_reward(self, achieved_goal, desired_goal, info) -> np.ndarray:
        """Vectorised over (..., 2) so relabelling can score whole batches."""
        d = goal_distance(achieved_goal, desired_goal, norm="l1")
        return reward_from_distance(d, self.distance_threshold, self.reward_type)

    def compute_terminated(self, achieved_goal, desired_goal, info) -> np.ndarray:
        """Success, because ``step`` ends the episode on success here.

        The robotic tasks return all-False; Snake's answer must match what
        ``step`` returned for the same goals.
        """
        d = goal_distance(achieved_goal, desired_goal, norm="l1")
        return np.asarray(is_success(d, self.distance_threshold), dtype=bool)

    def compute_truncated(self, achieved_goal, desired_goal, info) -> np.ndarray:
        """Truncation is time only, left to gymnasium's TimeLimit."""
        d = goal_distance(achieved_goal, desired_goal, norm="l1")
        return np.zeros(np.shape(d), dtype=bool)

    # --------------------------------------------------------------- gym API
    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        # Distinct cells, so no episode starts already solved.
        snake, food = self.np_random.choice(self.width * self.height, size=2, replace=False)
        self._snake = np.array([snake % self.width, snake // self.width], dtype=np.int64)
        self._food = np.array([food % self.width, food // self.width], dtype=np.int64)
        self._reached = False
        self._steps = 0
        obs = self._observe()
        return obs, self._info(obs)

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an integer in [0, {self.n_actions - 1}], got {action!r}")
        food_moves = not (self.freeze_on_success and self._reached)
        if self.step_order == "food_first":
            if food_moves:
                self._food = self._law.forward(self._food, 1)
            self._snake = np.clip(self._snake + self._moves[int(action)], 0, self._upper)
        else:  # snake_first: a catch right after the snake's move stops the food
            self._snake = np.clip(self._snake + self._moves[int(action)], 0, self._upper)
            if food_moves and not self._caught():
                self._food = self._law.forward(self._food, 1)
        obs = self._observe()
        info = self._info(obs)
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        terminated = bool(info["is_success"])
        self._reached = self._reached or terminated
        self._steps += 1
        return obs, reward, terminated, self._steps >= self.horizon, info

    def _caught(self) -> bool:
        d = goal_distance(self._snake.astype(np.float32), self._food.astype(np.float32), norm="l1")
        return bool(is_success(d, self.distance_threshold))

    def observation_for_goal(self, observation, desired_goal):
        """The observation rebuilt for another food cell (vectorised over a batch).

        The observation holds the food cell and snake - food, so a relabelled goal
        must rewrite both, or the sample describes a food its observation denies.
        """
        observation = np.array(observation, copy=True)
        goal = np.asarray(desired_goal, dtype=observation.dtype)
        observation[..., 2:4] = goal
        observation[..., 4:6] = observation[..., 0:2] - goal
        return observation

    def _observe(self) -> dict:
        snake = self._snake.astype(np.float32)
        food = self._food.astype(np.float32)
        return {
            "observation": np.concatenate([snake, food, snake - food]).astype(np.float32),
            "achieved_goal": snake.copy(),
            "desired_goal": food.copy(),
        }

    def _info(self, obs) -> dict:
        d = goal_distance(obs["achieved_goal"], obs["desired_goal"], norm="l1")
        return {
            "is_success": float(is_success(d, self.distance_threshold)),
            "goal_law": self._law,
        }

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array'")
            return None
        img = np.empty((self.height * CELL_PX, self.width * CELL_PX, 3), dtype=np.uint8)
        img[:] = BACKGROUND
        img[::CELL_PX, :] = GRID_LINE
        img[:, ::CELL_PX] = GRID_LINE
        sx, sy = (int(v) for v in self._snake)
        fx, fy = (int(v) for v in self._food)
        img[sy * CELL_PX + 1 : (sy + 1) * CELL_PX, sx * CELL_PX + 1 : (sx + 1) * CELL_PX] = SNAKE_COLOR
        # Food is inset so that it stays visible on top of the snake at success.
        inset = CELL_PX // 4
        img[fy * CELL_PX + inset : (fy + 1) * CELL_PX - inset, fx * CELL_PX + inset : (fx + 1) * CELL_PX - inset] = (
            FOOD_COLOR
        )
        return img

"""Dy-Circling: reach a goal that moves on a horizontal circle (paper Sec. 5, Fig. 3b)."""

from __future__ import annotations

import math

import numpy as np

from ..seam.robotics import MujocoFetchReachEnv
from .base import HORIZON
from .fetch_base import COMPANION_GOAL_Z, REACH_REGION, DynamicGoalMixin
from .laws import CircleLaw
from .rewards import check_positive


class DyCirclingEnv(DynamicGoalMixin, MujocoFetchReachEnv):
    """Reach a goal that moves on a horizontal circle.

    Defaults: radius 0.1 m and centre jitter +/- 0.05 m (companion code), start
    angle uniform in [0, 2 pi); ``freeze="recheck"`` (companion code; ``fetch_base``).
    The centre is the initial gripper position in every setting: the companion
    code's fixed centre, the world point (0.8, 0.5), lies outside the arm's
    measured reach (x >= 1.05 m), so no policy could follow that circle.

    ``speed_unit="angle"`` (companion code, default; the paper gives only
    v = 0.011): the angle advances by ``velocity`` radians per step, which at
    0.011 is 1.1 mm of arc per step, ten times slower than Dy-Reaching.
    ``speed_unit="arc"`` (the default in 0.1.0): metres of arc per step.

    ``goal_start="companion"`` (default): the goal at z = 0.5 (3.5 cm below the
    gripper), turning clockwise seen from above (the companion's
    x = c + r sin(angle), y = c + r cos(angle) with the angle growing).
    ``goal_start="ours"``: at the gripper's height, turning anticlockwise.
    """

    SPEED_UNITS = ("arc", "angle")

    def __init__(
        self,
        velocity: float = 0.011,
        reward_type: str = "sparse",
        distance_threshold: float = 0.01,
        freeze: str = "recheck",
        goal_start: str = "companion",
        radius: float = 0.10,
        center_jitter: float = 0.05,
        speed_unit: str = "angle",
        horizon: int = HORIZON,
        **kwargs,
    ):
        self.radius = check_positive("radius", radius)
        self.center_jitter = check_positive("center_jitter", center_jitter, allow_zero=True)
        if speed_unit not in self.SPEED_UNITS:
            raise ValueError(f"unknown speed_unit {speed_unit!r}; choose one of {', '.join(self.SPEED_UNITS)}")
        self.speed_unit = speed_unit
        self._setup(MujocoFetchReachEnv, velocity, reward_type, distance_threshold, freeze, goal_start, horizon, kwargs)
        reach = self.radius + self.center_jitter
        anchor = self.initial_gripper_xpos[:2]
        if np.any(anchor - reach < REACH_REGION[0][:2]) or np.any(anchor + reach > REACH_REGION[1][:2]):
            raise ValueError(
                f"radius + center_jitter = {reach:.3f} m leaves the reachable workspace; valid range (0, 0.30]"
            )

    @property
    def angular_speed(self) -> float:
        """Radians per step, anticlockwise positive (the companion's circle turns clockwise)."""
        speed = self.velocity / self.radius if self.speed_unit == "arc" else self.velocity
        return -speed if self.goal_start == "companion" else speed

    def _new_law(self):
        center = self.initial_gripper_xpos[:2] + self.np_random.uniform(-self.center_jitter, self.center_jitter, 2)
        self._phase = self.np_random.uniform(0.0, 2 * math.pi)
        return CircleLaw((float(center[0]), float(center[1])), self.angular_speed)

    def _start_goal(self):
        cx, cy = self._law.center
        z = COMPANION_GOAL_Z if self.goal_start == "companion" else self.initial_gripper_xpos[2]
        return np.array([cx + self.radius * math.cos(self._phase), cy + self.radius * math.sin(self._phase), z])

"""Dy-Circling: reach a goal that moves on a horizontal circle (paper Sec. 5, Fig. 3b)."""

from __future__ import annotations

import math

import numpy as np

from ..seam.robotics import MujocoFetchReachEnv
from .base import HORIZON
from .fetch_base import REACH_REGION, DynamicGoalMixin
from .laws import CircleLaw
from .rewards import check_positive


class DyCirclingEnv(DynamicGoalMixin, MujocoFetchReachEnv):
    """Reach a goal that moves on a horizontal circle.

    Defaults: radius 0.1 m and centre jitter +/- 0.05 m (companion code), centred
    on the initial gripper position, start angle uniform in [0, 2 pi).
    ``speed_unit="arc"`` (ours, default): ``velocity`` is metres of arc per step,
    so a velocity sweep means the same on every task. ``speed_unit="angle"``
    (companion code): the angle advances by ``velocity`` radians per step, which
    at 0.011 is only 1.1 mm of arc per step, ten times slower than Dy-Reaching.
    """

    SPEED_UNITS = ("arc", "angle")

    def __init__(
        self,
        velocity: float = 0.011,
        reward_type: str = "sparse",
        distance_threshold: float = 0.01,
        freeze_on_success: bool = True,
        radius: float = 0.10,
        center_jitter: float = 0.05,
        speed_unit: str = "arc",
        horizon: int = HORIZON,
        **kwargs,
    ):
        self.radius = check_positive("radius", radius)
        self.center_jitter = check_positive("center_jitter", center_jitter, allow_zero=True)
        if speed_unit not in self.SPEED_UNITS:
            raise ValueError(f"unknown speed_unit {speed_unit!r}; choose one of {', '.join(self.SPEED_UNITS)}")
        self.speed_unit = speed_unit
        self._setup(MujocoFetchReachEnv, velocity, reward_type, distance_threshold, freeze_on_success, horizon,
                    kwargs, (velocity, reward_type, distance_threshold, freeze_on_success, radius, center_jitter,
                             speed_unit, horizon))
        reach = self.radius + self.center_jitter
        anchor = self.initial_gripper_xpos[:2]
        if np.any(anchor - reach < REACH_REGION[0][:2]) or np.any(anchor + reach > REACH_REGION[1][:2]):
            raise ValueError(
                f"radius + center_jitter = {reach:.3f} m leaves the reachable workspace; valid range (0, 0.30]"
            )

    @property
    def angular_speed(self) -> float:
        return self.velocity / self.radius if self.speed_unit == "arc" else self.velocity

    def _new_law(self):
        center = self.initial_gripper_xpos[:2] + self.np_random.uniform(-self.center_jitter, self.center_jitter, 2)
        self._phase = self.np_random.uniform(0.0, 2 * math.pi)
        return CircleLaw((float(center[0]), float(center[1])), self.angular_speed)

    def _start_goal(self):
        cx, cy = self._law.center
        z = self.initial_gripper_xpos[2]
        return np.array([cx + self.radius * math.cos(self._phase), cy + self.radius * math.sin(self._phase), z])

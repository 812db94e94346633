"""Dy-Pushing: push a box onto a goal that slides across the table (paper Sec. 5, Fig. 3c)."""

from __future__ import annotations

import numpy as np

from ..seam import robotics
from ..seam.robotics import MujocoFetchPushEnv
from .base import HORIZON
from .fetch_base import TABLE_REGION, LineGoalMixin


class DyPushingEnv(LineGoalMixin, MujocoFetchPushEnv):
    """Push a box to a goal that slides across the table.

    Defaults (companion code): gripper blocked; object at initial gripper xy +
    (0.1, U(-0.15, 0.15)); ``freeze="recheck"`` (``fetch_base``). Velocity 0.011
    m/step (the paper's value for the robotic tasks; the companion class default
    was 0.005).

    ``goal_start="companion"`` (default): the goal starts at the initial gripper
    position + U(-0.15, 0.15) in x and y, on the table surface, moving along +y;
    its path may run off the table (0.55 m at 0.011), after which no push can
    reach it. ``goal_start="ours"`` (the default in 0.1.0): the same window
    slid back along +y until the whole path stays on the table (TABLE_REGION):
    at 0.011 the goal then starts 0.22-0.32 m behind the gripper and sweeps
    across the object's resting place. The table is 0.70 m deep in y, so that
    fit exists up to 0.013 m/step; faster raises.
    """

    REGION = TABLE_REGION

    def __init__(
        self,
        velocity: float = 0.011,
        reward_type: str = "sparse",
        distance_threshold: float = 0.01,
        freeze: str = "recheck",
        goal_start: str = "companion",
        direction=(0.0, 1.0, 0.0),
        start_jitter: float = 0.15,
        horizon: int = HORIZON,
        **kwargs,
    ):
        self._init_line(direction, start_jitter, goal_start)
        self._setup(MujocoFetchPushEnv, velocity, reward_type, distance_threshold, freeze, goal_start, horizon, kwargs)
        self._start_goal()  # fail early on a path that cannot fit

    def _anchor(self):
        anchor = self.initial_gripper_xpos[:3].copy()
        anchor[2] = self.height_offset  # on the table
        return anchor

    def _reset_sim(self):
        """The companion code's object start: 0.1 m ahead of the gripper, y jittered."""
        super()._reset_sim()
        object_xy = self.initial_gripper_xpos[:2] + np.array([0.1, self.np_random.uniform(-0.15, 0.15)])
        utils = robotics.mujoco_utils(self)
        object_qpos = utils.get_joint_qpos(self.model, self.data, "object0:joint")
        object_qpos[:2] = object_xy
        utils.set_joint_qpos(self.model, self.data, "object0:joint", object_qpos)
        robotics.mujoco_bindings(self).mj_forward(self.model, self.data)
        return True

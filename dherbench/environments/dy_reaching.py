"""Dy-Reaching: reach a goal that moves on a straight line (paper Sec. 5, Fig. 3a, 4, 5)."""

from __future__ import annotations

from ..seam.robotics import MujocoFetchReachEnv
from .base import HORIZON
from .fetch_base import COMPANION_GOAL_Z, REACH_REGION, LineGoalMixin


class DyReachingEnv(LineGoalMixin, MujocoFetchReachEnv):
    """Reach a goal that moves on a straight line at constant speed.

    Defaults: velocity 0.011 m/step (paper and training script); tolerance 0.01 m
    (paper and code); ``freeze="recheck"`` (companion code; ``fetch_base``).

    ``goal_start="companion"`` (default; the paper says only "randomly chosen"):
    the companion code's start, initial gripper position + U(-0.1, 0.1) in x and
    y, at z = 0.5 (3.5 cm below the gripper), moving along +x, away from the
    gripper and, within 5 to 25 steps at 0.011, out of the arm's reach (x above
    about 1.5 m): such a goal can no longer be caught, as in the companion task.
    ``goal_start="ours"`` (the default in 0.1.0): along +y, at the
    gripper's height, the jitter window slid back along the motion until the
    whole path fits REACH_REGION, so at 0.011 and up the goal starts behind the
    gripper and runs through its start (a much easier task). ``direction=None``
    takes the goal start's axis; a vector overrides it.
    """

    REGION = REACH_REGION
    DIRECTIONS = {"companion": (1.0, 0.0, 0.0), "ours": (0.0, 1.0, 0.0)}

    def __init__(
        self,
        velocity: float = 0.011,
        reward_type: str = "sparse",
        distance_threshold: float = 0.01,
        freeze: str = "recheck",
        goal_start: str = "companion",
        direction=None,
        start_jitter: float = 0.10,
        horizon: int = HORIZON,
        **kwargs,
    ):
        self._init_line(direction, start_jitter, goal_start)
        self._setup(MujocoFetchReachEnv, velocity, reward_type, distance_threshold, freeze, goal_start, horizon, kwargs)
        self._start_goal()  # fail early on a path that cannot fit

    def _companion_goal(self, xy_jitter):
        goal = super()._companion_goal(xy_jitter)
        goal[2] = COMPANION_GOAL_Z
        return goal

"""Dy-Reaching: reach a goal that moves on a straight line (paper Sec. 5, Fig. 3a, 4, 5)."""

from __future__ import annotations

from ..seam.robotics import MujocoFetchReachEnv
from .base import HORIZON
from .fetch_base import REACH_REGION, LineGoalMixin


class DyReachingEnv(LineGoalMixin, MujocoFetchReachEnv):
    """Reach a goal that moves on a straight line at constant speed.

    Defaults: velocity 0.011 m/step (paper and training script); tolerance 0.01 m
    (paper and code); start = initial gripper position + U(-0.1, 0.1) in x and y,
    at the gripper's height (companion code). Direction: the companion code moves
    along +x, but a 0.8 m path (0.016 x 50) does not fit the arm's x reach
    (about 1.05..1.5 m over the y range, measured: REACH_REGION); along +y it
    fits for the whole sweep, so +y is our default and ``direction=(1, 0, 0)``
    is the companion code's (valid up to 0.009 m/step).
    """

    REGION = REACH_REGION

    def __init__(
        self,
        velocity: float = 0.011,
        reward_type: str = "sparse",
        distance_threshold: float = 0.01,
        freeze_on_success: bool = True,
        direction=(0.0, 1.0, 0.0),
        start_jitter: float = 0.10,
        horizon: int = HORIZON,
        **kwargs,
    ):
        self._init_line(direction, start_jitter)
        self._setup(MujocoFetchReachEnv, velocity, reward_type, distance_threshold, freeze_on_success, horizon,
                    kwargs, (velocity, reward_type, distance_threshold, freeze_on_success, direction, start_jitter,
                             horizon))
        self._start_goal()  # fail early on a path that cannot fit

"""The paper's reward functions and the success rule, shared by every task.

One rule decides success everywhere: distance <= threshold. The sparse
reward, ``info["is_success"]`` and DHER's match search all use it, so a
transition DHER assembles as a success is one the task would reward as such.
"""

from __future__ import annotations

import math

import numpy as np

REWARD_TYPES = ("sparse", "dense", "dense2")


def check_reward_type(reward_type: str) -> str:
    if reward_type not in REWARD_TYPES:
        raise ValueError(f"unknown reward_type {reward_type!r}; choose one of {', '.join(REWARD_TYPES)}")
    return reward_type


def check_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """A finite number > 0 (or >= 0), else a one-line error naming the range."""
    value = float(value)
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be a finite number {bound}, got {value}")
    return value


def goal_distance(achieved, desired, norm: str = "l2") -> np.ndarray:
    """Distance over the last axis: Euclidean (Fetch) or L1 (grid)."""
    diff = np.asarray(achieved, dtype=np.float64) - np.asarray(desired, dtype=np.float64)
    if norm == "l1":
        return np.abs(diff).sum(axis=-1)
    return np.linalg.norm(diff, axis=-1)


def is_success(distance, threshold: float) -> np.ndarray:
    return np.asarray(distance) <= threshold


def reward_from_distance(distance, threshold: float, reward_type: str) -> np.ndarray:
    """sparse: -(d > eps); dense: -d; dense2: -d, plus a bonus of 1 on success.

    The paper words dense-2's bonus as "if d < eps"; we give it on the success
    rule (d <= eps) so that the bonus and success never disagree.
    """
    d = np.asarray(distance, dtype=np.float64)
    success = is_success(d, threshold)
    if reward_type == "sparse":
        reward = -(~success).astype(np.float64)
    elif reward_type == "dense":
        reward = -d
    elif reward_type == "dense2":
        reward = -d + success.astype(np.float64)
    else:
        check_reward_type(reward_type)
    return reward.astype(np.float32)

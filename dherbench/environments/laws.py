"""Laws of motion for dynamic goals.

A law maps a goal position to where it is ``k`` steps later (``forward``) or
earlier (``backward``). The tasks use ``forward(g, 1)`` to move their goal;
HER+ (paper, Algorithm 2) uses ``backward`` to rebuild the goal's path that
ends at a chosen position. Laws are frozen values: they hash, compare and
pickle, so a replay buffer can store one per episode and group by it.

All methods accept a single point of shape (goal_dim,) or a batch (..., goal_dim),
and ``k`` may be a scalar or an integer array broadcastable to the batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _steps(k, points: np.ndarray) -> np.ndarray:
    """``k`` as a float array that broadcasts against ``points[..., 0]``."""
    return np.asarray(k, dtype=np.float64)[..., None] if np.ndim(k) else np.float64(k)


@dataclass(frozen=True)
class LineLaw:
    """Constant velocity along a fixed unit direction (Dy-Reaching, Dy-Pushing).

    ``speed`` is in goal units per step (metres on the Fetch tasks).
    """

    direction: tuple[float, ...]
    speed: float

    def __post_init__(self):
        d = np.asarray(self.direction, dtype=np.float64)
        norm = float(np.linalg.norm(d))
        if not math.isfinite(norm) or norm == 0.0:
            raise ValueError(f"direction must be a finite non-zero vector, got {self.direction}")
        object.__setattr__(self, "direction", tuple(float(x) for x in d / norm))

    def forward(self, points, k=1) -> np.ndarray:
        points = np.asarray(points, dtype=np.float64)
        return points + _steps(k, points) * self.speed * np.asarray(self.direction)

    def backward(self, points, k=1) -> np.ndarray:
        return self.forward(points, -np.asarray(k))


@dataclass(frozen=True)
class CircleLaw:
    """Rotation about a vertical axis through ``center`` (Dy-Circling).

    ``angular_speed`` is in radians per step. The height (z) is kept. A point
    that is not on the episode's circle still moves on a circle about the same
    centre, so ``backward`` is defined for any end position HER+ may choose.
    """

    center: tuple[float, float]
    angular_speed: float

    def _rotate(self, points, angle) -> np.ndarray:
        angle = np.asarray(angle, dtype=np.float64)
        points = np.asarray(points, dtype=np.float64)
        out = np.array(np.broadcast_to(points, np.broadcast_shapes(points.shape, angle.shape + (points.shape[-1],))))
        c, s = np.cos(angle), np.sin(angle)
        dx = out[..., 0] - self.center[0]
        dy = out[..., 1] - self.center[1]
        out[..., 0] = self.center[0] + c * dx - s * dy
        out[..., 1] = self.center[1] + s * dx + c * dy
        return out

    def forward(self, points, k=1) -> np.ndarray:
        return self._rotate(points, np.asarray(k, dtype=np.float64) * self.angular_speed)

    def backward(self, points, k=1) -> np.ndarray:
        return self._rotate(points, -np.asarray(k, dtype=np.float64) * self.angular_speed)


@dataclass(frozen=True)
class GridStepLaw:
    """Integer steps on a grid that wraps at its edges (Dy-Snake's food).

    ``step`` cells per move along ``direction`` (a tuple of integers), modulo
    ``shape``; exact in integers, so backward inverts forward bit for bit.
    """

    direction: tuple[int, ...]
    step: int
    shape: tuple[int, ...]

    def forward(self, points, k=1) -> np.ndarray:
        points = np.asarray(points)
        moves = np.asarray(k, dtype=np.int64)[..., None] if np.ndim(k) else np.int64(k)
        moved = points.astype(np.int64) + moves * self.step * np.asarray(self.direction, dtype=np.int64)
        return np.mod(moved, np.asarray(self.shape, dtype=np.int64)).astype(points.dtype)

    def backward(self, points, k=1) -> np.ndarray:
        return self.forward(points, -np.asarray(k))

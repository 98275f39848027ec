"""CARE: Collision Avoidance via Repulsive Estimation, on predicted waypoints.

Obstacle points from the depth image (true intrinsics) closer than `radius` to a waypoint push
it away: each contributes (1/d - 1/radius) along the direction from it, the contributions are
averaged (so a wall made of many points pushes no harder than a post) and the push is capped
at `max_push` metres. The adjusted bearing of each waypoint differs from the predicted one by
at most `max_rotation` (45 degrees)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CARE:
    radius: float = 0.5
    gain: float = 0.1
    max_push: float = 0.3
    max_rotation: float = math.radians(45)

    def adjust(self, waypoints: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
        """Waypoints (K, 2) in the robot frame, pushed away from nearby obstacles."""
        if len(obstacles) == 0 or len(waypoints) == 0:
            return waypoints
        lo, hi = waypoints.min(axis=0) - self.radius, waypoints.max(axis=0) + self.radius
        obstacles = obstacles[((obstacles > lo) & (obstacles < hi)).all(axis=1)]  # the rest
        # are farther than `radius` from every waypoint and push none
        diff = waypoints[:, None, :] - obstacles[None, :, :]
        dist = np.linalg.norm(diff, axis=2)
        near = (dist < self.radius) & (dist > 1e-6)
        count = near.sum(axis=1)
        weight = np.where(near, 1.0 / np.maximum(dist, 1e-6) - 1.0 / self.radius, 0.0)
        unit = diff / np.maximum(dist, 1e-6)[..., None]
        push = (unit * weight[..., None]).sum(axis=1) / np.maximum(count, 1)[:, None]
        push *= self.gain
        size = np.linalg.norm(push, axis=1, keepdims=True)
        push *= np.minimum(1.0, self.max_push / np.maximum(size, 1e-12))
        return _limit_rotation(waypoints, waypoints + push, self.max_rotation)


def _limit_rotation(before: np.ndarray, after: np.ndarray, limit: float) -> np.ndarray:
    """Rotate each adjusted waypoint back so its bearing is within `limit` of the original."""
    b0 = np.arctan2(before[:, 1], before[:, 0])
    b1 = np.arctan2(after[:, 1], after[:, 0])
    delta = (b1 - b0 + math.pi) % (2 * math.pi) - math.pi
    clipped = b0 + np.clip(delta, -limit, limit)
    r = np.linalg.norm(after, axis=1)
    return np.stack([r * np.cos(clipped), r * np.sin(clipped)], axis=1)

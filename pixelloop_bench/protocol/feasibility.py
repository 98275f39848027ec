"""Can an episode be done? A geodesic-following oracle drives it under the environment's
kinematics (without rendering, which does not change the motion) and must arrive in time."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pixelloop_bench.sim.geodesic import GeodesicOracle
from pixelloop_bench.sim.kinematics import MotionLimits, unicycle_step
from pixelloop_bench.sim.pursuit import geodesic_follower


@dataclass(frozen=True)
class Rollout:
    success: bool
    steps: int
    path_length: float  # summed displacement
    final_distance: float  # geodesic distance to the goal at the end
    collisions: int


def oracle_rollout(
    oracle: GeodesicOracle,
    start: tuple[float, float, float],
    goal,
    max_steps: int = 750,
    success_radius: float = 0.5,
    limits: MotionLimits | None = None,
) -> Rollout:
    """Follow the geodesic shortest path from `start` (x, y, yaw) to `goal` with pure pursuit."""
    limits = limits or MotionLimits()
    grid = oracle.grid
    goal = np.asarray(goal, float)
    follower = geodesic_follower(oracle, start[:2], goal, limits)
    if follower is None:
        return Rollout(False, 0, 0.0, math.inf, 0)
    x, y, yaw = start
    length, collisions = 0.0, 0
    dist = oracle.geodesic_distance((x, y), goal)
    for step in range(1, max_steps + 1):
        forward, turn = follower.act(x, y, yaw)
        res = unicycle_step(grid, x, y, yaw, forward, turn)
        length += math.hypot(res.x - x, res.y - y)
        collisions += res.collided
        x, y, yaw = res.x, res.y, res.yaw
        dist = oracle.geodesic_distance((x, y), goal)
        if dist <= success_radius:
            return Rollout(True, step, length, dist, collisions)
    return Rollout(False, max_steps, length, dist, collisions)

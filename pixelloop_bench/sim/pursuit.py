"""Pure-pursuit path following under the environment's unicycle limits.

Used by the mapping-route "teleoperator" and by the oracle agent: both drive along a polyline
with the same per-step limits as any agent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pixelloop_bench.sim.kinematics import MotionLimits, wrap_angle
from pixelloop_bench.sim.navgrid import NavGrid


@dataclass
class PurePursuit:
    """Steers towards the point `lookahead` metres ahead along the path; turns in place when
    that point is more than `turn_in_place` radians off the heading. Given a grid, the point
    is the farthest one within the lookahead that the robot can see in a straight line, so
    paths that touch corners (geodesics do) are followed without cutting them."""

    path: np.ndarray  # (N, 2) polyline
    limits: MotionLimits = MotionLimits()
    lookahead: float = 0.25
    turn_in_place: float = 0.6
    grid: NavGrid | None = None
    spacing: float = 0.025

    def __post_init__(self) -> None:
        pts = np.asarray(self.path, dtype=np.float64)[:, :2]
        if len(pts) < 1:
            raise ValueError("path must have at least one point")
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        q = np.linspace(0.0, s[-1], max(2, int(np.ceil(s[-1] / self.spacing)) + 1))
        self.path = np.stack([np.interp(q, s, pts[:, 0]), np.interp(q, s, pts[:, 1])], axis=1)
        self._s = q
        self._progress = 0

    @property
    def length(self) -> float:
        return float(self._s[-1])

    def remaining(self, x: float, y: float) -> float:
        """Path length left from the closest point (plus the distance to it)."""
        k = self._closest(x, y)
        return float(self._s[-1] - self._s[k] + math.dist((x, y), self.path[k]))

    def _closest(self, x: float, y: float, window: int = 60) -> int:
        lo = self._progress
        hi = min(len(self.path), lo + window)
        d = np.hypot(self.path[lo:hi, 0] - x, self.path[lo:hi, 1] - y)
        self._progress = lo + int(np.argmin(d))
        return self._progress

    def act(self, x: float, y: float, yaw: float) -> tuple[float, float]:
        """(forward, turn) for this step."""
        k = self._closest(x, y)
        ahead = min(int(np.searchsorted(self._s, self._s[k] + self.lookahead)), len(self.path) - 1)
        if self.grid is not None and ahead > k + 1:
            cand = self.path[k + 1 : ahead + 1]
            seen = self.grid.segments_navigable(np.repeat([[x, y]], len(cand), axis=0), cand)
            ahead = k + 1 + (int(np.flatnonzero(seen).max()) if seen.any() else 0)
        tx, ty = self.path[ahead]
        if math.hypot(tx - x, ty - y) < 1e-6:
            return 0.0, 0.0
        err = wrap_angle(math.atan2(ty - y, tx - x) - yaw)
        turn = float(np.clip(err, -self.limits.max_turn, self.limits.max_turn))
        if abs(err) > self.turn_in_place:
            return 0.0, turn
        left = self.remaining(x, y)
        forward = min(self.limits.max_forward, left) * math.cos(err) ** 2
        return float(forward), turn


def geodesic_follower(oracle, start_xy, goal, limits: MotionLimits | None = None):
    """Pure pursuit along the geodesic shortest path (None when the goal is unreachable):
    how the oracle agent and the protocol's feasibility check drive."""
    path = oracle.find_path(start_xy, goal)
    if len(path) == 0:
        return None
    return PurePursuit(
        path[:, :2], limits or MotionLimits(), lookahead=0.3, turn_in_place=0.5, grid=oracle.grid
    )

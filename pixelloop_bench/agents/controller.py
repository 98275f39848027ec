"""From a costmap to an action: waypoints towards low cost over free floor, CARE, control.

The costmap gives, per pixel, the remaining path length to the goal (inf where unknown). The
controller keeps the floor points it sees, with their costs, in a short odometry-carried
memory (the camera does not see the floor within ~1.2 m), picks the remembered or visible
floor point of lowest cost that it can drive to in a straight line (obstacles stay `safety`
metres away; within the first metres, the robot's radius, or no nearer than it stands)
within a horizon, lays a rollout of waypoints towards it, adjusts them with CARE
and turns the first ones into (forward, turn) within the per-step limits, smoothed. With no
usable floor it turns towards the side of the image whose costs are lower, or searches.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pixelloop_bench.agents.bev import ObstacleGrid, birds_eye, free_segments, keeps_clear
from pixelloop_bench.agents.care import CARE
from pixelloop_bench.agents.memory import FloorMemory
from pixelloop_bench.sim.camera import Intrinsics
from pixelloop_bench.sim.kinematics import MotionLimits


@dataclass
class WaypointController:
    limits: MotionLimits = field(default_factory=MotionLimits)
    camera_height: float = 0.9
    horizon: float = 2.5
    min_range: float = 0.2
    safety: float = 0.15
    leave: float = 0.25  # metres next to the robot where the `safety` margin is not applied
    radius: float = 0.1  # the robot's: what the path keeps from obstacles within `leave`
    blind_near: bool = False  # obstacles where depth is missing for being too near (bev)
    n_waypoints: int = 5
    turn_in_place: float = 0.6
    smoothing: float = 0.4
    max_candidates: int = 400
    care: CARE = field(default_factory=CARE)
    memory: FloorMemory = field(default_factory=FloorMemory)
    _turn: float = field(default=0.0, init=False)

    def reset(self) -> None:
        self._turn = 0.0
        self.memory.reset()

    def waypoints(
        self, floor: np.ndarray, cost: np.ndarray, grid: ObstacleGrid
    ) -> np.ndarray | None:
        """(K, 2) robot-frame waypoints towards the lowest-cost reachable floor, or None."""
        dist = np.linalg.norm(floor, axis=1)
        ok = np.isfinite(cost) & (dist >= self.min_range) & (dist <= self.horizon)
        if not ok.any():
            return None
        idx = np.flatnonzero(ok)
        idx = idx[np.argsort(cost[idx], kind="stable")]
        target = None
        for lo in range(0, len(idx), self.max_candidates):  # cheapest first, in chunks
            chunk = idx[lo : lo + self.max_candidates]
            free = chunk[free_segments(grid, floor[chunk], self.safety, self.leave)]
            free = free[keeps_clear(grid.points, floor[free], self.leave, self.radius)]
            if len(free):
                target = floor[free[0]]  # sorted by cost: the lowest reachable
                break
        if target is None:
            return None
        steps = np.arange(1, self.n_waypoints + 1)[:, None] / self.n_waypoints
        return steps * target[None, :]

    def act(
        self,
        costmap: np.ndarray,
        depth: np.ndarray,
        intr: Intrinsics,
        odometry: np.ndarray,
        target: np.ndarray | None = None,
        via_floor: bool = False,
    ) -> tuple[np.ndarray, dict]:
        """The action for this step and what led to it (for pictures and debugging). A
        robot-frame `target` (x forward, y left), if given, is driven to instead of the
        lowest cost: in a straight line (retracing the robot's path), or with `via_floor`
        towards the floor point nearest the target that a straight free path reaches (a
        target past a door frame's edge), straight on where there is none; the floor points
        are those the memory holds, so the costmap must be finite where floor was seen."""
        debug = self.observe(costmap, depth, intr, odometry)
        obstacles = debug["obstacles"]
        if target is not None:
            target = np.asarray(target, np.float64)
            wps = None
            if via_floor:
                floor, _ = self.memory.floor()
                gap = np.linalg.norm(floor - target[None, :], axis=1)
                wps = self.waypoints(floor, gap, ObstacleGrid(obstacles))
            wps = self._line_to(target) if wps is None else wps
            mode = "retrace"
        else:
            floor, cost = self.memory.floor()
            wps = self.waypoints(floor, cost, ObstacleGrid(obstacles))
            mode = "waypoints"
        if wps is None:
            return self._search(costmap), {"mode": "search", **debug}
        adjusted = self.care.adjust(wps, obstacles)
        aim = adjusted[min(1, len(adjusted) - 1)]
        err = math.atan2(aim[1], aim[0])
        turn = float(np.clip(err, -self.limits.max_turn, self.limits.max_turn))
        turn = self.smoothing * self._turn + (1.0 - self.smoothing) * turn
        self._turn = turn
        forward = 0.0
        if abs(err) < self.turn_in_place:
            forward = self.limits.max_forward * max(0.0, math.cos(err)) ** 2
        action = np.array([forward, turn], np.float32)
        return action, {"mode": mode, "waypoints": wps, "adjusted": adjusted, **debug}

    def observe(
        self, costmap: np.ndarray, depth: np.ndarray, intr: Intrinsics, odometry: np.ndarray
    ) -> dict:
        """Carry the floor memory by the last step's odometry and add this view to it; the
        bird's-eye view and the remembered obstacles."""
        bev = birds_eye(depth, intr, self.camera_height, blind_near=self.blind_near)
        self.memory.move(odometry)
        self.memory.add(bev.floor, costmap.reshape(-1)[bev.floor_pixels], bev.obstacles)
        return {"bev": bev, "obstacles": self.memory.obstacles()}

    def spin(self, turn: float) -> np.ndarray:
        """(0, turn) within the limits, remembered as the last turn (for the smoothing)."""
        self._turn = float(np.clip(turn, -self.limits.max_turn, self.limits.max_turn))
        return np.array([0.0, self._turn], np.float32)

    def _line_to(self, target: np.ndarray) -> np.ndarray:
        """Waypoints on the straight line to a robot-frame point (at most `horizon` away)."""
        dist = float(np.linalg.norm(target))
        if dist > self.horizon:
            target = target * (self.horizon / dist)
        steps = np.arange(1, self.n_waypoints + 1)[:, None] / self.n_waypoints
        return steps * target[None, :]

    def _search(self, costmap: np.ndarray) -> np.ndarray:
        """Turn towards the image half with lower costs; with no costs at all, keep turning.
        Once searching, keep the direction, so that the robot does not rock in place."""
        finite = np.isfinite(costmap)
        w = costmap.shape[1]
        searching = abs(self._turn) >= self.limits.max_turn - 1e-9
        direction = math.copysign(1.0, self._turn) if self._turn else 1.0
        if finite.any() and not searching:
            left = costmap[:, : w // 2][finite[:, : w // 2]]
            right = costmap[:, w // 2 :][finite[:, w // 2 :]]
            lm = np.median(left) if len(left) else np.inf
            rm = np.median(right) if len(right) else np.inf
            direction = 1.0 if lm <= rm else -1.0
        self._turn = direction * self.limits.max_turn
        return np.array([0.0, self._turn], np.float32)

"""Costmap following as both costmap agents do it: the waypoint controller, overridden by
the stuck rule when the robot stopped moving.

With `mark_blocked`, the heading the robot was stuck on is remembered as an obstacle when the
stuck rule fires: an arc of points just ahead of it, carried by odometry in the floor memory.
The camera does not see what is close to the robot's base (a low edge, a corner beside it),
so without this the controller turns straight back to the cheapest floor behind the
obstacle after each recovery turn and pushes into it again.
"""

from __future__ import annotations

import math

import numpy as np

from pixelloop_bench.agents.controller import WaypointController
from pixelloop_bench.agents.recovery import StuckRecovery
from pixelloop_bench.sim.camera import Intrinsics


def blocked_arc(
    ranges: tuple[float, ...] = (0.3, 0.4), half_width: float = math.radians(30), step: float = 0.1
) -> np.ndarray:
    """Robot-frame points (x forward, y left) across the heading ahead, at these ranges."""
    n = int(round(half_width / step))
    bearings = np.linspace(-half_width, half_width, 2 * n + 1)
    return np.array([[r * math.cos(b), r * math.sin(b)] for r in ranges for b in bearings])


class CostmapDriver:
    def __init__(self, mark_blocked: bool = False, **controller) -> None:
        self.controller = WaypointController(**controller)
        self.recovery = StuckRecovery()
        self.mark_blocked = bool(mark_blocked)
        self._last_forward = 0.0

    def reset(self, camera_height: float) -> None:
        self.controller.reset()
        self.controller.camera_height = camera_height
        self.recovery.reset()
        self._last_forward = 0.0

    def act(
        self,
        costmap: np.ndarray,
        depth: np.ndarray,
        intr: Intrinsics,
        odometry: np.ndarray,
        target: np.ndarray | None = None,
        via_floor: bool = False,
    ) -> tuple[np.ndarray, dict]:
        """(forward, turn) for this step and what led to it (`target`, `via_floor`: see
        `WaypointController.act`)."""
        self.recovery.observe(odometry, self._last_forward)
        action, debug = self.controller.act(costmap, depth, intr, odometry, target, via_floor)
        if self.recovery.active() or self.recovery.stuck():
            if not self.recovery.active():
                self.recovery.start(debug["obstacles"])
                if self.mark_blocked:
                    self.controller.memory.block(blocked_arc())
            action = self.recovery.action()
            debug["mode"] = "recovery"
        self._last_forward = float(action[0])
        return action, debug

    def turn(
        self,
        costmap: np.ndarray,
        depth: np.ndarray,
        intr: Intrinsics,
        odometry: np.ndarray,
        turn: float,
    ) -> tuple[np.ndarray, dict]:
        """Turn in place (looking around), keeping the floor memory and the stuck rule's
        record up to date."""
        self.recovery.observe(odometry, self._last_forward)
        debug = self.controller.observe(costmap, depth, intr, odometry)
        self._last_forward = 0.0
        return self.controller.spin(turn), {"mode": "look", **debug}

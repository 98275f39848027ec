"""Costmap following as both costmap agents do it: the waypoint controller, overridden by
the stuck rule when the robot stopped moving."""

from __future__ import annotations

import numpy as np

from pixelloop_bench.agents.controller import WaypointController
from pixelloop_bench.agents.recovery import StuckRecovery
from pixelloop_bench.sim.camera import Intrinsics


class CostmapDriver:
    def __init__(self, **controller) -> None:
        self.controller = WaypointController(**controller)
        self.recovery = StuckRecovery()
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
    ) -> tuple[np.ndarray, dict]:
        """(forward, turn) for this step and what led to it (`target`: see
        `WaypointController.act`)."""
        self.recovery.observe(odometry, self._last_forward)
        action, debug = self.controller.act(costmap, depth, intr, odometry, target)
        if self.recovery.active() or self.recovery.stuck():
            if not self.recovery.active():
                self.recovery.start(debug["obstacles"])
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

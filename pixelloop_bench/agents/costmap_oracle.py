"""The costmap oracle: the PixelLoop controller fed the perfect costmap of the live view
(every pixel's geodesic distance to the goal, from the ground-truth pose and depth). It needs
the `privileged` option and bounds what the controller can do with a perfect map."""

from __future__ import annotations

import time

import numpy as np

from pixelloop_bench.agents.base import AgentContext
from pixelloop_bench.agents.driving import CostmapDriver
from pixelloop_bench.protocol.schema import Episode
from pixelloop_bench.sim.camera import backproject, camera_pose, transform


class CostmapOracleAgent:
    name = "costmap-oracle"

    def __init__(self, **controller) -> None:
        self.driver = CostmapDriver(**controller)
        self.debug: dict = {}
        self.timings: dict[str, float] = {}

    def reset(self, episode: Episode, context: AgentContext) -> None:
        if context.privileged is None:
            raise ValueError("the costmap oracle needs the 'privileged' option")
        self.ctx = context
        self.oracle = context.privileged.oracle
        self.field = self.oracle.distance_field(episode.goal_position)
        self.driver.reset(context.sensor.camera_height)
        self.timings = {"costmap": 0.0, "control": 0.0}

    def live_costmap(self, depth: np.ndarray) -> np.ndarray:
        x, y, yaw = self.ctx.privileged.pose()
        grid = self.oracle.grid
        pose = camera_pose(x, y, yaw, grid.ground_z + self.ctx.sensor.camera_height)
        world = transform(pose, backproject(depth, self.ctx.intrinsics))
        ok = np.isfinite(world[..., 0])
        out = np.full(depth.shape, np.inf)
        rows, cols = grid.world_to_cell(world[ok][:, :2])
        inside = grid.in_bounds(rows, cols)
        vals = np.full(len(rows), np.inf)
        vals[inside] = self.field[rows[inside], cols[inside]]
        out[ok] = vals
        return out

    def act(self, observation: dict) -> np.ndarray:
        t0 = time.perf_counter()
        depth = np.where(observation["depth"] > 0, observation["depth"], np.nan)
        costmap = self.live_costmap(depth)
        t1 = time.perf_counter()
        action, debug = self.driver.act(
            costmap, depth, self.ctx.intrinsics, observation["odometry"]
        )
        self.debug = {"costmap": costmap, **debug}
        self.timings["costmap"] += t1 - t0
        self.timings["control"] += time.perf_counter() - t1
        return action

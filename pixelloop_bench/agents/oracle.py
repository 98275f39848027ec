"""The oracle agent: follows the geodesic shortest path with the live ground-truth pose.
It needs the `privileged` option (pose + geodesic oracle) and exists to check that episodes
are feasible and to bound what any agent can score."""

from __future__ import annotations

import time

import numpy as np

from pixelloop_bench.agents.base import AgentContext
from pixelloop_bench.protocol.schema import Episode
from pixelloop_bench.sim.pursuit import PurePursuit, geodesic_follower


class OracleAgent:
    name = "oracle"
    needs_privileged = True

    def __init__(self) -> None:
        self.debug: dict = {}
        self.timings: dict[str, float] = {}
        self._follower: PurePursuit | None = None

    def reset(self, episode: Episode, context: AgentContext) -> None:
        if context.privileged is None:
            raise ValueError(
                "the oracle agent needs the 'privileged' option (ground-truth "
                "pose and geodesic oracle)"
            )
        self._pose = context.privileged.pose
        oracle = context.privileged.oracle
        t0 = time.perf_counter()
        self._follower = geodesic_follower(oracle, episode.start_pose[:2], episode.goal_position)
        if self._follower is None:
            raise ValueError(f"{episode.id}: no path from start to goal")
        self.timings = {"plan": time.perf_counter() - t0, "control": 0.0}

    def act(self, observation: dict) -> np.ndarray:
        t0 = time.perf_counter()
        x, y, yaw = self._pose()
        forward, turn = self._follower.act(x, y, yaw)
        self.timings["control"] += time.perf_counter() - t0
        return np.array([forward, turn], np.float32)

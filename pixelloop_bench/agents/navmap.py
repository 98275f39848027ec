"""What a map-based agent is given for one scene: the map run's images with sensor depth, its
loop pairs, its pixel-level map and goal plans. Built lazily, cached on disk, and shared by
all episodes of the scene in one worker (the runner keeps one per scene)."""

from __future__ import annotations

from functools import cached_property
from pathlib import Path

import numpy as np

from pixelloop_bench.mapping.maprun import MapRun
from pixelloop_bench.perception.types import View
from pixelloop_bench.protocol.schema import Episode
from pixelloop_bench.sim.camera import SensorSettings


class NavMap:
    def __init__(
        self,
        run: MapRun,
        loop_source: str,
        matcher: str,
        depth: str,
        cache_dir: str | Path | None = None,
    ) -> None:
        self.run = run
        self.loop_source, self.matcher_name, self.depth_name = loop_source, matcher, depth
        self.cache_dir = cache_dir
        self.shared: dict = {}  # per-scene state of agents (e.g. map-frame features)
        self._views: dict[int, View] = {}  # decoded map frames, read once per scene

    @cached_property
    def loops(self):
        from pixelloop_bench.eval.maps import run_loops

        return run_loops(self.loop_source, self.run, self.depth_name, self.cache_dir)

    @cached_property
    def loop_partners(self) -> dict[int, list[int]]:
        """Frame -> frames it closes a loop with."""
        out: dict[int, list[int]] = {}
        for i, j in self.loops.as_tuples():
            out.setdefault(i, []).append(j)
            out.setdefault(j, []).append(i)
        return out

    @cached_property
    def ground_truth(self) -> bool:
        """Whether the map's matcher is a ground-truth backend (views carry poses)."""
        from pixelloop_bench.perception.registry import matcher_uses_ground_truth

        return matcher_uses_ground_truth(self.matcher_name)

    @cached_property
    def graph(self):
        from pixelloop_bench.eval.maps import run_map

        run, cache = self.run, self.cache_dir
        return run_map(run, self.loop_source, self.matcher_name, self.depth_name, cache)

    @cached_property
    def planner(self):
        from pixelloop_bench.topo.plan import Planner
        from pixelloop_bench.topo.store import map_dir

        goals = map_dir(self.graph.meta["key"], self.cache_dir) / "goals"
        return Planner(self.graph, cache_size=3, cache_dir=goals)

    @cached_property
    def depth_model(self):
        from pixelloop_bench.perception.registry import get_depth_model

        return get_depth_model(self.depth_name)

    def goal(self, episode: Episode, sensor: SensorSettings):
        """The episode's goal pixel in the map run's image size."""
        from pixelloop_bench.topo.plan import Goal

        return Goal.scaled(
            episode.goal_frame, tuple(episode.goal_pixel), sensor.intrinsics, self.run.intrinsics
        )

    def goal_plan(self, episode: Episode, sensor: SensorSettings):
        """Node distances and map-frame costmaps towards the episode's goal pixel."""
        return self.planner.plan(self.goal(episode, sensor))

    def view(self, i: int) -> View:
        """Map frame i as the robot recorded it: RGB and sensor depth (the map's own); with a
        ground-truth matcher also its pose and rendered depth."""
        if i not in self._views:
            gt = self.ground_truth
            self._views[i] = View(
                rgb=self.run.rgb(i),
                depth=np.asarray(self.graph.depth[i]),
                intrinsics=self.run.intrinsics,
                frame_id=f"{self.run.key}/{i}",
                pose=self.run.poses[i] if gt else None,
                gt_depth=self.run.depth(i) if gt else None,
            )
        return self._views[i]

"""An object-graph agent in the manner of ObjectReact: the PixelLoop agent with the
object-level map (`topo/object_graph.py`) in place of the pixel-level one.

Map frames' costmaps are their regions painted with each region's path length to the goal's
region (the WayObject costmap), and the live costmap paints each live region with the median
cost its matched pixels carry from the reference: one cost per object, nothing filled in
between. Localization, the choice of reference, the controller, CARE, the stuck rule and the
optional parts (retrace, reverse, home) are the PixelLoop agent's, so that the two rows differ
by the map alone. ObjectReact's segmenter (SAM) and learnt controller are replaced by the
classical region segmenter and the analytic waypoint controller; this is not ObjectReact's
network.

The object graph is built once per scene and worker from the pixel-level map of the same loop
source (its matches join the objects of window and loop pairs) and kept in `navmap.shared`.
"""

from __future__ import annotations

import numpy as np

from pixelloop_bench.agents.pixelloop import PixelLoopAgent
from pixelloop_bench.perception.segmentation import RegionSegmenter
from pixelloop_bench.protocol.schema import Episode
from pixelloop_bench.topo.object_graph import (
    ObjectGraph,
    ObjectPlan,
    build_object_graph,
    paint_regions,
)


def build_object_map(
    graph, rgb_of, segmenter: dict | None = None, min_shared: int = 3
) -> ObjectGraph:
    """The object map of a pixel map as the agent builds it from its YAML settings
    (`segmenter`, `min_shared`); the costmap-MAE table scores this same map."""
    return build_object_graph(graph, rgb_of, RegionSegmenter(**(segmenter or {})), min_shared)


class ObjectGraphAgent(PixelLoopAgent):
    name = "object-graph"

    def __init__(self, segmenter: dict | None = None, min_shared: int = 3, **pixelloop) -> None:
        super().__init__(**pixelloop)
        self.segmenter_settings = dict(segmenter or {})
        self.segmenter = RegionSegmenter(**self.segmenter_settings)
        if min_shared < 1:
            raise ValueError(f"min_shared must be >= 1, got {min_shared}")
        self.min_shared = int(min_shared)

    def object_graph(self):
        """The scene's object graph for this segmenter (built on first use)."""
        key = ("object_graph", self.segmenter, self.min_shared)
        shared = self.navmap.shared
        if key not in shared:
            shared[key] = build_object_map(
                self.navmap.graph, self.navmap.run.rgb, self.segmenter_settings, self.min_shared
            )
        return shared[key]

    def goal_plan(self, episode: Episode) -> ObjectPlan:
        goal = self.navmap.goal(episode, self.ctx.sensor)
        return ObjectPlan(self.object_graph(), goal)

    def live_costmap(self, depth: np.ndarray, pixels: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Each live region painted with the median of its matched pixels' costs."""
        labels = self.segmenter.segment(self._view.rgb, depth)
        return paint_regions(labels, pixels, values)

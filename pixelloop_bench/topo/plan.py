"""Planning on a topological map: distances from a goal pixel to every node (Dijkstra) and the
dense costmaps of the map frames; the same fill for the query costmap of a live image.

A goal is a pixel of a map frame. If that pixel is an observation, its node is the source. If
not, a goal node is added, linked to every observation of the goal frame by the 3-D distance
between their points (the goal pixel needs sensor depth; if it has none, the nearest pixel with
depth is used and `GoalPlan.snapped` says so). The goal is also a site of its frame's
costmap, with cost 0.
"""

from __future__ import annotations

import io
import math
from collections import OrderedDict
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from pixelloop_bench.cache_integrity import intact_file
from pixelloop_bench.io import atomic_write_bytes
from pixelloop_bench.sim.camera import Intrinsics
from pixelloop_bench.topo.costmap import fill_costmaps
from pixelloop_bench.topo.graph import MIN_EDGE, TopoGraph


@dataclass(frozen=True)
class Goal:
    """A goal pixel (u, v) of map frame `frame`, at the map's resolution."""

    frame: int
    pixel: tuple[int, int]

    @classmethod
    def scaled(cls, frame: int, pixel: tuple[int, int], src: Intrinsics, dst: Intrinsics) -> Goal:
        """A goal given at another resolution (e.g. the protocol's 160x120); continuous image
        coordinates scale with the size (as `Intrinsics.scaled`), rounded to a pixel."""
        u = min(dst.width - 1, max(0, round(pixel[0] * dst.width / src.width)))
        v = min(dst.height - 1, max(0, round(pixel[1] * dst.height / src.height)))
        return cls(int(frame), (int(u), int(v)))

    @property
    def key(self) -> str:
        return f"f{self.frame}-u{self.pixel[0]}-v{self.pixel[1]}"


def dijkstra_from(adjacency: csr_matrix, source: int) -> np.ndarray:
    """(N,) shortest-path distances from `source` (symmetric adjacency); inf = unreachable."""
    return dijkstra(adjacency, directed=True, indices=int(source))


def nearest_depth_pixel(depth: np.ndarray, pixel: tuple[int, int]) -> tuple[int, int] | None:
    """The pixel itself if it has depth, else the nearest (image distance, then raster order)
    pixel that has; None when the image has no depth at all."""
    u, v = pixel
    ok = np.isfinite(depth) & (depth > 0)
    if ok[v, u]:
        return (u, v)
    vv, uu = np.nonzero(ok)
    if len(vv) == 0:
        return None
    k = int(np.argmin((uu - u) ** 2 + (vv - v) ** 2))
    return (int(uu[k]), int(vv[k]))


class GoalPlan:
    """Node distances and map-frame costmaps for one goal. Costmaps are filled lazily per
    frame (`costmap`) or for the whole map at once (`all_costmaps`, cached)."""

    def __init__(self, planner: Planner, goal: Goal, node_dist: np.ndarray, site, snapped: bool):
        self.planner = planner
        self.goal = goal
        self.node_dist = node_dist
        self.snapped = snapped
        self._site = site  # (frame, pixel, point) of the goal pseudo-observation, or None
        self._all: np.ndarray | None = None
        self._frames: dict[int, np.ndarray] = {}

    @property
    def graph(self) -> TopoGraph:
        return self.planner.graph

    @cached_property
    def obs_dist(self) -> np.ndarray:
        """(O,) distance of every observation's node to the goal."""
        return self.node_dist[self.graph.obs_node]

    def all_costmaps(self) -> np.ndarray:
        """(F, H, W) float32 costmaps of every map frame (metres to the goal, inf where there
        is no depth or no way to the goal)."""
        if self._all is None:
            g = self.graph
            self._all = fill_costmaps(
                g.depth,
                g.intrinsics,
                g.frame_start,
                g.obs_pixel,
                g.obs_point,
                self.obs_dist,
                self._site,
            )
        return self._all

    def costmap(self, frame: int) -> np.ndarray:
        """(H, W) float32 costmap of one map frame."""
        if self._all is not None:
            return self._all[frame]
        if frame not in self._frames:
            g = self.graph
            s = g.frame_slice(frame)
            site = None
            if self._site is not None and self._site[0] == frame:
                site = (0, self._site[1], self._site[2])
            self._frames[frame] = fill_costmaps(
                g.depth[frame : frame + 1],
                g.intrinsics,
                np.array([0, s.stop - s.start]),
                g.obs_pixel[s],
                g.obs_point[s],
                self.obs_dist[s],
                site,
            )[0]
        return self._frames[frame]

    def save(self, path: str | Path) -> None:
        """Node distances (float64) as compressed npz. Costmaps are not stored: they are
        filled again from the distances when needed (about 0.2 s for a whole map at 160 x 120,
        or a frame at a time), so a cached plan gives exactly the costmaps of a fresh one."""
        buf = io.BytesIO()
        np.savez_compressed(buf, node_dist=self.node_dist, snapped=self.snapped)
        atomic_write_bytes(path, buf.getvalue(), seal=True)


class Planner:
    """Plans goals on one map; keeps an LRU of goal plans (and, with `cache_dir`, goal plans
    on disk: `<cache_dir>/<goal key>.npz`)."""

    def __init__(
        self, graph: TopoGraph, cache_size: int = 4, cache_dir: str | Path | None = None
    ) -> None:
        self.graph = graph
        self.cache_size = int(cache_size)
        self.cache_dir = Path(cache_dir) if cache_dir is not None else None
        self._plans: OrderedDict[Goal, GoalPlan] = OrderedDict()

    def plan(self, goal: Goal) -> GoalPlan:
        if goal in self._plans:
            self._plans.move_to_end(goal)
            return self._plans[goal]
        plan = self._load(goal) or self._compute(goal)
        if self.cache_size:
            self._plans[goal] = plan
            while len(self._plans) > self.cache_size:
                self._plans.popitem(last=False)
        return plan

    def _disk_path(self, goal: Goal) -> Path | None:
        return None if self.cache_dir is None else self.cache_dir / f"{goal.key}.npz"

    def _load(self, goal: Goal) -> GoalPlan | None:
        path = self._disk_path(goal)
        if path is None or not intact_file(path):
            return None
        with np.load(path) as z:
            dist, snapped = z["node_dist"], bool(z["snapped"])
        return GoalPlan(self, goal, dist, self.goal_site(goal)[2], snapped)

    def _compute(self, goal: Goal) -> GoalPlan:
        node, edges, site, snapped = self.goal_site(goal)
        g = self.graph
        if node is not None:
            dist = dijkstra_from(g.adjacency, node)
        elif edges is None:
            dist = np.full(g.num_nodes, math.inf)
        else:
            nodes, weights = edges
            n = g.num_nodes
            adj = g.adjacency
            # One extra row (goal -> observations' nodes); distances from the goal never need
            # the edges back into it.
            order = np.argsort(nodes, kind="stable")
            indptr = np.append(adj.indptr, adj.indptr[-1] + len(nodes))
            aug = csr_matrix(
                (
                    np.concatenate([adj.data, weights[order]]),
                    np.concatenate([adj.indices, nodes[order].astype(adj.indices.dtype)]),
                    indptr,
                ),
                shape=(n + 1, n + 1),
            )
            dist = dijkstra_from(aug, n)[:n]
        plan = GoalPlan(self, goal, dist, site, snapped)
        path = self._disk_path(goal)
        if path is not None:
            plan.save(path)
        return plan

    def goal_site(self, goal: Goal):
        """(source node or None, (nodes, weights) of a new goal node or None, goal site for the
        costmap or None, snapped)."""
        g = self.graph
        f = int(goal.frame)
        if not 0 <= f < g.num_frames:
            raise IndexError(f"goal frame {f} out of range for a map of {g.num_frames} frames")
        pixel = nearest_depth_pixel(g.depth[f], goal.pixel)
        if pixel is None:
            return None, None, None, False
        snapped = pixel != tuple(goal.pixel)
        obs = g.find_observation(f, *pixel)
        if obs is not None:
            return int(g.obs_node[obs]), None, None, snapped
        intr = g.intrinsics
        z = float(g.depth[f][pixel[1], pixel[0]])
        point = np.array(
            [(pixel[0] - intr.cx) / intr.fx * z, (pixel[1] - intr.cy) / intr.fy * z, z]
        )
        s = g.frame_slice(f)
        if s.stop == s.start:
            return None, None, (f, pixel, point), snapped
        w = np.linalg.norm(g.obs_point[s].astype(np.float64) - point, axis=1)
        nodes = g.obs_node[s].astype(np.int64)
        # Several observations of one node: keep the shortest link.
        order = np.lexsort((w, nodes))
        first = np.ones(len(order), bool)
        first[1:] = nodes[order][1:] != nodes[order][:-1]
        keep = order[first]
        return None, (nodes[keep], np.maximum(w[keep], MIN_EDGE)), (f, pixel, point), snapped


def query_costmap(
    query_depth: np.ndarray,
    intrinsics: Intrinsics,
    query_pixels: np.ndarray,
    values: np.ndarray,
) -> np.ndarray:
    """(H, W) float32 costmap of a live image from its matches to a map frame: matched pixels
    get `values` (the map frame's costmap at the matched pixels; the lowest for a pixel matched
    twice), every other pixel with depth min_j (|P(p) - P(j)| + values_j) over the matched
    pixels j that have depth and a finite value, pixels without depth inf."""
    pixels = np.asarray(query_pixels, np.int64).reshape(-1, 2)
    values = np.asarray(values, np.float64).reshape(-1)
    if len(values) != len(pixels):
        raise ValueError(f"{len(pixels)} pixels but {len(values)} values")
    depth = np.asarray(query_depth, np.float32)
    h, w = depth.shape
    if len(pixels):
        inside = (pixels[:, 0] >= 0) & (pixels[:, 0] < w) & (pixels[:, 1] >= 0) & (pixels[:, 1] < h)
        if not inside.all():
            raise ValueError("query pixels must lie inside the image")
    values = np.where(np.isnan(values), np.inf, values)
    # One value per pixel: the lowest.
    flat = pixels[:, 1] * w + pixels[:, 0]
    order = np.lexsort((values, flat))
    first = np.ones(len(order), bool)
    first[1:] = flat[order][1:] != flat[order][:-1]
    pixels, values = pixels[order[first]], values[order[first]]
    z = depth[pixels[:, 1], pixels[:, 0]].astype(np.float64)
    pts = np.column_stack(
        [
            (pixels[:, 0] - intrinsics.cx) / intrinsics.fx * z,
            (pixels[:, 1] - intrinsics.cy) / intrinsics.fy * z,
            z,
        ]
    )
    return fill_costmaps(depth[None], intrinsics, np.array([0, len(pixels)]), pixels, pts, values)[
        0
    ]

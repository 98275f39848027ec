"""Ground-truth reference costmaps for the costmap MAE.

* Geodesic: every pixel is back-projected with the rendered depth and the camera pose, its
  (x, y) snapped to the nearest navigable cell of the navigation grid within 1 m (else the
  pixel is invalid, nan), and its cost is the geodesic distance from that cell to the goal
  position (one fast-marching `distance_field(goal)` per goal, read per pixel; unreachable =
  inf). The snapping is goal-independent and computed once per run (`GeodesicSnap`).
  "Nearest cell" is measured from the centre of the cell the point falls in (a Euclidean
  distance transform of the grid), so the snap is exact up to half a cell.
* GT correspondence: the same pixel-level map built from the `gt` matcher and `gt` depth
  (`gt_graph`), planned like any other map.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

from pixelloop_bench.mapping.maprun import MapRun
from pixelloop_bench.perception.depth import GTDepth
from pixelloop_bench.perception.gt_matcher import GTMatcher
from pixelloop_bench.scenes.scene import Scene
from pixelloop_bench.sim.camera import backproject
from pixelloop_bench.topo.graph import DEFAULT_WINDOW, TopoGraph
from pixelloop_bench.topo.store import ensure_graph

SNAP_RADIUS = 1.0  # metres


@dataclass
class GeodesicSnap:
    """For every pixel of every frame of a run, the flat index of its navigable cell (-1 when
    it has no rendered depth or no navigable cell within SNAP_RADIUS)."""

    cells: np.ndarray  # (F, H, W) int32

    @classmethod
    def build(cls, scene: Scene, run: MapRun, radius: float = SNAP_RADIUS) -> GeodesicSnap:
        grid = scene.navgrid
        ny, nx = grid.shape
        dist, (ri, ci) = ndimage.distance_transform_edt(~grid.navigable, return_indices=True)
        near = np.where(dist * grid.cell_size <= radius, ri * nx + ci, -1).astype(np.int64)
        intr = run.intrinsics
        cells = np.full((len(run), intr.height, intr.width), -1, np.int32)
        origin = np.asarray(grid.origin)
        for i in range(len(run)):
            pts = backproject(run.depth(i), intr)
            world = pts @ run.poses[i][:3, :3].T + run.poses[i][:3, 3]
            ok = np.isfinite(world[..., 0])
            g = (world[..., :2][ok] - origin) / grid.cell_size
            c, r = np.floor(g[:, 0]).astype(np.int64), np.floor(g[:, 1]).astype(np.int64)
            inside = (r >= 0) & (r < ny) & (c >= 0) & (c < nx)
            cell = np.full(len(r), -1, np.int64)
            cell[inside] = near[r[inside], c[inside]]
            frame = cells[i]
            frame[ok] = cell
        return cls(cells)

    def costmaps(self, field: np.ndarray, frames: np.ndarray | None = None) -> np.ndarray:
        """(F', H, W) float32 geodesic costs from a distance field: nan = invalid pixel,
        inf = unreachable."""
        cells = self.cells if frames is None else self.cells[frames]
        flat = np.append(np.asarray(field, np.float32).reshape(-1), np.float32(np.nan))
        return flat[np.where(cells >= 0, cells, len(flat) - 1)]


def geodesic_costmaps(
    scene: Scene, snap: GeodesicSnap, goal_position: Sequence[float]
) -> np.ndarray:
    """(F, H, W) geodesic costmaps of every frame of a run for one goal position."""
    field = scene.oracle.distance_field(np.asarray(goal_position, np.float64))
    return snap.costmaps(field)


def gt_graph(
    run: MapRun,
    loop_pairs: Iterable[Sequence[int]] = (),
    window: int = DEFAULT_WINDOW,
    cache_dir: str | Path | None = None,
) -> TopoGraph:
    """The GT-correspondence map of a run: `gt` matches, `gt` depth."""
    return ensure_graph(run, GTMatcher(), GTDepth(), loop_pairs, window, cache_dir)

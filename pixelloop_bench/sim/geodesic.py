"""Geodesic distances and shortest paths on a :class:`NavGrid` (in the spirit of Habitat's
PathFinder).

Distance fields come from fast marching (``skfmm.distance(phi, dx=cell_size, order=2)``) on the
navigable cells of the goal's island, all other cells masked.

Goal initialisation.  The classic "-1 in the goal cell, +1 elsewhere" start puts the zero level
set half a cell from the goal and biases every distance by about cell/2.  Instead ``phi`` is the
exact Euclidean distance from the continuous goal point to every cell centre minus a radius
``r0 = 1.5`` cells; fast marching measures the distance to that circle and ``r0`` is added back,
while cells inside the circle (and in line of sight of the goal) keep their exact Euclidean
distance.  1.5 cells is large enough that the goal's own cell is always inside the circle, small
enough to stay within the clearance the erosion leaves around any goal, and (unlike 1 or 2 cells)
never passes exactly through cell centres when the goal sits on a cell centre, which was measured
to double the error.  On an open 15 m grid the field is then within ~0.33 cell of the Euclidean
distance everywhere beyond 0.3 m (mean error ~0.02 cell).

Fast marching is less accurate where the front wraps around an obstacle corner: measured, it
overestimates by ~1 cell per 90 degrees turned (~2 cells for a U-turn around a wall end).  That
bias is below 1% on benchmark-scale paths, so :meth:`GeodesicOracle.geodesic_distance` reads the
field by default (fast enough to run every environment step); ``method="path"`` gives the
length of the any-angle path of :meth:`GeodesicOracle.find_path` (steepest descent of the
field, then line-of-sight string pulling), exact up to the cell discretisation of free space.
When the straight segment between the two points stays on navigable cells both return the exact
Euclidean distance.

Off-grid points.  ``a``, ``b`` and goals that are not on a navigable cell are snapped to the
nearest navigable cell centre when that lies within ``1.5 * cell_size`` (the point's cell touches
the navigable area); farther away the distance is ``inf`` and the path empty.  Navigable points
are used as given (not moved to their cell centre).
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
import skfmm
from scipy.spatial import cKDTree

from pixelloop_bench.sim.navgrid import NavGrid, as_points_xy

R0_CELLS = 1.5  # radius of the exact-Euclidean start circle, in cells
SNAP_CELLS = 1.5  # how far off-grid points are snapped, in cells
PULL_ROUNDS = 16  # maximum corner-cutting rounds in string pulling
_CUTS = 0.5 ** np.arange(1, 11)  # corner-cutting fractions tried, largest first
_DP_MAX_POINTS = 48  # string pulling: exact shortest sub-path when at most this many vertices
_BATCH_LOOKAHEAD = 32  # shortcut: test all remaining vertices at once when at most this many

# 8-neighbour moves (dr, dc) for steepest descent.
_MOVES = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])


class GeodesicOracle:
    """Geodesic queries on a navigation grid; distance fields are LRU-cached per goal."""

    def __init__(self, grid: NavGrid, cache_size: int = 64) -> None:
        if int(cache_size) != cache_size or cache_size < 0:
            raise ValueError(f"cache_size must be a non-negative integer, got {cache_size!r}")
        self.grid = grid
        self.cache_size = int(cache_size)
        self._fields: OrderedDict[tuple[int, int], _Field] = OrderedDict()
        ny, nx = grid.shape
        s = grid.cell_size
        self._xc = grid.origin[0] + (np.arange(nx) + 0.5) * s
        self._yc = grid.origin[1] + (np.arange(ny) + 0.5) * s
        self._nav_cells = np.flatnonzero(grid.navigable)
        self._island_cells: dict[int, np.ndarray] = {}
        self._kdtree: cKDTree | None = None

    # ---------------------------------------------------------------- point queries

    def is_navigable(self, p) -> bool:
        """Whether the point (x, y[, z]) lies on a navigable cell."""
        return bool(self.grid.contains(self._point(p, "p")))

    def island(self, p) -> int:
        """Island label of the cell under p, -1 when not navigable."""
        xy = self._point(p, "p")
        r, c = self.grid.world_to_cell(xy)
        if not self.grid.in_bounds(r, c):
            return -1
        return int(self.grid.islands[r, c])

    def snap_point(self, p, max_dist: float) -> np.ndarray | None:
        """Nearest navigable point (x, y, ground_z): p itself when navigable, else the nearest
        navigable cell centre; None when that is farther than ``max_dist``."""
        xy = self._point(p, "p")
        if not (math.isfinite(max_dist) and max_dist >= 0):
            raise ValueError(f"max_dist must be finite and >= 0, got {max_dist!r}")
        snapped = self._snap(xy, max_dist)
        return None if snapped is None else np.array([*snapped, self.grid.ground_z])

    def sample_navigable(self, rng: np.random.Generator, island: int | None = None) -> np.ndarray:
        """Centre (x, y, ground_z) of a uniformly drawn navigable cell, optionally of one island."""
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        cells = self._nav_cells if island is None else self._cells_of_island(island)
        flat = cells[rng.integers(len(cells))]
        r, c = np.unravel_index(flat, self.grid.shape)
        return np.array([self._xc[c], self._yc[r], self.grid.ground_z])

    # ---------------------------------------------------------------- distances

    def distance_field(self, goal) -> np.ndarray:
        """(ny, nx) geodesic distance (m) from every cell centre to ``goal``; inf where
        unreachable or not navigable (everywhere when the goal is farther than 1.5 cells from the
        navigable cells).  Cached (LRU) by goal rounded to 1 mm; the field is computed for the
        rounded goal and returned read-only."""
        return self._entry(goal, "goal").field

    def field_value(self, field: np.ndarray, p) -> float:
        """Bilinear interpolation of a distance field at the continuous point p over the finite
        values among the four surrounding cell centres; inf when none is finite."""
        xy = self._point(p, "p")
        s = self.grid.cell_size
        u = (xy[0] - self.grid.origin[0]) / s - 0.5
        v = (xy[1] - self.grid.origin[1]) / s - 0.5
        c0, r0 = math.floor(u), math.floor(v)
        fu, fv = u - c0, v - r0
        ny, nx = self.grid.shape
        total = weight = 0.0
        for dr, wr in ((0, 1 - fv), (1, fv)):
            for dc, wc in ((0, 1 - fu), (1, fu)):
                r, c = r0 + dr, c0 + dc
                w = wr * wc
                if w > 0 and 0 <= r < ny and 0 <= c < nx and math.isfinite(field[r, c]):
                    total += w * field[r, c]
                    weight += w
        return total / weight if weight > 1e-12 else math.inf

    def geodesic_distance(self, a, b, method: str = "field") -> float:
        """Shortest navigable path length (m) from a to b; inf when unreachable.

        Exact Euclidean distance when a sees b.  Otherwise ``method="field"`` (default) is the
        bilinear read of b's cached distance field at a (~0.2 ms; fast marching overestimates
        by about 1 cell per 90 degrees turned around an obstacle corner), the one definition the
        environment, the protocol and the metrics all use; ``method="path"`` returns the length
        of :meth:`find_path` (the taut string-pulled path, ~10 ms)."""
        if method not in ("path", "field"):
            raise ValueError(f"method must be 'path' or 'field', got {method!r}")
        pa = self._resolve(a, "a")
        pb = self._resolve(b, "b")
        if pa is None or pb is None or self.island(pa) != self.island(pb):
            return math.inf
        if self._visible(pa, pb[None])[0]:
            return float(np.hypot(*(pb - pa)))
        if method == "field":
            return self.field_value(self.distance_field(pb), pa)
        path = self._path_xy(pa, pb)
        return math.inf if path is None else _length(path)

    def find_path(self, a, b) -> np.ndarray:
        """(N, 3) any-angle polyline from a to b at ground height; first point a, last point b
        (snapped if off-grid); (0, 3) when unreachable.

        The cell path of steepest descent of b's distance field is shortened by line-of-sight
        string pulling (see :meth:`_string_pull`); every segment stays on navigable cells."""
        pa = self._resolve(a, "a")
        pb = self._resolve(b, "b")
        if pa is None or pb is None or self.island(pa) != self.island(pb):
            return np.zeros((0, 3))
        if self._visible(pa, pb[None])[0]:
            pts = np.stack([pa, pb])
        else:
            pts = self._path_xy(pa, pb)
            if pts is None:
                return np.zeros((0, 3))
        return np.column_stack([pts, np.full(len(pts), self.grid.ground_z)])

    # ---------------------------------------------------------------- internals

    @staticmethod
    def _point(p, name: str) -> np.ndarray:
        xy, single = as_points_xy(p, name)
        if not single:
            raise ValueError(f"{name} must be a single point (x, y) or (x, y, z)")
        return xy[0]

    def _snap(self, xy: np.ndarray, max_dist: float) -> np.ndarray | None:
        if self.grid.contains(xy):
            return xy.copy()
        if self._kdtree is None:
            r, c = np.unravel_index(self._nav_cells, self.grid.shape)
            self._kdtree = cKDTree(np.column_stack([self._xc[c], self._yc[r]]))
        dist, idx = self._kdtree.query(xy)
        if dist > max_dist:
            return None
        return np.asarray(self._kdtree.data[idx], dtype=np.float64)

    def _resolve(self, p, name: str) -> np.ndarray | None:
        """Navigable xy for p, snapped within SNAP_CELLS cells, else None."""
        return self._snap(self._point(p, name), SNAP_CELLS * self.grid.cell_size)

    def _cells_of_island(self, island: int) -> np.ndarray:
        if int(island) != island or not 0 <= island < self.grid.num_islands:
            raise ValueError(f"island must be in [0, {self.grid.num_islands}), got {island!r}")
        island = int(island)
        if island not in self._island_cells:
            self._island_cells[island] = np.flatnonzero(self.grid.islands == island)
        return self._island_cells[island]

    def _visible(self, p: np.ndarray, qs: np.ndarray) -> np.ndarray:
        """Whether each segment p -> qs[i] stays on navigable cells."""
        return self.grid.segments_navigable(np.broadcast_to(p, qs.shape), qs)

    def _entry(self, goal, name: str) -> _Field:
        """Cached field entry for ``goal`` (LRU by goal rounded to 1 mm)."""
        xy = self._point(goal, name)
        key = (int(np.rint(xy[0] * 1000)), int(np.rint(xy[1] * 1000)))
        entry = self._fields.get(key)
        if entry is not None:
            self._fields.move_to_end(key)
            return entry
        field = self._compute_field(np.array(key, dtype=np.float64) / 1000)
        field.setflags(write=False)
        entry = _Field(field)
        if self.cache_size:
            self._fields[key] = entry
            while len(self._fields) > self.cache_size:
                self._fields.popitem(last=False)
        return entry

    def _compute_field(self, goal: np.ndarray) -> np.ndarray:
        """Fast-marching field to ``goal`` over its island (see the module docstring)."""
        grid = self.grid
        s = grid.cell_size
        field = np.full(grid.shape, np.inf)
        snapped = self._snap(goal, SNAP_CELLS * s)
        if snapped is None:
            return field
        gr, gc = grid.world_to_cell(snapped)
        domain = grid.islands == grid.islands[gr, gc]
        euclid = np.hypot(self._xc[None, :] - snapped[0], self._yc[:, None] - snapped[1])
        r0 = R0_CELLS * s
        inner = domain & (euclid <= r0)
        ir, ic = np.nonzero(inner)
        seen = self._visible(snapped, np.column_stack([self._xc[ic], self._yc[ir]]))
        phi = euclid - r0
        # Inner cells hidden behind an obstacle are put outside the circle, for fast marching.
        phi[ir[~seen], ic[~seen]] = s
        inner[ir[~seen], ic[~seen]] = False
        try:
            d = skfmm.distance(np.ma.MaskedArray(phi, ~domain), dx=s, order=2)
            reached = domain & ~np.ma.getmaskarray(d)
            field[reached] = np.asarray(d)[reached] + r0
        except ValueError:  # no zero contour: the goal's island lies inside the start circle
            pass
        field[inner] = euclid[inner]
        return field

    def _path_xy(self, pa: np.ndarray, pb: np.ndarray) -> np.ndarray | None:
        """Taut (N, 2) path from pa to pb (both navigable, same island), None if unreachable."""
        entry = self._entry(pb, "b")
        r, c = self.grid.world_to_cell(pa)
        if not math.isfinite(entry.field[r, c]):
            return None
        down = entry.downhill()
        cells = [r * self.grid.shape[1] + c]
        while down[cells[-1]] >= 0:
            cells.append(int(down[cells[-1]]))
        rows, cols = np.unravel_index(np.array(cells), self.grid.shape)
        centres = np.column_stack([self._xc[cols], self._yc[rows]])
        if not self._visible(centres[-1], pb[None])[0]:
            return None  # descent ended away from the goal (not expected)
        return self._string_pull(np.vstack([pa, centres, pb]))

    def _string_pull(self, pts: np.ndarray) -> np.ndarray:
        """Shorten a polyline of mutually visible consecutive points: greedy line-of-sight
        shortcuts, then rounds of visibility-constrained corner cutting, each followed by the
        shortest sub-path over the resulting vertices; this pulls the vertices off the cell
        centres onto the obstacle corners.  Stops when the length no longer improves."""
        pts = self._shortcut(pts)
        tol = 0.02 * self.grid.cell_size
        for _ in range(PULL_ROUNDS):
            if len(pts) <= 2:
                break
            cut = self._cut_corners(pts)
            cut = self._best_subpath(cut) if len(cut) <= _DP_MAX_POINTS else self._shortcut(cut)
            improved = _length(cut) < _length(pts) - tol
            if _length(cut) < _length(pts):
                pts = cut
            if not improved:
                break
        return pts

    def _best_subpath(self, pts: np.ndarray) -> np.ndarray:
        """Shortest path from first to last point through a subsequence of ``pts`` whose
        consecutive points see each other (all pairs tested in one batch)."""
        n = len(pts)
        ii, jj = np.triu_indices(n, k=1)
        seen = np.zeros((n, n), dtype=bool)
        seen[ii, jj] = self.grid.segments_navigable(pts[ii], pts[jj])
        seen[np.arange(n - 1), np.arange(1, n)] = True  # consecutive points see each other
        gap = np.linalg.norm(pts[:, None] - pts[None], axis=2)
        best = np.full(n, np.inf)
        best[0] = 0.0
        parent = np.zeros(n, dtype=np.intp)
        for j in range(1, n):
            cost = np.where(seen[:j, j], best[:j] + gap[:j, j], np.inf)
            parent[j] = int(np.argmin(cost))
            best[j] = cost[parent[j]]
        order = [n - 1]
        while order[-1] != 0:
            order.append(int(parent[order[-1]]))
        return pts[order[::-1]]

    def _shortcut(self, pts: np.ndarray) -> np.ndarray:
        """Greedy: from each kept vertex jump to the farthest later vertex in sight (all later
        vertices are tested when few remain, else a galloping + binary search finds the first
        point where the line of sight breaks)."""
        keep = [0]
        i = 0
        last = len(pts) - 1
        while i < last:
            if last - i <= _BATCH_LOOKAHEAD:
                seen = self._visible(pts[i], pts[i + 1 :])
                i = i + 1 + int(np.flatnonzero(seen)[-1]) if seen.any() else i + 1
            else:
                i = self._gallop(pts, i)
            keep.append(i)
        return pts[keep]

    def _gallop(self, pts: np.ndarray, i: int) -> int:
        last = len(pts) - 1
        probes = np.unique(np.minimum(i + 2 ** np.arange(int(math.log2(last - i)) + 2), last))
        ok = self._visible(pts[i], pts[probes])
        if ok.all():
            return last
        first_bad = int(np.argmin(ok))
        lo = int(probes[first_bad - 1]) if first_bad else i + 1  # i + 1 is always in sight
        hi = int(probes[first_bad])
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if self._visible(pts[i], pts[mid][None])[0]:
                lo = mid
            else:
                hi = mid
        return lo

    def _cut_corners(self, pts: np.ndarray) -> np.ndarray:
        """Replace every interior vertex v by the two points v + t (prev - v), v + t (next - v)
        for the largest t in _CUTS (<= 1/2, so neighbouring cuts never cross) whose connecting
        segment is in sight; sub-segments of visible segments are visible, so the path stays
        valid.  Vertices with no visible cut are kept."""
        v = pts[1:-1]
        n = len(v)
        t = _CUTS[None, :, None]
        a = (v[:, None] + t * (pts[:-2] - v)[:, None]).reshape(-1, 2)
        b = (v[:, None] + t * (pts[2:] - v)[:, None]).reshape(-1, 2)
        ok = self.grid.segments_navigable(a, b).reshape(n, len(_CUTS))
        k = np.argmax(ok, axis=1)
        a = a.reshape(n, -1, 2)[np.arange(n), k]
        b = b.reshape(n, -1, 2)[np.arange(n), k]
        cut = ok.any(axis=1)
        out = [pts[:1]]
        for i in range(n):
            out.append(np.stack([a[i], b[i]]) if cut[i] else v[i : i + 1])
        out.append(pts[-1:])
        return np.vstack(out)


class _Field:
    """Cached distance field with its lazily computed steepest-descent pointers."""

    def __init__(self, field: np.ndarray) -> None:
        self.field = field
        self._down: np.ndarray | None = None

    def downhill(self) -> np.ndarray:
        """Flat index of the steepest-descent 8-neighbour of each cell (-1 at the minimum and on
        unreached cells); diagonal steps only when both side cells are reached, so consecutive
        cell centres always see each other."""
        if self._down is None:
            f = self.field
            ny, nx = f.shape
            pad = np.full((ny + 2, nx + 2), np.inf)
            pad[1:-1, 1:-1] = f
            flat = np.arange(ny * nx).reshape(ny, nx)
            best = np.zeros(f.shape)
            down = np.full(f.shape, -1, dtype=np.intp)
            with np.errstate(invalid="ignore"):
                for dr, dc in _MOVES:
                    val = pad[1 + dr : 1 + dr + ny, 1 + dc : 1 + dc + nx]
                    if dr and dc:
                        sides = np.isfinite(pad[1 + dr : 1 + dr + ny, 1 : 1 + nx]) & np.isfinite(
                            pad[1 : 1 + ny, 1 + dc : 1 + dc + nx]
                        )
                        val = np.where(sides, val, np.inf)
                    slope = (f - val) / math.hypot(dr, dc)
                    better = np.isfinite(f) & np.isfinite(val) & (slope > best)
                    best[better] = slope[better]
                    down[better] = (flat + dr * nx + dc)[better]
            self._down = down.ravel()
        return self._down


def _length(pts: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())

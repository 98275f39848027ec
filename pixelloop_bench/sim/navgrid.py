"""Top-down navigation grid built from a scene mesh.

A cell is navigable when it has floor at ground height, nothing in the column above it up to the
agent height, and its centre is farther than ``agent_radius`` from every blocked cell centre
(erosion by the closed disc); 4-connected islands smaller than ``min_island_area`` are dropped.
Only triangles in the two height bands that matter are kept (cheap z-range test) and the few
crossing a band plane are clipped to it (``trimesh.intersections.slice_faces_plane``).  The grid
is then built by exact, vectorised 2-D rasterisation of the triangles projected on the ground:

* floor cells: cells whose centre lies inside an upward-facing triangle within the floor band;
* blocked cells: every cell touched by an obstacle triangle inside the clearance band (triangle
  edges are rasterised as a "supercover", i.e. every cell the edge passes through, so a vertical
  wall face, whose projection is a segment of zero area, blocks a gap-free 4-connected line of
  cells; the interior of non-degenerate projections is filled by a cell-centre test).

This is exact rather than sampled: a thin wall or a 4 cm table leg always blocks every cell it
crosses, whatever its orientation, and there are no diagonal leaks between rooms.

Cells are centred on the lattice ``cell_size * Z^2`` (the grid origin is offset by half a cell), so
geometry at round coordinates sits on cell centres rather than on cell boundaries.

Known limitation: the inside of a closed object standing on the floor and taller than the agent
(a thick hollow wall, a wardrobe) has floor and an empty column, so it becomes a small island of
its own unless ``min_island_area`` drops it; sample episodes from island 0 (the largest).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import trimesh
from scipy import ndimage
from trimesh.intersections import slice_faces_plane

# Faces with a unit normal z-component above this count as upward-facing horizontal (about 25 deg).
FLOOR_MIN_NORMAL_Z = 0.9
# A level holding at least this share of the largest level's upward area can be the ground.
GROUND_LEVEL_SHARE = 0.5
# Empty cells kept around the floor so that erosion also acts at the grid border.
_PAD_CELLS = 2
# Tolerance in grid units (cells) for "touching" tests in the rasterisers.
_TOUCH = 1e-7
# Maximum number of candidate cells expanded at once (bounds temporary memory).
_CHUNK = 2_000_000
# Largest grid built (a 400 m x 400 m floor at 5 cm); beyond that memory use gets out of hand.
_MAX_CELLS = 64_000_000


@dataclass(frozen=True)
class NavGridConfig:
    """Parameters of the navigation grid (metres)."""

    cell_size: float = 0.05
    agent_height: float = 1.5
    agent_radius: float = 0.1
    floor_tolerance: float = 0.05
    ground_height: float | None = None
    min_island_area: float = 0.25

    def __post_init__(self) -> None:
        for name in ("cell_size", "agent_height", "floor_tolerance"):
            value = getattr(self, name)
            if not _is_real(value) or not math.isfinite(value) or value <= 0:
                raise ValueError(
                    f"NavGridConfig.{name} must be a positive finite number, got {value!r}"
                )
        for name in ("agent_radius", "min_island_area"):
            value = getattr(self, name)
            if not _is_real(value) or not math.isfinite(value) or value < 0:
                raise ValueError(
                    f"NavGridConfig.{name} must be a non-negative finite number, got {value!r}"
                )
        if self.agent_height <= self.floor_tolerance:
            raise ValueError(
                f"NavGridConfig.agent_height ({self.agent_height}) must exceed "
                f"floor_tolerance ({self.floor_tolerance})"
            )
        gh = self.ground_height
        if gh is not None and (not _is_real(gh) or not math.isfinite(gh)):
            raise ValueError(f"NavGridConfig.ground_height must be None or finite, got {gh!r}")


def _is_real(value: object) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


DEFAULT_CONFIG = NavGridConfig()


@dataclass(frozen=True, eq=False)
class NavGrid:
    """Boolean top-down navigability grid with island labels.

    ``navigable[r, c]`` covers the square of side ``cell_size`` centred at
    ``(origin[0] + (c + .5) * cell_size, origin[1] + (r + .5) * cell_size)``.  Arrays are stored
    read-only so that caches built on top of a grid stay valid.
    """

    navigable: np.ndarray
    islands: np.ndarray
    origin: tuple[float, float]
    cell_size: float
    ground_z: float
    config: NavGridConfig
    _cache: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        nav = np.array(self.navigable, dtype=bool)
        isl = np.array(self.islands, dtype=np.int32)
        if nav.ndim != 2 or nav.shape != isl.shape:
            raise ValueError(
                f"navigable and islands must be 2-D with equal shapes, got {nav.shape}, {isl.shape}"
            )
        if not np.array_equal(nav, isl >= 0):
            raise ValueError("islands must be >= 0 exactly where navigable is True")
        nav.setflags(write=False)
        isl.setflags(write=False)
        object.__setattr__(self, "navigable", nav)
        object.__setattr__(self, "islands", isl)
        object.__setattr__(self, "origin", (float(self.origin[0]), float(self.origin[1])))
        object.__setattr__(self, "cell_size", float(self.cell_size))
        object.__setattr__(self, "ground_z", float(self.ground_z))

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx)."""
        return self.navigable.shape

    @property
    def num_islands(self) -> int:
        return int(self.islands.max()) + 1 if self.navigable.any() else 0

    def world_to_cell(self, xy: np.ndarray) -> tuple:
        """Cell (row, col) containing world point(s); ints for one point, int arrays for (N, k)."""
        pts, single = as_points_xy(xy, "xy")
        g = (pts - np.asarray(self.origin)) / self.cell_size
        cols = np.floor(g[:, 0]).astype(np.intp)
        rows = np.floor(g[:, 1]).astype(np.intp)
        if single:
            return int(rows[0]), int(cols[0])
        return rows, cols

    def cell_to_world(self, rows, cols) -> np.ndarray:
        """World (x, y) of cell centres: (2,) for scalar indices, (N, 2) otherwise."""
        r = np.asarray(rows)
        c = np.asarray(cols)
        x = self.origin[0] + (c + 0.5) * self.cell_size
        y = self.origin[1] + (r + 0.5) * self.cell_size
        out = np.stack(np.broadcast_arrays(x, y), axis=-1).astype(np.float64)
        return out if out.ndim == 1 else out.reshape(-1, 2)

    def in_bounds(self, rows, cols):
        """Whether cell indices lie inside the grid (bool or bool array)."""
        r = np.asarray(rows)
        c = np.asarray(cols)
        ny, nx = self.shape
        ok = (r >= 0) & (r < ny) & (c >= 0) & (c < nx)
        return bool(ok) if ok.ndim == 0 else ok

    def contains(self, xy: np.ndarray):
        """Whether world point(s) lie on a navigable cell (bool or bool array)."""
        pts, single = as_points_xy(xy, "xy")
        rows, cols = self.world_to_cell(pts)
        ok = self.in_bounds(rows, cols)
        out = np.zeros(len(pts), dtype=bool)
        out[ok] = self.navigable[rows[ok], cols[ok]]
        return bool(out[0]) if single else out

    def clearance(self) -> np.ndarray:
        """Distance (m) from each cell centre to the nearest non-navigable cell centre (cached).

        Zero on non-navigable cells.  The grid always has a non-navigable border, so the distance is
        well defined everywhere.
        """
        if "clearance" not in self._cache:
            dist = ndimage.distance_transform_edt(self.navigable) * self.cell_size
            dist.setflags(write=False)
            self._cache["clearance"] = dist
        return self._cache["clearance"]

    def area(self) -> float:
        """Navigable area in m^2."""
        return float(self.navigable.sum()) * self.cell_size**2

    def segments_navigable(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """For each segment starts[i] -> ends[i] (world xy), whether every cell it touches is
        navigable.  Conservative: grazing the corner of a blocked cell counts as touching it."""
        a, _ = as_points_xy(starts, "starts")
        b, _ = as_points_xy(ends, "ends")
        a, b = np.broadcast_arrays(a, b)
        o = np.asarray(self.origin)
        seg, rows, cols = supercover_cells((a - o) / self.cell_size, (b - o) / self.cell_size)
        ok = self.in_bounds(rows, cols)
        good = np.zeros(len(rows), dtype=bool)
        good[ok] = self.navigable[rows[ok], cols[ok]]
        n_bad = np.bincount(seg[~good], minlength=len(a))
        return n_bad == 0

    def save(self, path: str | os.PathLike) -> None:
        """Write a compressed .npz atomically (temporary file in the same folder + os.replace)."""
        path = Path(path)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez_compressed(
                    f,
                    navigable=self.navigable,
                    islands=self.islands,
                    origin=np.asarray(self.origin, dtype=np.float64),
                    cell_size=np.float64(self.cell_size),
                    ground_z=np.float64(self.ground_z),
                    config=np.str_(json.dumps(asdict(self.config))),
                )
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    @classmethod
    def load(cls, path: str | os.PathLike) -> NavGrid:
        """Read a grid written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as data:
            return cls(
                navigable=data["navigable"],
                islands=data["islands"],
                origin=tuple(data["origin"].tolist()),
                cell_size=float(data["cell_size"]),
                ground_z=float(data["ground_z"]),
                config=NavGridConfig(**json.loads(str(data["config"]))),
            )


def as_points_xy(p, name: str) -> tuple[np.ndarray, bool]:
    """Validate point(s) of shape (2,), (3,), (N, 2) or (N, 3); return ((N, 2) xy, is_single)."""
    arr = np.asarray(p, dtype=np.float64)
    single = arr.ndim == 1
    if single:
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        raise ValueError(f"{name} must have shape (2,), (3,), (N, 2) or (N, 3), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must contain only finite coordinates, got {p!r}")
    return arr[:, :2], single


# --------------------------------------------------------------------------------------------
# Ground detection
# --------------------------------------------------------------------------------------------


def _triangle_geometry(tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-triangle area and unit-normal z component (0 for degenerate triangles)."""
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    norm = np.linalg.norm(n, axis=1)
    nz = np.divide(n[:, 2], norm, out=np.zeros_like(norm), where=norm > 0)
    return 0.5 * norm, nz


def detect_ground_height(mesh: trimesh.Trimesh, floor_tolerance: float = 0.05) -> float:
    """Height of the ground floor: upward-facing horizontal faces are grouped into levels (chains
    of heights closer than ``floor_tolerance``); the lowest level holding at least half the area of
    the largest level wins (so a roof or ceiling top above does not, and neither do table tops).
    Returns the area-weighted mean height of that level."""
    tris = np.asarray(mesh.triangles, dtype=np.float64)
    area, nz = _triangle_geometry(tris)
    up = (nz >= FLOOR_MIN_NORMAL_Z) & (area > 0)
    if not up.any():
        raise ValueError("no navigable floor: the mesh has no upward-facing horizontal surface")
    z = tris[up, :, 2].mean(axis=1)
    w = area[up]
    order = np.argsort(z, kind="stable")
    z, w = z[order], w[order]
    starts = np.r_[0, np.flatnonzero(np.diff(z) > floor_tolerance) + 1]
    level_area = np.add.reduceat(w, starts)
    level_zw = np.add.reduceat(w * z, starts)
    best = int(np.flatnonzero(level_area >= GROUND_LEVEL_SHARE * level_area.max())[0])
    return float(level_zw[best] / level_area[best])


# --------------------------------------------------------------------------------------------
# Rasterisation helpers (grid coordinates: cell (r, c) covers [c, c+1) x [r, r+1))
# --------------------------------------------------------------------------------------------


def _chunks(counts: np.ndarray, budget: int = _CHUNK) -> Iterator[slice]:
    """Consecutive index slices whose summed counts stay near ``budget``."""
    csum = np.cumsum(counts)
    start = 0
    while start < len(counts):
        base = csum[start - 1] if start else 0
        stop = int(np.searchsorted(csum, base + budget, side="right"))
        stop = max(stop, start + 1)
        yield slice(start, stop)
        start = stop


def _expand(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For items with ``counts``, return (item index, local index 0..count-1) per expanded entry."""
    item = np.repeat(np.arange(len(counts)), counts)
    offsets = np.cumsum(counts) - counts
    local = np.arange(len(item)) - offsets[item]
    return item, local


def supercover_cells(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All cells touched by the closed segments a[i] -> b[i] given in grid coordinates.

    Returns (segment index, rows, cols), possibly with duplicates.  Cells are found at the segment
    end points and at every crossing of a grid line (both cells on either side of the crossing;
    all four at a grid vertex), which visits every cell the segment passes through.
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    n = len(a)
    pm = np.array([-_TOUCH, _TOUCH])

    # End points, widened by the touch tolerance so points on a grid line touch both sides.
    ends = np.concatenate([a, b])
    ex = np.floor(ends[:, 0, None, None] + pm[None, :, None])  # (2n, 2, 1)
    ey = np.floor(ends[:, 1, None, None] + pm[None, None, :])  # (2n, 1, 2)
    segs = [np.repeat(np.tile(np.arange(n), 2), 4)]
    cols = [np.broadcast_to(ex, (2 * n, 2, 2)).ravel()]
    rows = [np.broadcast_to(ey, (2 * n, 2, 2)).ravel()]

    # Crossings of vertical lines x = k (axis 0) and horizontal lines y = k (axis 1): the two
    # cells on either side of the line (k - 1, k) times the two sides of the crossing point.
    for axis in (0, 1):
        other = 1 - axis
        lo = np.minimum(a[:, axis], b[:, axis])
        hi = np.maximum(a[:, axis], b[:, axis])
        delta = b[:, axis] - a[:, axis]
        k0 = np.ceil(lo - _TOUCH)
        counts = np.where(delta != 0, np.floor(hi + _TOUCH) - k0 + 1, 0).clip(min=0).astype(np.intp)
        for sl in _chunks(counts):
            item, local = _expand(counts[sl])
            seg = item + sl.start
            k = k0[seg] + local
            t = np.clip((k - a[seg, axis]) / delta[seg], 0.0, 1.0)
            u = a[seg, other] + t * (b[seg, other] - a[seg, other])
            along = np.broadcast_to(
                k[None, None] + np.array([-1.0, 0.0])[:, None, None], (2, 2, len(k))
            )
            across = np.broadcast_to(np.floor(u[None, None] + pm[None, :, None]), (2, 2, len(k)))
            segs.append(np.tile(seg, 4))
            (cols if axis == 0 else rows).append(along.ravel())
            (rows if axis == 0 else cols).append(across.ravel())

    return (
        np.concatenate(segs).astype(np.intp),
        np.concatenate(rows).astype(np.intp),
        np.concatenate(cols).astype(np.intp),
    )


def _centre_cells(tri: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Cells of a grid of ``shape`` whose centre lies inside (or on the boundary of) 2-D
    triangles (T, 3, 2); only the part of each bounding box inside the grid is examined."""
    if len(tri) == 0:
        return np.empty(0, np.intp), np.empty(0, np.intp)
    lo = tri.min(axis=1)
    hi = tri.max(axis=1)
    ny, nx = shape
    c0 = np.ceil(lo[:, 0] - 0.5 - _TOUCH).astype(np.intp).clip(0, nx)
    r0 = np.ceil(lo[:, 1] - 0.5 - _TOUCH).astype(np.intp).clip(0, ny)
    c1 = np.floor(hi[:, 0] - 0.5 + _TOUCH).astype(np.intp).clip(-1, nx - 1)
    r1 = np.floor(hi[:, 1] - 0.5 + _TOUCH).astype(np.intp).clip(-1, ny - 1)
    ncol = (c1 - c0 + 1).clip(min=0)
    nrow = (r1 - r0 + 1).clip(min=0)
    counts = ncol * nrow
    e = np.roll(tri, -1, axis=1) - tri  # edge vectors p_{i+1} - p_i
    orient = np.sign(e[:, 0, 0] * e[:, 1, 1] - e[:, 0, 1] * e[:, 1, 0])
    out_r, out_c = [], []
    for sl in _chunks(counts):
        item, local = _expand(counts[sl])
        t = item + sl.start
        cc = c0[t] + local % ncol[t]
        rr = r0[t] + local // ncol[t]
        q = np.stack([cc + 0.5, rr + 0.5], axis=1)
        inside = np.ones(len(t), dtype=bool)
        for i in range(3):
            d = q - tri[t, i]
            w = e[t, i, 0] * d[:, 1] - e[t, i, 1] * d[:, 0]
            inside &= orient[t] * w >= -_TOUCH * np.hypot(e[t, i, 0], e[t, i, 1])
        out_r.append(rr[inside])
        out_c.append(cc[inside])
    return np.concatenate(out_r), np.concatenate(out_c)


def _clip_to_band(tris: np.ndarray, z_lo: float, z_hi: float) -> np.ndarray:
    """Triangles (T, 3, 3) clipped to z_lo <= z <= z_hi; triangles outside the band are dropped
    first so that only the few crossing the band planes are actually sliced."""
    zmin = tris[:, :, 2].min(axis=1)
    zmax = tris[:, :, 2].max(axis=1)
    tris = tris[(zmax >= z_lo) & (zmin <= z_hi)]
    if len(tris) == 0:
        return tris.reshape(0, 3, 3)
    verts = tris.reshape(-1, 3)
    faces = np.arange(len(verts)).reshape(-1, 3)
    for normal, origin_z in (((0.0, 0.0, 1.0), z_lo), ((0.0, 0.0, -1.0), z_hi)):
        plane_origin = np.array([0.0, 0.0, origin_z])
        verts, faces = slice_faces_plane(verts, faces, np.array(normal), plane_origin)[:2]
        if len(faces) == 0:
            return np.zeros((0, 3, 3))
    return np.asarray(verts)[np.asarray(faces)]


def _mark(mask: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> None:
    ny, nx = mask.shape
    ok = (rows >= 0) & (rows < ny) & (cols >= 0) & (cols < nx)
    mask[rows[ok], cols[ok]] = True


# --------------------------------------------------------------------------------------------
# Build
# --------------------------------------------------------------------------------------------


def _floor_mask(floor2d: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    mask = np.zeros(shape, dtype=bool)
    _mark(mask, *_centre_cells(floor2d, shape))
    return mask


def _blocked_mask(obst2d: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Cells touched by any projected obstacle triangle (edges: supercover; interior: centres)."""
    ny, nx = shape
    lo = obst2d.min(axis=1)
    hi = obst2d.max(axis=1)
    keep = (hi[:, 0] >= -1) & (lo[:, 0] <= nx + 1) & (hi[:, 1] >= -1) & (lo[:, 1] <= ny + 1)
    tri = obst2d[keep]
    mask = np.zeros(shape, dtype=bool)
    if len(tri) == 0:
        return mask
    _, rows, cols = supercover_cells(tri.reshape(-1, 2), np.roll(tri, -1, axis=1).reshape(-1, 2))
    _mark(mask, rows, cols)
    e1 = tri[:, 1] - tri[:, 0]
    e2 = tri[:, 2] - tri[:, 0]
    area2 = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    _mark(mask, *_centre_cells(tri[area2 > 1e-9], shape))
    return mask


def _label_islands(nav: np.ndarray, min_cells: float) -> np.ndarray:
    """4-connected components with at least ``min_cells`` cells, labelled 0..K-1 by decreasing
    size (ties by first cell in row-major order); -1 elsewhere.  4-connected because fast
    marching's stencil is: a cell joined to the rest only diagonally could not be reached."""
    labels, n = ndimage.label(nav)
    islands = np.full(nav.shape, -1, dtype=np.int32)
    if n == 0:
        return islands
    sizes = np.bincount(labels.ravel(), minlength=n + 1)[1:]
    order = np.argsort(-sizes, kind="stable")
    order = order[sizes[order] >= min_cells]
    remap = np.full(n + 1, -1, dtype=np.int32)
    remap[order + 1] = np.arange(len(order), dtype=np.int32)
    return remap[labels]


def build_navgrid(mesh: trimesh.Trimesh, config: NavGridConfig = DEFAULT_CONFIG) -> NavGrid:
    """Rasterise ``mesh`` into a :class:`NavGrid` (see the module docstring for the method)."""
    s = config.cell_size
    tol = config.floor_tolerance
    tris = np.asarray(mesh.triangles, dtype=np.float64).reshape(-1, 3, 3)
    if config.ground_height is None:
        gz = detect_ground_height(mesh, tol)
    else:
        gz = float(config.ground_height)

    # Floor: upward-facing faces within ground_z +- tol.
    _, nz = _triangle_geometry(tris)
    floor = _clip_to_band(tris[nz >= FLOOR_MIN_NORMAL_Z], gz - tol, gz + tol)
    if len(floor) == 0:
        raise ValueError(
            f"no navigable floor: no upward-facing surface at ground height z={gz:.3f} m"
        )

    # Cell centres on the lattice s * Z^2: cell (0, 0) is centred at (c_min * s, r_min * s).
    xy = floor[:, :, :2].reshape(-1, 2)
    c_min, r_min = (np.floor(xy.min(axis=0) / s) - _PAD_CELLS).astype(int)
    c_max, r_max = (np.ceil(xy.max(axis=0) / s) + _PAD_CELLS).astype(int)
    shape = (r_max - r_min + 1, c_max - c_min + 1)
    if shape[0] * shape[1] > _MAX_CELLS:
        raise ValueError(
            f"floor at z={gz:.3f} m spans {shape[1] * s:.0f} m x {shape[0] * s:.0f} m, "
            f"{shape[0] * shape[1]} cells of {s} m (limit {_MAX_CELLS}); crop the scene or use "
            "larger cells"
        )
    origin = np.array([(c_min - 0.5) * s, (r_min - 0.5) * s])

    floor_cells = _floor_mask((floor[:, :, :2] - origin) / s, shape)
    obstacles = _clip_to_band(tris, gz + tol, gz + config.agent_height)
    free = floor_cells & ~_blocked_mask((obstacles[:, :, :2] - origin) / s, shape)

    # Erosion by the closed disc of radius agent_radius: a cell survives when every blocked cell
    # centre is farther than agent_radius (an agent centred there does not touch one).
    if config.agent_radius > 0:
        dist = ndimage.distance_transform_edt(free) * s
        free &= dist > config.agent_radius + 1e-9
    islands = _label_islands(free, config.min_island_area / s**2 - 1e-9)
    navigable = islands >= 0
    if not navigable.any():
        raise ValueError(
            f"no navigable floor at ground height z={gz:.3f} m: {int(floor_cells.sum())} floor "
            f"cells, {int(free.sum())} left after clearance/erosion, none in an island of at least "
            f"{config.min_island_area} m^2"
        )
    return NavGrid(
        navigable=navigable,
        islands=islands,
        origin=(float(origin[0]), float(origin[1])),
        cell_size=s,
        ground_z=gz,
        config=config,
    )

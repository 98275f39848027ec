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

import numpy as np
import trimesh
from scipy import ndimage
from trimesh.intersections import slice_faces_plane

from pixelloop_bench.sim.navgrid import DEFAULT_CONFIG, NavGrid, NavGridConfig
from pixelloop_bench.sim.raster import centre_cells, mark, supercover_cells

# Faces with a unit normal z-component above this count as upward-facing horizontal (about 25 deg).
FLOOR_MIN_NORMAL_Z = 0.9
# A level holding at least this share of the largest level's upward area can be the ground.
GROUND_LEVEL_SHARE = 0.5
# Empty cells kept around the floor so that erosion also acts at the grid border.
_PAD_CELLS = 2
# Largest grid built (a 400 m x 400 m floor at 5 cm); beyond that memory use gets out of hand.
_MAX_CELLS = 64_000_000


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


def _floor_mask(floor2d: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    mask = np.zeros(shape, dtype=bool)
    mark(mask, *centre_cells(floor2d, shape))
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
    mark(mask, rows, cols)
    e1 = tri[:, 1] - tri[:, 0]
    e2 = tri[:, 2] - tri[:, 0]
    area2 = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    mark(mask, *centre_cells(tri[area2 > 1e-9], shape))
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

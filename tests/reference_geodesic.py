"""Hand-built test scenes and an independent 16-connected Dijkstra geodesic reference.

Scenes are unions of trimesh boxes: a floor slab whose top is at z = 0, wall boxes standing on it,
and furniture.  Every box is a closed mesh, so walls are pairs of parallel faces with empty space
between them, as in real scene meshes.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

WALL_HEIGHT = 2.5


def box(xmin: float, xmax: float, ymin: float, ymax: float, zmin: float, zmax: float):
    """Axis-aligned box mesh."""
    extents = (xmax - xmin, ymax - ymin, zmax - zmin)
    centre = ((xmin + xmax) / 2, (ymin + ymax) / 2, (zmin + zmax) / 2)
    return trimesh.creation.box(
        extents=extents, transform=trimesh.transformations.translation_matrix(centre)
    )


def floor_slab(xmin: float, xmax: float, ymin: float, ymax: float, thickness: float = 0.1):
    return box(xmin, xmax, ymin, ymax, -thickness, 0.0)


def wall(x0: float, y0: float, x1: float, y1: float, thickness: float = 0.1, height=WALL_HEIGHT):
    """Wall box along the segment (x0, y0) -> (x1, y1) (any direction), centred on it."""
    length = math.hypot(x1 - x0, y1 - y0)
    tf = trimesh.transformations.rotation_matrix(math.atan2(y1 - y0, x1 - x0), (0, 0, 1))
    tf[:3, 3] = ((x0 + x1) / 2, (y0 + y1) / 2, height / 2)
    return trimesh.creation.box(extents=(length, thickness, height), transform=tf)


def table(cx: float, cy: float, sx: float, sy: float, top: float = 0.75, leg: float = 0.04):
    """Table: a 3 cm top at height ``top`` on four thin square legs at the corners."""
    parts = [box(cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2, top - 0.03, top)]
    for dx in (-1, 1):
        for dy in (-1, 1):
            lx = cx + dx * (sx / 2 - leg / 2)
            ly = cy + dy * (sy / 2 - leg / 2)
            parts.append(
                box(lx - leg / 2, lx + leg / 2, ly - leg / 2, ly + leg / 2, 0.0, top - 0.03)
            )
    return trimesh.util.concatenate(parts)


def quad(corners) -> trimesh.Trimesh:
    """Single-sided quad (4 corners, counter-clockwise seen from the front) as two triangles."""
    return trimesh.Trimesh(vertices=np.asarray(corners, float), faces=[[0, 1, 2], [0, 2, 3]])


def room(width: float, depth: float, wall_thickness: float = 0.1) -> trimesh.Trimesh:
    """Closed room with interior [0, width] x [0, depth]; walls outside that rectangle."""
    t = wall_thickness
    w, d = width, depth
    return trimesh.util.concatenate(
        [
            floor_slab(-t, w + t, -t, d + t),
            box(-t, w + t, -t, 0, 0, WALL_HEIGHT),
            box(-t, w + t, d, d + t, 0, WALL_HEIGHT),
            box(-t, 0, 0, d, 0, WALL_HEIGHT),
            box(w, w + t, 0, d, 0, WALL_HEIGHT),
        ]
    )


def l_corridor(length: float = 6.0, width: float = 1.0, t: float = 0.1) -> trimesh.Trimesh:
    """L-shaped corridor, interior [0, L] x [0, w] union [L - w, L] x [0, L]; inner corner at
    (L - w, w)."""
    L, w = length, width
    return trimesh.util.concatenate(
        [
            floor_slab(-t, L + t, -t, L + t),
            box(-t, L + t, -t, 0, 0, WALL_HEIGHT),  # south
            box(L, L + t, 0, L + t, 0, WALL_HEIGHT),  # east
            box(-t, 0, 0, w, 0, WALL_HEIGHT),  # west end
            box(L - w, L, L, L + t, 0, WALL_HEIGHT),  # north end
            box(-t, L - w, w, L + t, 0, WALL_HEIGHT),  # solid block filling the inside of the L
        ]
    )


def multi_room(size: float = 15.0) -> trimesh.Trimesh:
    """Cluttered 15 m x 15 m apartment: outer walls, interior walls of several thicknesses with
    doorways, a diagonal wall, a thick hollow wall, tables, boxes, a shelf above agent height, a
    single-sided quad floor patch and a ceiling (whose upward top face must not be taken for the
    ground)."""
    S = size
    parts = [
        floor_slab(-0.2, S + 0.2, -0.2, S + 0.2),
        box(-0.2, S + 0.2, S + 0.2, S + 0.2, 0, 0),  # degenerate sliver, must be harmless
        box(-0.2, S + 0.2, -0.2, S + 0.2, 2.6, 2.7),  # ceiling slab
        # outer walls
        box(-0.2, S + 0.2, -0.2, 0, 0, WALL_HEIGHT),
        box(-0.2, S + 0.2, S, S + 0.2, 0, WALL_HEIGHT),
        box(-0.2, 0, 0, S, 0, WALL_HEIGHT),
        box(S, S + 0.2, 0, S, 0, WALL_HEIGHT),
        # interior wall x = 5 (2 cm thick) with a 1 m door at y in [2, 3]
        box(4.99, 5.01, 0, 2, 0, WALL_HEIGHT),
        box(4.99, 5.01, 3, S, 0, WALL_HEIGHT),
        # interior wall y = 7 (30 cm thick, hollow inside) with doors at x in [1.5, 2.5], [9, 10]
        box(0, 1.5, 6.85, 7.15, 0, WALL_HEIGHT),
        box(2.5, 9, 6.85, 7.15, 0, WALL_HEIGHT),
        box(10, S, 6.85, 7.15, 0, WALL_HEIGHT),
        # interior wall x = 10 for y > 7 (10 cm) with a door at y in [11, 12]
        box(9.95, 10.05, 7.15, 11, 0, WALL_HEIGHT),
        box(9.95, 10.05, 12, S, 0, WALL_HEIGHT),
        # diagonal partition in the south-east room
        wall(8.0, 1.0, 11.0, 4.0, thickness=0.05),
        # furniture
        table(2.5, 4.5, 1.2, 0.8),
        table(12.5, 10.0, 1.6, 0.9),
        box(6.0, 7.0, 9.0, 10.5, 0, 0.9),  # low cabinet
        box(13.0, 14.5, 1.0, 1.6, 0, 2.0),  # wardrobe taller than the agent
        box(6.5, 8.5, 12.5, 12.9, 1.8, 1.85),  # floating shelf above agent height
        box(3.0, 3.04, 11.0, 11.04, 0, 2.2),  # thin pole
    ]
    mesh = trimesh.util.concatenate(parts)
    # A single-sided floor quad lying on the slab (coplanar duplicate floor), facing up.
    patch = quad([(11, 12.5, 0.0), (14, 12.5, 0.0), (14, 14, 0.0), (11, 14, 0.0)])
    return trimesh.util.concatenate([mesh, patch])


# --------------------------------------------------------------------------------------------
# 16-connected Dijkstra reference
# --------------------------------------------------------------------------------------------

# (dr, dc) offsets and the intermediate cells the straight centre-to-centre segment touches.
_OFFSETS = [(0, 1), (1, 0), (1, 1), (1, -1), (1, 2), (2, 1), (1, -2), (2, -1)]


def _intermediate(dr: int, dc: int) -> list[tuple[int, int]]:
    if abs(dr) + abs(dc) == 1:
        return []
    if abs(dr) == 1 and abs(dc) == 1:
        return [(dr, 0), (0, dc)]  # passes through the shared corner: no corner cutting
    if abs(dr) == 2:
        return [(dr // 2, 0), (dr // 2, dc)]
    return [(0, dc // 2), (dr, dc // 2)]


def grid_graph_16(navigable: np.ndarray, cell_size: float):
    """Sparse symmetric graph over navigable cells (node id = flat index) with 16-neighbour edges
    whose centre-to-centre segment crosses only navigable cells."""
    ny, nx = navigable.shape
    rr, cc = np.nonzero(navigable)
    src, dst, wts = [], [], []
    for dr, dc in _OFFSETS:
        r2, c2 = rr + dr, cc + dc
        ok = (r2 >= 0) & (r2 < ny) & (c2 >= 0) & (c2 < nx)
        ok[ok] &= navigable[r2[ok], c2[ok]]
        for ir, ic in _intermediate(dr, dc):
            r3, c3 = rr + ir, cc + ic
            inside = (r3 >= 0) & (r3 < ny) & (c3 >= 0) & (c3 < nx)
            ok &= inside
            ok[ok] &= navigable[r3[ok], c3[ok]]
        a = rr[ok] * nx + cc[ok]
        b = r2[ok] * nx + c2[ok]
        w = np.full(len(a), cell_size * math.hypot(dr, dc))
        src += [a, b]
        dst += [b, a]
        wts += [w, w]
    n = ny * nx
    return coo_matrix(
        (np.concatenate(wts), (np.concatenate(src), np.concatenate(dst))), shape=(n, n)
    ).tocsr()


def dijkstra_16(navigable: np.ndarray, cell_size: float, sources_rc) -> np.ndarray:
    """(len(sources), ny, nx) shortest 16-connected path lengths from source cells; inf where
    unreachable or not navigable."""
    graph = grid_graph_16(navigable, cell_size)
    ny, nx = navigable.shape
    src = [int(r) * nx + int(c) for r, c in sources_rc]
    dist = dijkstra(graph, directed=False, indices=src)
    dist = dist.reshape(len(src), ny, nx)
    dist[:, ~navigable] = np.inf
    return dist

"""Centred paths for the mapping teleoperator: shortest in travel time where speed grows with
clearance, so routes keep to the middle of corridors and doorways as a person driving a
robot would, rather than hugging corners as geodesics do."""

from __future__ import annotations

import numpy as np
import skfmm
from scipy.ndimage import gaussian_filter1d

from pixelloop_bench.sim.navgrid import NavGrid

_MOVES = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])


def clearance_speed(grid: NavGrid, saturation: float = 0.5, floor: float = 0.1) -> np.ndarray:
    """Relative speed per cell: 1 beyond `saturation` metres from obstacles, down to `floor`."""
    return np.clip(grid.clearance() / saturation, floor, 1.0)


def travel_time(grid: NavGrid, goal_xy: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """Fast-marching travel time to the goal cell over the goal's island (inf elsewhere)."""
    r, c = grid.world_to_cell(goal_xy)
    island = grid.islands[r, c]
    if island < 0:
        raise ValueError(f"goal {np.round(goal_xy, 3).tolist()} is not navigable")
    phi = np.ones(grid.shape)
    phi[r, c] = -1.0
    mask = grid.islands != island
    t = skfmm.travel_time(np.ma.MaskedArray(phi, mask), speed, dx=grid.cell_size, order=1)
    return np.ma.filled(t.astype(np.float64), np.inf)


def centred_path(
    grid: NavGrid, start_xy, goal_xy, speed: np.ndarray, smooth: float = 0.2, spacing: float = 0.05
) -> np.ndarray:
    """(N, 2) smooth polyline from start to goal through high-clearance space."""
    start_xy, goal_xy = np.asarray(start_xy, float)[:2], np.asarray(goal_xy, float)[:2]
    t = travel_time(grid, goal_xy, speed)
    cell = grid.world_to_cell(start_xy)
    goal = grid.world_to_cell(goal_xy)
    if not np.isfinite(t[cell]):
        raise ValueError(
            f"no path from {start_xy.round(3).tolist()} to {goal_xy.round(3).tolist()}"
        )
    cells = [cell]
    ny, nx = grid.shape
    while cells[-1] != goal:
        r, c = cells[-1]
        nb = _MOVES + (r, c)
        ok = (nb[:, 0] >= 0) & (nb[:, 0] < ny) & (nb[:, 1] >= 0) & (nb[:, 1] < nx)
        nb = nb[ok]
        k = int(np.argmin(t[nb[:, 0], nb[:, 1]]))
        nxt = (int(nb[k, 0]), int(nb[k, 1]))
        if t[nxt] >= t[r, c]:
            break  # the goal cell's neighbourhood: fast marching has no lower neighbour
        cells.append(nxt)
    rows, cols = np.array(cells).T
    pts = grid.cell_to_world(rows, cols).reshape(-1, 2)
    pts = (
        np.vstack([start_xy, pts[1:-1], goal_xy])
        if len(pts) > 2
        else np.vstack([start_xy, goal_xy])
    )
    return _smooth(grid, _resample(pts, spacing), smooth / spacing)


def _resample(pts: np.ndarray, spacing: float) -> np.ndarray:
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, int(np.ceil(s[-1] / spacing)) + 1)
    q = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(q, s, pts[:, 0]), np.interp(q, s, pts[:, 1])], axis=1)


def _smooth(grid: NavGrid, pts: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing of the interior points, undone where it would leave the grid."""
    if len(pts) < 5 or sigma <= 0:
        return pts
    sm = np.stack([gaussian_filter1d(pts[:, k], sigma, mode="nearest") for k in (0, 1)], axis=1)
    sm[0], sm[-1] = pts[0], pts[-1]
    ok = grid.segments_navigable(sm[:-1], sm[1:])
    bad = np.flatnonzero(~ok)
    sm[bad] = pts[bad]
    sm[np.minimum(bad + 1, len(sm) - 1)] = pts[np.minimum(bad + 1, len(sm) - 1)]
    return sm

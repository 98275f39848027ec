"""Kinematic unicycle on the navigation grid, sliding along obstacles like Habitat's navmesh
step filter: a blocked move keeps its component along the wall instead of stopping dead."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pixelloop_bench.sim.navgrid import NavGrid


@dataclass(frozen=True)
class MotionLimits:
    """Per-step bounds of the action (forward metres, turn radians)."""

    max_forward: float = 0.05
    max_turn: float = 0.1

    def __post_init__(self) -> None:
        if not (self.max_forward > 0 and self.max_turn > 0):
            raise ValueError(f"motion limits must be positive, got {self}")


@dataclass(frozen=True)
class StepResult:
    x: float
    y: float
    yaw: float
    collided: bool


def wrap_angle(a: float) -> float:
    """Angle in [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def unicycle_step(
    grid: NavGrid, x: float, y: float, yaw: float, forward: float, turn: float
) -> StepResult:
    """Turn, then move `forward` along the mean heading of the step, sliding on contact."""
    new_yaw = wrap_angle(yaw + turn)
    heading = yaw + turn / 2.0
    target = np.array([x + forward * math.cos(heading), y + forward * math.sin(heading)])
    (nx, ny), collided = slide(grid, np.array([x, y]), target)
    return StepResult(float(nx), float(ny), new_yaw, collided)


def slide(grid: NavGrid, start: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, bool]:
    """Where a move from `start` towards `target` ends on the grid, and whether it was blocked.

    A blocked move goes as far as it can, then the rest of it slides: along each grid axis and
    along the wall tangent (the clearance gradient removed), whichever gets farthest.
    """
    if _free(grid, start, target):
        return target, False
    stop = _last_free(grid, start, target)
    rest = target - stop
    normal = _away_from_obstacles(grid, stop)
    into = float(rest @ normal)
    tangent = rest - into * normal if into < 0.0 else rest
    best = stop
    for slide_by in (np.array([rest[0], 0.0]), np.array([0.0, rest[1]]), tangent):
        if float(np.linalg.norm(slide_by)) < 1e-9:
            continue
        end = stop + slide_by
        reached = end if _free(grid, stop, end) else _last_free(grid, stop, end)
        if np.linalg.norm(reached - stop) > np.linalg.norm(best - stop):
            best = reached
    return best, True


def _free(grid: NavGrid, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the segment a-b stays on navigable cells."""
    (ra, ca), (rb, cb) = grid.world_to_cell(a), grid.world_to_cell(b)
    near = abs(ra - rb) <= 1 and abs(ca - cb) <= 1
    if near and grid.in_bounds(ra, ca) and grid.in_bounds(rb, cb):
        # a step-sized move only touches cells of the box its end cells span: all free is free
        box = grid.navigable[min(ra, rb) : max(ra, rb) + 1, min(ca, cb) : max(ca, cb) + 1]
        if box.all():
            return True
    return bool(grid.segments_navigable(a[None], b[None])[0])


def _last_free(grid: NavGrid, a: np.ndarray, b: np.ndarray, samples: int = 16) -> np.ndarray:
    """The farthest point of segment a-b that can be reached from a in a straight line."""
    ts = np.linspace(0.0, 1.0, samples + 1)[1:]
    pts = a[None] + ts[:, None] * (b - a)[None]
    ok = grid.segments_navigable(np.repeat(a[None], samples, axis=0), pts)
    if not ok.any():
        return a.copy()
    # segments from a are nested: the ok ones form a prefix
    return pts[int(np.flatnonzero(ok).max())]


def _away_from_obstacles(grid: NavGrid, p: np.ndarray) -> np.ndarray:
    """Unit vector pointing away from the nearest obstacle (clearance gradient) at p."""
    clear = grid.clearance()
    r, c = grid.world_to_cell(p)
    ny, nx = clear.shape
    r0, r1, c0, c1 = max(r - 1, 0), min(r + 1, ny - 1), max(c - 1, 0), min(c + 1, nx - 1)
    g = np.array([clear[r, c1] - clear[r, c0], clear[r1, c] - clear[r0, c]])
    norm = float(np.linalg.norm(g))
    return g / norm if norm > 1e-12 else np.zeros(2)

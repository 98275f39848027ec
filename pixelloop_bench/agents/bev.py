"""Bird's-eye view of a depth image in the robot frame: floor points, obstacle points, and an
occupancy grid of obstacles around the robot for fast free-path checks.

Robot frame: x forward, y left (metres on the floor plane); angles are positive to the left,
like the turn action. Points come from the sensor depth with the camera's true intrinsics.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from pixelloop_bench.sim.camera import Intrinsics, backproject

FLOOR_BAND = 0.06  # metres around the floor that count as floor
OBSTACLE_TOP = 1.5  # agent height: anything lower than this in front of it is an obstacle
CELL = 0.05  # occupancy grid cell (metres)
REACH = 4.0  # the grid spans [-REACH, REACH] around the robot on both axes


@dataclass(frozen=True)
class BirdsEye:
    floor: np.ndarray  # (N, 2) robot-frame points seen on the floor
    floor_pixels: np.ndarray  # (N,) flat pixel index of each floor point
    obstacles: np.ndarray  # (M, 2) robot-frame points of obstacles (floor to agent height)


def birds_eye(
    depth: np.ndarray,
    intr: Intrinsics,
    camera_height: float,
    stride: int = 2,
    max_range: float = REACH,
) -> BirdsEye:
    """Floor and obstacle points from every `stride`-th pixel with valid depth in range."""
    pts = backproject(depth, intr)[::stride, ::stride]
    h, w = depth.shape
    rows, cols = np.mgrid[0:h:stride, 0:w:stride]
    flat = (rows * w + cols).reshape(-1)
    pts = pts.reshape(-1, 3)
    ok = np.isfinite(pts[:, 2]) & (pts[:, 2] > 0.05) & (pts[:, 2] < max_range)
    height = camera_height - pts[:, 1]  # camera y points down
    xy = np.stack([pts[:, 2], -pts[:, 0]], axis=1)  # forward, left
    floor = ok & (np.abs(height) < FLOOR_BAND)
    obstacle = ok & (height >= FLOOR_BAND) & (height < OBSTACLE_TOP)
    return BirdsEye(xy[floor], flat[floor], xy[obstacle])


@dataclass
class ObstacleGrid:
    """Obstacle cells around the robot, dilated on demand by a safety margin."""

    points: np.ndarray
    _dilated: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        n = int(2 * REACH / CELL)
        self.occupied = np.zeros((n, n), bool)
        r, c = self._cells(self.points)
        ok = (r >= 0) & (r < n) & (c >= 0) & (c < n)
        self.occupied[r[ok], c[ok]] = True

    @staticmethod
    def _cells(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        idx = np.floor((points + REACH) / CELL).astype(int)
        return idx[:, 0], idx[:, 1]

    def blocked(self, points: np.ndarray, margin: float) -> np.ndarray:
        """Whether each point lies within `margin` metres of an obstacle cell."""
        cells = int(np.ceil(margin / CELL))
        if cells not in self._dilated:
            k = 2 * cells + 1
            disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
            self._dilated[cells] = cv2.dilate(self.occupied.astype(np.uint8), disk).astype(bool)
        grid = self._dilated[cells]
        r, c = self._cells(points)
        n = grid.shape[0]
        inside = (r >= 0) & (r < n) & (c >= 0) & (c < n)
        out = np.zeros(len(points), bool)
        out[inside] = grid[r[inside], c[inside]]
        return out


def free_segments(
    grid: ObstacleGrid, targets: np.ndarray, safety: float, leave: float, step: float = CELL
) -> np.ndarray:
    """For each target, whether the straight path from `leave` metres out to the target stays
    `safety` metres from every obstacle cell (the first metres are left to CARE and sliding,
    so a robot standing close to a wall can still leave it)."""
    if len(targets) == 0:
        return np.zeros(0, bool)
    length = np.linalg.norm(targets, axis=1)
    n = int(np.ceil(length.max() / step)) + 1
    s = np.linspace(0.0, 1.0, n)[None, :]
    pts = targets[:, None, :] * s[..., None]
    check = s * length[:, None] >= leave
    blocked = grid.blocked(pts.reshape(-1, 2), safety).reshape(len(targets), n)
    return ~(blocked & check).any(axis=1)


def keeps_clear(
    obstacles: np.ndarray,
    targets: np.ndarray,
    leave: float,
    radius: float,
    tolerance: float = 0.01,
) -> np.ndarray:
    """For each target, whether the first `leave` metres of the straight path to it keep
    `radius` metres (the robot's own) from every obstacle point, or, where the robot already
    stands nearer than that, come no nearer: a robot pressed against a wall's end can still
    back away from it, but does not push on into the corner it is stuck at."""
    ok = np.ones(len(targets), bool)
    if len(targets) == 0 or len(obstacles) == 0:
        return ok
    near = obstacles[np.linalg.norm(obstacles, axis=1) < leave + radius]
    if len(near) == 0:
        return ok
    sq = (near**2).sum(axis=1)
    limit = min(radius, float(np.sqrt(sq.min())) - tolerance)
    length = np.linalg.norm(targets, axis=1)
    unit = targets / np.maximum(length, 1e-9)[:, None]
    along = near @ unit.T  # (N, T): each point's position along each path
    t = np.clip(along, 0.0, np.minimum(length, leave)[None, :])  # nearest point on the stretch
    gap2 = sq[:, None] - 2.0 * t * along + t**2
    return gap2.min(axis=0) >= limit * abs(limit)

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
NEAR = 0.15  # metres: where something nearer than the depth sensor reaches is placed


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
    blind_near: bool = False,
) -> BirdsEye:
    """Floor and obstacle points from every `stride`-th pixel with valid depth in range; with
    `blind_near`, obstacles also where the depth is missing because something is too near
    (`too_near`, every `stride`-th column)."""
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
    obstacles = xy[obstacle]
    if blind_near:
        near = too_near(depth, intr, camera_height, stride=stride)
        obstacles = np.concatenate([obstacles, near])
    return BirdsEye(xy[floor], flat[floor], obstacles)


def too_near(
    depth: np.ndarray,
    intr: Intrinsics,
    camera_height: float,
    floor_within: float = 2.5,
    share: float = 0.5,
    at: float = NEAR,
    stride: int = 1,
) -> np.ndarray:
    """Robot-frame points, `at` metres out, on the bearings of the image columns whose rows
    that look at the floor within `floor_within` metres have mostly no depth: that floor is
    always in the sensor's range, so what hides it is nearer than the sensor reaches (a wall
    end the robot is pressed against: the D435-class sensor reports nothing under 0.2 m).
    Every `stride`-th column."""
    h, w = depth.shape
    rows = np.arange(h)
    below = (rows - intr.cy) / intr.fy  # tangent of each row's ray below the horizon
    floor_at = np.where(below > 0, camera_height / np.maximum(below, 1e-9), np.inf)
    near_rows = floor_at <= floor_within
    if not near_rows.any():
        return np.zeros((0, 2))
    band = depth[near_rows][:, ::stride]
    missing = ~np.isfinite(band) | (band <= 0)
    cols = stride * np.flatnonzero(missing.mean(axis=0) >= share)
    bearing = np.arctan2(intr.cx - cols, intr.fx)  # left of the optical axis is positive
    return np.stack([at * np.cos(bearing), at * np.sin(bearing)], axis=1)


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

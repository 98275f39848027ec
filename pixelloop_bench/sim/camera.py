"""Camera model and pose conventions shared by the renderer, the mapping recorder and perception.

World frame: z up, metres. Camera frame: OpenCV (x right, y down, z forward).
Poses are 4x4 camera-to-world matrices; yaw is about world z, 0 along +x.
Pixel (u, v) is column u, row v, and integer coordinates are pixel centres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of a square-pixel camera."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_hfov(cls, width: int, height: int, hfov_deg: float) -> Intrinsics:
        """fx = fy = (W/2) / tan(HFOV/2), principal point at (W/2, H/2)."""
        if width <= 0 or height <= 0:
            raise ValueError(f"image size must be positive, got {width}x{height}")
        if not 0.0 < hfov_deg < 180.0:
            raise ValueError(f"hfov_deg must be in (0, 180), got {hfov_deg}")
        f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(width, height, f, f, width / 2.0, height / 2.0)

    @property
    def K(self) -> np.ndarray:  # noqa: N802 - the usual name
        return np.array(
            [[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]], dtype=np.float64
        )

    @property
    def vfov_deg(self) -> float:
        return math.degrees(2.0 * math.atan((self.height / 2.0) / self.fy))

    def scaled(self, width: int, height: int) -> Intrinsics:
        """The same camera at another resolution."""
        sx, sy = width / self.width, height / self.height
        return Intrinsics(width, height, self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy)

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("width", "height", "fx", "fy", "cx", "cy")}


def camera_pose(x: float, y: float, yaw: float, height: float) -> np.ndarray:
    """Camera-to-world pose of a horizontal camera at (x, y, height) looking along yaw."""
    c, s = math.cos(yaw), math.sin(yaw)
    pose = np.eye(4)
    pose[:3, 0] = (s, -c, 0.0)  # camera x: right of the heading
    pose[:3, 1] = (0.0, 0.0, -1.0)  # camera y: down
    pose[:3, 2] = (c, s, 0.0)  # camera z: forward
    pose[:3, 3] = (x, y, height)
    return pose


def pose_yaw(pose: np.ndarray) -> float:
    """Yaw of a camera-to-world pose (heading of its optical axis in the xy-plane)."""
    forward = pose[:3, 2]
    return math.atan2(forward[1], forward[0])


def pixel_grid(intr: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) float arrays of shape (H, W) with every pixel's coordinates."""
    v, u = np.mgrid[0 : intr.height, 0 : intr.width].astype(np.float64)
    return u, v


def backproject(depth: np.ndarray, intr: Intrinsics) -> np.ndarray:
    """(H, W, 3) camera-frame points from a z-depth image (nan where depth is invalid: <= 0)."""
    u, v = pixel_grid(intr)
    z = np.where(np.isfinite(depth) & (depth > 0), depth, np.nan).astype(np.float64)
    x = (u - intr.cx) / intr.fx * z
    y = (v - intr.cy) / intr.fy * z
    return np.stack([x, y, z], axis=-1)


def project(points_cam: np.ndarray, intr: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Project (..., 3) camera-frame points to (u, v); points behind the camera give nan."""
    z = points_cam[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        zz = np.where(z > 1e-9, z, np.nan)
        u = intr.fx * points_cam[..., 0] / zz + intr.cx
        v = intr.fy * points_cam[..., 1] / zz + intr.cy
    return u, v


def transform(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 rigid transform to (..., 3) points."""
    return points @ pose[:3, :3].T + pose[:3, 3]


@dataclass(frozen=True)
class SensorSettings:
    """The RGB-D camera of the robot: resolution, field of view, mounting height."""

    width: int = 160
    height: int = 120
    hfov: float = 90.0
    camera_height: float = 0.9

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")
        if not 0.0 < self.hfov < 180.0:
            raise ValueError(f"hfov must be in (0, 180) degrees, got {self.hfov}")
        if self.camera_height <= 0:
            raise ValueError(f"camera_height must be > 0, got {self.camera_height}")

    @property
    def intrinsics(self) -> Intrinsics:
        return Intrinsics.from_hfov(self.width, self.height, self.hfov)

    @property
    def tag(self) -> str:
        """Short text identifying the settings, for cache keys and file names."""
        return f"{self.width}x{self.height}-h{self.hfov:g}-c{self.camera_height:g}"

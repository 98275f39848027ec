"""Pixels, depth and 3D points of one camera, as the classical matcher uses them: which
pixels lie inside the image, sensor depth at pixels, lifting pixels to camera-frame points and
their reprojection error under a relative pose."""

from __future__ import annotations

import numpy as np

from pixelloop_bench.sim.camera import Intrinsics

MIN_Z = 0.05  # metres; a predicted point nearer than this to camera b is not trusted


def inside(x: np.ndarray, intr: Intrinsics, margin: float = 0.0) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return (
            (x[:, 0] >= margin)
            & (x[:, 0] <= intr.width - 1 - margin)
            & (x[:, 1] >= margin)
            & (x[:, 1] <= intr.height - 1 - margin)
        )


def sample_depth(depth: np.ndarray, px: np.ndarray) -> np.ndarray:
    """Depth at integer pixels inside the image; nan where there is no return."""
    z = depth[px[:, 1].astype(int), px[:, 0].astype(int)].astype(np.float64)
    return np.where(z > 0, z, np.nan)


def lift(px: np.ndarray, z: np.ndarray, intr: Intrinsics) -> np.ndarray:
    """(N, 3) camera-frame points of pixels at z-depth z."""
    return np.stack(
        [(px[:, 0] - intr.cx) / intr.fx * z, (px[:, 1] - intr.cy) / intr.fy * z, z], axis=1
    )


def reprojection_error(
    pts: np.ndarray,
    R: np.ndarray,  # noqa: N803
    t: np.ndarray,
    px: np.ndarray,
    intr: Intrinsics,
) -> np.ndarray:
    """Distance from the projection of R pts + t to px; nan for invalid or non-visible points."""
    q = pts @ R.T + t
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(q[:, 2] > MIN_Z, q[:, 2], np.nan)
        return np.hypot(
            intr.fx * q[:, 0] / z + intr.cx - px[:, 0], intr.fy * q[:, 1] / z + intr.cy - px[:, 1]
        )

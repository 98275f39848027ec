"""Dense reprojection between two depth images: the common core of the covisibility oracle,
the detector's check and the quality measure. Vectorised over every pixel of a frame."""

from __future__ import annotations

import numpy as np

from pixelloop_bench.sim.camera import Intrinsics


def unit_rays(intr: Intrinsics) -> np.ndarray:
    """(H, W, 3) float32 camera-frame rays with z = 1 through every pixel centre."""
    v, u = np.mgrid[0 : intr.height, 0 : intr.width].astype(np.float32)
    x = (u - intr.cx) / intr.fx
    y = (v - intr.cy) / intr.fy
    return np.stack([x, y, np.ones_like(x)], axis=-1)


def valid_depth(depth: np.ndarray, min_depth: float, max_depth: float) -> np.ndarray:
    """Pixels with a finite depth in [min_depth, max_depth] (nan compares false)."""
    with np.errstate(invalid="ignore"):
        return (depth >= min_depth) & (depth <= max_depth)


def reproject(
    depth_a: np.ndarray,
    valid_a: np.ndarray,
    rays: np.ndarray,
    a_to_b: np.ndarray,
    intr: Intrinsics,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Back-project the valid pixels of frame a, move them into frame b with the 4x4
    transform `a_to_b`, project them. Returns (points in b (M, 3), u, v (M,) int pixel of b,
    inside (M,) bool: in front of b and inside its image)."""
    pts = rays[valid_a] * depth_a[valid_a][:, None]
    rot = a_to_b[:3, :3].astype(np.float32)
    q = pts @ rot.T + a_to_b[:3, 3].astype(np.float32)
    z = q[:, 2]
    front = z > 1e-6
    zz = np.where(front, z, 1.0)
    u = np.rint(intr.fx * q[:, 0] / zz + intr.cx)
    v = np.rint(intr.fy * q[:, 1] / zz + intr.cy)
    inside = front & (u >= 0) & (u < intr.width) & (v >= 0) & (v < intr.height)
    ui = np.where(inside, u, 0).astype(np.intp)
    vi = np.where(inside, v, 0).astype(np.intp)
    return q, ui, vi, inside


def common_points_3d(
    depth_a: np.ndarray,
    depth_b: np.ndarray,
    valid_a: np.ndarray,
    valid_b: np.ndarray,
    rays: np.ndarray,
    a_to_b: np.ndarray,
    intr: Intrinsics,
    tolerance: float,
) -> int:
    """Valid pixels of a that land inside b within `tolerance` metres (3D) of b's own
    back-projected point at the pixel they land on."""
    q, ui, vi, inside = reproject(depth_a, valid_a, rays, a_to_b, intr)
    ok = inside & valid_b[vi, ui]
    own = rays[vi, ui] * depth_b[vi, ui][:, None]
    with np.errstate(invalid="ignore"):
        close = np.sum((q - own) ** 2, axis=1) <= tolerance**2
    return int(np.count_nonzero(ok & close))


def consistent_depth_fraction(
    depth_a: np.ndarray,
    depth_b: np.ndarray,
    valid_a: np.ndarray,
    valid_b: np.ndarray,
    rays: np.ndarray,
    a_to_b: np.ndarray,
    intr: Intrinsics,
    rel_tolerance: float,
    lateral_tolerance: float | None = None,
) -> float:
    """Share of a's valid pixels that land inside b with a depth within `rel_tolerance`
    (relative) of b's measured depth there: a check that noisy sensor depth can pass.

    With `lateral_tolerance` (metres), a pixel must also lie that close to b's point at the
    pixel it lands on, measured across b's viewing ray (depth noise is along the ray): the
    oracle's 3D tolerance without the part that sensor noise makes unmeasurable."""
    n = int(np.count_nonzero(valid_a))
    if n == 0:
        return 0.0
    q, ui, vi, inside = reproject(depth_a, valid_a, rays, a_to_b, intr)
    ok = inside & valid_b[vi, ui]
    measured = depth_b[vi, ui]
    with np.errstate(invalid="ignore"):
        ok &= np.abs(q[:, 2] - measured) <= rel_tolerance * measured
        if lateral_tolerance is not None:
            ray = rays[vi, ui]  # distance of q from the line through b's pixel centre
            lateral = np.linalg.norm(np.cross(q, ray), axis=1) / np.linalg.norm(ray, axis=1)
            ok &= lateral <= lateral_tolerance
    return float(np.count_nonzero(ok)) / n


def relative_pose(pose_a: np.ndarray, pose_b: np.ndarray) -> np.ndarray:
    """4x4 transform taking camera-a coordinates to camera-b coordinates."""
    return np.linalg.inv(pose_b) @ pose_a


def rotation_angle_deg(rot: np.ndarray) -> np.ndarray:
    """Rotation angle(s) in degrees of (..., 3, 3) rotation matrices."""
    tr = np.trace(rot, axis1=-2, axis2=-1)
    return np.degrees(np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0)))

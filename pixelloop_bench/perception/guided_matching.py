"""Matching by projection: with a prior relative pose of two views (for the live robot, its
last fit to a map frame carried by wheel odometry), each keypoint of view a that has sensor
depth is predicted in view b, and matched only among b's keypoints within `radius` pixels of
the prediction: the nearest descriptor there, if it passes a ratio test against the second
nearest there and a is the nearest of the keypoints predicted near that b keypoint too.

At wide baselines the right match is often not the nearest descriptor over the whole image,
only over the few keypoints where it can be; the geometric check that follows still decides.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from pixelloop_bench.perception.descriptor_matching import descriptor_distances
from pixelloop_bench.perception.pixel_geometry import MIN_Z, lift, sample_depth
from pixelloop_bench.sim.camera import Intrinsics


def predicted_pixels(
    keypoints: np.ndarray,
    depth: np.ndarray,
    R: np.ndarray,  # noqa: N803
    t: np.ndarray,
    intr: Intrinsics,
) -> tuple[np.ndarray, np.ndarray]:
    """Where keypoints of a (with a's sensor depth) land in b under x_b = R x_a + t: indices of
    the keypoints that have depth and land in front of b, and their (u, v) there."""
    px = np.clip(np.round(keypoints), 0, [intr.width - 1, intr.height - 1])
    z = sample_depth(depth, px)
    has = np.flatnonzero(np.isfinite(z))
    q = lift(keypoints[has], z[has], intr) @ R.T + t
    front = q[:, 2] > MIN_Z
    q, has = q[front], has[front]
    uv = np.stack([intr.fx * q[:, 0] / q[:, 2] + intr.cx, intr.fy * q[:, 1] / q[:, 2] + intr.cy], 1)
    return has, uv


def guided_matches(
    sim: np.ndarray,
    rows: np.ndarray,
    predicted: np.ndarray,
    keypoints_b: np.ndarray,
    radius: float,
    ratio: float,
    unit: bool,
    ceiling: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Matches of keypoints `rows` of a, predicted at `predicted` in b, among b's keypoints
    within `radius` pixels: indices into a and b and the ratio-test margin 1 - d1/d2 (d2: the
    second nearest within the radius; a lone candidate is compared with `ceiling`, the
    largest possible distance). `sim`: the (Na, Nb) descriptor similarities."""
    empty = np.zeros(0, int), np.zeros(0, int), np.zeros(0, np.float32)
    if len(rows) == 0 or len(keypoints_b) == 0:
        return empty
    near = cKDTree(predicted).sparse_distance_matrix(
        cKDTree(keypoints_b), radius, output_type="ndarray"
    )
    if len(near) == 0:
        return empty
    i, j = near["i"].astype(np.intp), near["j"].astype(np.intp)
    d = descriptor_distances(sim[rows[i], j], unit)
    order = np.lexsort((d, i))  # by keypoint of a, nearest descriptor first
    i, j, d = i[order], j[order], d[order]
    starts = np.flatnonzero(np.r_[True, i[1:] != i[:-1]])
    after = np.minimum(starts + 1, len(i) - 1)
    second = (starts + 1 < len(i)) & (i[after] == i[starts])
    d1, d2 = d[starts], np.where(second, d[after], ceiling)
    by_b = np.lexsort((d, j))  # each keypoint of b: the nearest of the a predicted near it
    first_b = by_b[np.r_[True, j[by_b][1:] != j[by_b][:-1]]]
    column_best = np.full(len(keypoints_b), -1, np.intp)
    column_best[j[first_b]] = i[first_b]
    nn_a, nn_b = i[starts], j[starts]
    r = d1 / np.maximum(d2, 1e-12)
    keep = (r < ratio) & (column_best[nn_b] == nn_a)
    return rows[nn_a[keep]], nn_b[keep], (1.0 - r[keep]).astype(np.float32)

"""Dense costmaps: every pixel with sensor depth gets min_j (|P(p) - P(j)| + d_j) over the
observations j of its frame (P = camera-frame 3-D point, d_j = the observation's distance to the
goal); observation pixels keep their own d_j; pixels without depth get inf.

The work is done by the compiled kernel of `cone_fill` (dominance pruning, then tile bounds);
this module prepares its inputs: observations grouped by frame with their costs sorted, the
pixel rays of the intrinsics, and an optional extra site of cost 0 (a goal pixel that is not an
observation). The same fill builds query costmaps from a live image's matched pixels.
"""

from __future__ import annotations

import numpy as np

from pixelloop_bench.sim.camera import Intrinsics, backproject
from pixelloop_bench.topo.cone_fill import fill_frame, fill_frames

Goal = tuple[int, tuple[int, int], np.ndarray]  # (frame, (u, v), camera-frame point)


def fill_costmaps(
    depth: np.ndarray,
    intr: Intrinsics,
    frame_start: np.ndarray,
    pixels: np.ndarray,
    points: np.ndarray,
    d: np.ndarray,
    goal: Goal | None = None,
) -> np.ndarray:
    """(F, H, W) float32 costmaps of the frames of `depth` (F, H, W) from observations grouped
    by frame (frame f owns rows frame_start[f]:frame_start[f + 1] of `pixels` (u, v),
    `points` and their costs `d`), plus optionally a goal site of cost 0 in one frame.
    Observations whose pixel has no depth, or whose cost is not finite, are not sites."""
    depth = np.ascontiguousarray(depth, np.float32)
    if depth.ndim != 3:
        raise ValueError(f"depth must be (F, H, W), got shape {depth.shape}")
    n, h, w = depth.shape
    fs = np.asarray(frame_start, np.int64)
    if fs.shape != (n + 1,) or fs[0] != 0 or np.any(np.diff(fs) < 0):
        raise ValueError(f"frame_start must be {n + 1} non-decreasing offsets from 0")
    pixels = np.ascontiguousarray(pixels).reshape(-1, 2)
    points = np.ascontiguousarray(points).reshape(-1, 3)
    if pixels.dtype.kind not in "iu" or points.dtype not in (np.float32, np.float64):
        raise ValueError("pixels must be integers and points float32 or float64")
    d = np.asarray(d, np.float64).reshape(-1)
    if not len(pixels) == len(points) == len(d) == fs[-1]:
        raise ValueError(
            f"{fs[-1]} observations expected, got {len(pixels)} pixels, {len(points)} points "
            f"and {len(d)} costs"
        )
    if len(pixels) and not (
        (pixels[:, 0] >= 0).all()
        and (pixels[:, 0] < w).all()
        and (pixels[:, 1] >= 0).all()
        and (pixels[:, 1] < h).all()
    ):
        raise ValueError(f"observation pixels must lie inside the {w}x{h} image")
    if goal is not None and not (0 <= goal[0] < n and 0 <= goal[1][0] < w and 0 <= goal[1][1] < h):
        raise ValueError(f"goal {goal[:2]} is not a pixel of one of the {n} {w}x{h} frames")
    order = np.concatenate(
        [np.argsort(d[a:b]) for a, b in zip(fs[:-1], fs[1:], strict=True)] + [[]]
    ).astype(np.int64)
    rx = (np.arange(w) - intr.cx) / intr.fx
    ry = (np.arange(h) - intr.cy) / intr.fy
    out = np.empty((n, h, w), np.float32)
    fill_frames(depth, rx, ry, fs, pixels, points, d, order, out)
    if goal is not None:
        f, (u, v), point = goal
        a, b = fs[f], fs[f + 1]
        obs = np.vstack([pixels[a:b], [[u, v]]])
        q = np.vstack([points[a:b], np.asarray(point, points.dtype).reshape(1, 3)])
        c = np.append(d[a:b], 0.0)
        fill_frame(depth[f], rx, ry, obs, q, c, np.argsort(c), out[f])
    return out


def brute_force(
    depth: np.ndarray, intr: Intrinsics, pixels: np.ndarray, d: np.ndarray
) -> np.ndarray:
    """Reference fill of one frame in O(pixels x observations), for tests."""
    pts = backproject(depth, intr)
    pixels = np.asarray(pixels, np.int64)
    d = np.asarray(d, np.float64)
    q = pts[pixels[:, 1], pixels[:, 0]]
    use = np.isfinite(d) & np.isfinite(q[:, 2])
    flat = pts.reshape(-1, 3)
    out = np.full(len(flat), np.inf)
    valid = np.isfinite(flat[:, 2])
    if use.any():
        for s in range(0, len(flat), 2048):
            e = np.linalg.norm(flat[s : s + 2048, None, :] - q[None, use], axis=2)
            out[s : s + 2048] = (e + d[use][None]).min(axis=1)
    out[~valid] = np.inf
    out = out.reshape(depth.shape)
    has = np.isfinite(q[:, 2])
    out[pixels[has, 1], pixels[has, 0]] = d[has]
    return out

"""Visual odometry between consecutive frames, for the detector's near-sequential loops.

Frames a few apart along the route (a turn on the spot, a short drive) often overlap but differ
too much in viewpoint for direct matching at low resolution. Chaining the PnP poses of
consecutive frames (RGB and sensor depth only) gives their relative pose, which the dense
check then verifies like any other.
"""

from __future__ import annotations

import numpy as np

from pixelloop_bench.loops.covisibility_check import CovisibilityChecker, FrameFeatures


def consecutive_poses(
    frames: list[FrameFeatures], checker: CovisibilityChecker
) -> list[np.ndarray | None]:
    """Transform from frame k to frame k + 1 for every k (None where PnP fails)."""
    return [checker.best_pose(frames[k], frames[k + 1])[0] for k in range(len(frames) - 1)]


def chained_pose(steps: list[np.ndarray | None], i: int, j: int) -> np.ndarray | None:
    """Transform from frame i to frame j > i through the consecutive steps (None if any step
    is missing)."""
    t = np.eye(4)
    for k in range(i, j):
        if steps[k] is None:
            return None
        t = steps[k] @ t
    return t


def odometry_scores(
    frames: list[FrameFeatures],
    checker: CovisibilityChecker,
    min_gap: int,
    max_gap: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i, j) with min_gap < j - i <= max_gap and their dense-check scores under the
    chained odometry pose (0 where the chain is broken)."""
    steps = consecutive_poses(frames, checker)
    n = len(frames)
    pairs, scores = [], []
    for gap in range(min_gap + 1, max_gap + 1):
        for i in range(n - gap):
            t = chained_pose(steps, i, i + gap)
            score = 0.0 if t is None else checker.dense_score(frames[i], frames[i + gap], t)[0]
            pairs.append((i, i + gap))
            scores.append(score)
    return np.asarray(pairs, np.int64).reshape(-1, 2), np.asarray(scores, np.float64)

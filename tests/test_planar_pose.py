"""The planar pair search of the classical matcher's "planar" verification."""

from __future__ import annotations

import math

import numpy as np

from pixelloop_bench.perception.planar_pose import (
    best_planar_pose,
    count_inliers,
    height_consistent,
    pair_hypotheses,
    rotation_about_y,
)
from pixelloop_bench.sim.camera import Intrinsics

INTR = Intrinsics.from_hfov(160, 120, 90.0)


def _planar_pose(turn: float, tx: float, tz: float) -> tuple[np.ndarray, np.ndarray]:
    return rotation_about_y(math.cos(turn), math.sin(turn)), np.array([tx, 0.0, tz])


def _scene(rng: np.random.Generator, n: int) -> np.ndarray:
    """Points in front of camera a: x in [-2, 2], y in [-0.8, 0.8], z in [1.5, 5]."""
    return np.stack(
        [rng.uniform(-2, 2, n), rng.uniform(-0.8, 0.8, n), rng.uniform(1.5, 5, n)], axis=1
    )


def _project(p: np.ndarray) -> np.ndarray:
    return np.stack(
        [INTR.fx * p[:, 0] / p[:, 2] + INTR.cx, INTR.fy * p[:, 1] / p[:, 2] + INTR.cy], 1
    )


def test_rotation_about_y_is_a_rotation_that_keeps_heights():
    R = rotation_about_y(np.cos(0.7), np.sin(0.7))  # noqa: N806
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) > 0
    p = np.array([1.0, -0.4, 2.0])
    assert (R @ p)[1] == p[1]


def test_two_exact_matches_give_back_the_pose():
    R, t = _planar_pose(0.4, 0.3, -0.8)  # noqa: N806
    pa = np.array([[-1.0, 0.2, 3.0], [1.2, -0.3, 4.0]])
    pb = pa @ R.T + t
    Rh, th = pair_hypotheses(pa, pb, tol=0.01, rel=0.0)  # noqa: N806
    assert len(Rh) == 1
    np.testing.assert_allclose(Rh[0], R, atol=1e-9)
    np.testing.assert_allclose(th[0], t, atol=1e-9)


def test_pairs_whose_distances_disagree_make_no_hypothesis():
    pa = np.array([[-1.0, 0.0, 3.0], [1.0, 0.0, 3.0]])
    pb = np.array([[-1.0, 0.0, 3.0], [2.0, 0.0, 3.0]])  # 2 m apart in a, 3 m in b: not rigid
    assert len(pair_hypotheses(pa, pb, tol=0.03, rel=0.02)[0]) == 0
    near = np.array([[0.0, 0.0, 3.0], [0.1, 0.0, 3.0]])  # closer than MIN_BASE
    assert len(pair_hypotheses(near, near, tol=0.03, rel=0.02)[0]) == 0


def test_height_consistency_rejects_a_point_that_changes_height():
    pa = np.array([[0.0, 0.2, 2.0], [0.0, 0.2, 2.0]])
    pb = np.array([[0.5, 0.21, 3.0], [0.5, 0.5, 3.0]])
    np.testing.assert_array_equal(height_consistent(pa, pb, 0.03, 0.02), [True, False])


def test_count_inliers_counts_projections_within_the_threshold():
    rng = np.random.default_rng(1)
    pts = _scene(rng, 50)
    R, t = _planar_pose(0.2, 0.1, 0.3)  # noqa: N806
    px = _project(pts @ R.T + t)
    px[:10] += 3.0  # 10 pixels off by 4.2 px
    counts = count_inliers(
        np.stack([R, np.eye(3)]), np.stack([t, np.zeros(3)]), pts, px, INTR.K, 1.5
    )
    assert counts[0] == 40
    assert counts[1] < 10


def test_best_pose_is_found_among_nine_outliers_in_ten():
    """At a 10 % inlier ratio (where 4-point RANSAC needs ~10^4 draws) every pair is tried."""
    rng = np.random.default_rng(2)
    R, t = _planar_pose(-0.5, 0.6, -1.0)  # noqa: N806
    n_in, n_out = 12, 108
    pa = _scene(rng, n_in + n_out)
    pb = pa @ R.T + t
    pb[:, 2] += rng.normal(0, 0.01, len(pb))  # sensor depth noise in b
    # outliers: a wrong point of b for each of the last n_out matches
    pb[n_in:] = _scene(rng, n_out) @ R.T + t
    px = _project(pb)
    order = rng.permutation(len(pa))
    found = best_planar_pose(pa[order], pb[order], pa[order], px[order], INTR.K, 1.5)
    assert found is not None
    Rh, th, inliers = found  # noqa: N806
    assert n_in - 2 <= inliers <= n_in + 3
    assert abs(math.atan2(Rh[0, 2], Rh[0, 0]) - (-0.5)) < 0.02
    np.testing.assert_allclose(th, t, atol=0.05)


def test_no_hypothesis_without_two_usable_matches():
    pa = np.array([[0.0, 0.0, 2.0]])
    assert best_planar_pose(pa, pa, pa, _project(pa), INTR.K, 1.5) is None

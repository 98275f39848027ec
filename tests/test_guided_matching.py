"""Matching by projection: the gate around the predicted pixel, its ratio and mutual checks,
the prediction itself, and what a good prior pose adds on wide-baseline frame pairs."""

from __future__ import annotations

import numpy as np

from pixelloop_bench.perception.classical import ClassicalMatcher, RelativePose
from pixelloop_bench.perception.depth import NoisyDepth
from pixelloop_bench.perception.descriptor_matching import similarities
from pixelloop_bench.perception.guided_matching import guided_matches, predicted_pixels
from pixelloop_bench.perception.precision import camera_separation, reprojection_errors
from pixelloop_bench.perception.views import map_view
from pixelloop_bench.sim.camera import Intrinsics


def _unit(x: np.ndarray) -> np.ndarray:
    return (x / np.linalg.norm(x, axis=1, keepdims=True)).astype(np.float32)


def test_guided_matches_search_only_near_the_prediction():
    rng = np.random.default_rng(0)
    db = _unit(np.abs(rng.normal(size=(4, 128))))
    # a0 is closest in descriptor to b1 (far from where a0 is predicted), then to b0 (near)
    da = _unit(np.stack([db[1] + 0.8 * db[0], db[2] + 0.05 * db[3], db[3]]))
    kb = np.array([[10.0, 10.0], [100.0, 80.0], [50.0, 50.0], [53.0, 50.0]])
    predicted = np.array([[12.0, 11.0], [51.0, 50.0], [60.0, 90.0]])
    sim, unit = similarities(da, db)
    assert np.argmax(sim[0]) == 1  # the global nearest neighbour is the far one
    ia, ib, conf = guided_matches(sim, np.arange(3), predicted, kb, 5.0, 0.85, unit, np.sqrt(2))
    # a0 -> b0 (alone in its gate: compared with the ceiling); a1 -> b2 passes the ratio test
    # against b3 in the same gate; a2's gate holds no keypoint
    assert ia.tolist() == [0, 1] and ib.tolist() == [0, 2]
    assert ((conf > 0) & (conf < 1)).all()
    # a descriptor halfway between the two keypoints of its gate fails the ratio test
    mid = _unit(db[[2]] + db[[3]])
    sim, _ = similarities(mid, db)
    args = (sim, np.array([0]), predicted[[1]], kb, 5.0)
    assert len(guided_matches(*args, 0.85, unit, np.sqrt(2))[0]) == 0
    assert len(guided_matches(*args, 1.0, unit, np.sqrt(2))[0]) == 1


def test_guided_matches_keep_one_keypoint_of_a_per_keypoint_of_b():
    db = _unit(np.eye(128)[:2] + 0.01)
    da = _unit(np.stack([db[0] + 0.3 * db[1], db[0] + 0.01 * db[1]]))  # both nearest b0
    kb = np.array([[20.0, 20.0], [80.0, 80.0]])
    predicted = np.array([[21.0, 20.0], [19.0, 20.0]])
    sim, unit = similarities(da, db)
    ia, ib, _ = guided_matches(sim, np.array([0, 1]), predicted, kb, 4.0, 1.0, unit, np.sqrt(2))
    assert ia.tolist() == [1] and ib.tolist() == [0]  # the nearer of the two only


def test_predicted_pixels_follow_the_pose_and_skip_pixels_without_depth():
    intr = Intrinsics.from_hfov(160, 120, 90.0)
    depth = np.full((120, 160), 2.0, np.float32)
    depth[10, 20] = 0.0  # no return
    kp = np.array([[80.0, 60.0], [20.0, 10.0], [100.0, 70.0]])
    rows, uv = predicted_pixels(kp, depth, np.eye(3), np.zeros(3), intr)
    assert rows.tolist() == [0, 2]
    np.testing.assert_allclose(uv, kp[[0, 2]], atol=1e-9)
    # moving 1 m towards the points doubles their offset from the principal point
    rows, uv = predicted_pixels(kp, depth, np.eye(3), np.array([0.0, 0.0, -1.0]), intr)
    np.testing.assert_allclose(uv[1] - (intr.cx, intr.cy), 2 * (kp[2] - (intr.cx, intr.cy)))


def _wide_pairs(run, lo: float, hi: float, k: int = 12) -> list[tuple[int, int]]:
    dist, _ = camera_separation(run.poses)
    i, j = np.nonzero(np.triu((dist >= lo) & (dist < hi), 5))
    pick = np.linspace(0, len(i) - 1, min(k, len(i))).round().astype(int)
    return [(int(i[p]), int(j[p])) for p in pick]


def test_a_good_prior_verifies_more_wide_baseline_pairs(tiny_run):
    """Frame pairs 0.6-1.5 m apart: a prior a few centimetres and a degree off the true
    relative pose verifies at least as many pairs, with more correct matches, as none; and
    without a prior the matches are what they were without guidance."""
    matcher = ClassicalMatcher(max_features=700, densify=False)
    noisy = NoisyDepth()
    rng = np.random.default_rng(0)
    counts = np.zeros((2, 2))  # (no prior, prior) x (pairs verified, correct matches)
    for i, j in _wide_pairs(tiny_run, 0.6, 1.5):
        a, b = map_view(tiny_run, i, noisy), map_view(tiny_run, j, noisy)
        fa, fb = matcher.features(a), matcher.features(b)
        true = np.linalg.inv(tiny_run.poses[j]) @ tiny_run.poses[i]
        yaw = np.radians(1.0)
        off = np.array([[np.cos(yaw), 0, -np.sin(yaw)], [0, 1, 0], [np.sin(yaw), 0, np.cos(yaw)]])
        prior = RelativePose(off @ true[:3, :3], true[:3, 3] + rng.normal(0, 0.03, 3), 0)
        plain = matcher.verify_features(fa, fb, a, b)[0]
        np.testing.assert_array_equal(plain.pixels_b, matcher.match(a, b).pixels_b)
        for row, m in enumerate((plain, matcher.verify_features(fa, fb, a, b, prior=prior)[0])):
            err = reprojection_errors(
                m, tiny_run.poses[i], tiny_run.poses[j], tiny_run.depth(i), tiny_run.intrinsics
            )
            counts[row] += (len(m) >= 8, np.sum(err <= 2.0))
    assert counts[1, 0] >= counts[0, 0]
    assert counts[1, 1] > 1.2 * counts[0, 1] > 0

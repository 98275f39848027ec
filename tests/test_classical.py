"""The classical matcher: precise matches on adjacent frames, only what a robot has, the
planar verification, second neighbours and the cache description of its settings."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pixelloop_bench.perception.classical import ClassicalMatcher, ClassicalParams
from pixelloop_bench.perception.depth import NoisyDepth
from pixelloop_bench.perception.precision import reprojection_errors
from pixelloop_bench.perception.types import View
from pixelloop_bench.perception.views import map_view

ADJACENT = [(i, i + 1) for i in range(0, 60, 6)]


@pytest.fixture(scope="module")
def matcher():
    return ClassicalMatcher()


@pytest.fixture(scope="module")
def adjacent_matches(tiny_run, matcher):
    """Matches of adjacent frames from views without pose or rendered depth."""
    noisy = NoisyDepth()
    out = []
    for i, j in ADJACENT:
        a, b = map_view(tiny_run, i, noisy), map_view(tiny_run, j, noisy)
        assert a.pose is None and a.gt_depth is None
        out.append((i, j, a, b, matcher.match(a, b)))
    return out


def test_classical_params_are_validated():
    with pytest.raises(ValueError, match="detector"):
        ClassicalParams(detector="surf")
    with pytest.raises(ValueError, match="ratio"):
        ClassicalParams(ratio=1.5)
    with pytest.raises(ValueError, match="min_inliers"):
        ClassicalParams(min_inliers=3)


def test_classical_matches_adjacent_frames_precisely(tiny_run, adjacent_matches):
    judged = correct = 0
    counts = []
    for i, j, _, _, m in adjacent_matches:
        err = reprojection_errors(
            m, tiny_run.poses[i], tiny_run.poses[j], tiny_run.depth(i), tiny_run.intrinsics
        )
        ok = np.isfinite(err)
        judged += ok.sum()
        correct += (err[ok] <= 2.0).sum()
        counts.append(len(m))
    assert judged > 0.95 * sum(counts)
    assert correct / judged >= 0.9
    assert np.median(counts) >= 100


def test_classical_matches_are_unique_integer_pixels_inside_the_image(adjacent_matches):
    for _, _, a, _, m in adjacent_matches:
        w, h = a.intrinsics.width, a.intrinsics.height
        assert m.pixels_a.dtype == np.int32 and m.pixels_b.dtype == np.int32
        for pix in (m.pixels_a, m.pixels_b):
            assert (pix[:, 0] >= 0).all() and (pix[:, 0] < w).all()
            assert (pix[:, 1] >= 0).all() and (pix[:, 1] < h).all()
            assert len(np.unique(pix[:, 1] * w + pix[:, 0])) == len(pix)
        assert m.confidence.dtype == np.float32
        assert ((m.confidence >= 0) & (m.confidence <= 1)).all()


def test_classical_never_reads_ground_truth(adjacent_matches, matcher):
    """Same matches when pose and rendered depth are garbage instead of None."""
    _, _, a, b, m = adjacent_matches[0]
    assert len(m) > 0
    junk = {"pose": np.full((4, 4), np.nan), "gt_depth": np.zeros_like(a.depth)}
    m2 = matcher.match(replace(a, **junk), replace(b, **junk))
    np.testing.assert_array_equal(m.pixels_a, m2.pixels_a)
    np.testing.assert_array_equal(m.pixels_b, m2.pixels_b)
    np.testing.assert_array_equal(m.confidence, m2.confidence)


def test_classical_cached_features_give_the_same_matches(adjacent_matches, matcher):
    _, _, a, b, m = adjacent_matches[1]
    fa, fb = matcher.features(a), matcher.features(b)
    m2 = matcher.match_features(fa, fb, a, b)
    np.testing.assert_array_equal(m.pixels_a, m2.pixels_a)
    np.testing.assert_array_equal(m.pixels_b, m2.pixels_b)


def test_densifying_a_verified_pair_gives_what_match_features_gives(adjacent_matches, matcher):
    """The agent verifies candidates sparse and densifies only the chosen one from the pose
    its verification found: the same matches as matching that pair densified at once."""
    import cv2

    sparse = ClassicalMatcher(replace(matcher.params, densify=False))
    for _, _, a, b, _ in adjacent_matches[:4]:
        fa, fb = matcher.features(a), matcher.features(b)
        cv2.setRNGSeed(7)
        once = matcher.match_features(fa, fb, a, b)
        cv2.setRNGSeed(7)
        verified, pose = sparse.verify_features(fa, fb, a, b)
        assert pose is not None and pose.inliers >= len(verified) > 0
        cv2.setRNGSeed(7)
        same_sparse = sparse.match_features(fa, fb, a, b)
        np.testing.assert_array_equal(verified.pixels_a, same_sparse.pixels_a)
        later = matcher.densify_verified(verified, pose, fa, fb, a, b)
        assert len(later) > 2 * len(verified)  # densification added matches
        for x, y in ((once.pixels_a, later.pixels_a), (once.pixels_b, later.pixels_b)):
            np.testing.assert_array_equal(x, y)
        np.testing.assert_allclose(once.confidence, later.confidence)
    assert sparse.densify_verified(verified, pose, fa, fb, a, b) is verified  # densify off


def test_classical_finds_nothing_between_unrelated_images(adjacent_matches, matcher):
    _, _, a, _, _ = adjacent_matches[0]
    rng = np.random.default_rng(0)
    noise = View(
        rgb=rng.integers(0, 256, a.rgb.shape, dtype=np.uint8),
        depth=rng.uniform(0.5, 5.0, a.depth.shape).astype(np.float32),
        intrinsics=a.intrinsics,
    )
    assert len(matcher.match(a, noise)) == 0
    flat = View(np.zeros_like(a.rgb), np.full_like(a.depth, np.nan), a.intrinsics)
    assert len(matcher.match(flat, a)) == 0


def test_classical_orb_and_sparse_options_work(adjacent_matches):
    _, _, a, b, dense = adjacent_matches[2]
    sparse = ClassicalMatcher(densify=False).match(a, b)
    assert 0 < len(sparse) < len(dense)
    with_depth = ClassicalMatcher(densify=False, require_depth=True).match(a, b)
    assert np.isfinite(a.depth[with_depth.pixels_a[:, 1], with_depth.pixels_a[:, 0]]).all()
    assert len(ClassicalMatcher(detector="orb", upscale=2.0).match(a, b)) > 0


def test_classical_planar_verification_is_precise_and_deterministic(tiny_run, adjacent_matches):
    """The planar pair search (no random draws) keeps as many correct matches as PnP RANSAC
    on adjacent frames, and gives the same matches on every call."""
    planar = ClassicalMatcher(geometry="planar", densify=False)
    pnp = ClassicalMatcher(densify=False)
    judged = correct = 0
    for i, j, a, b, _ in adjacent_matches:
        m = planar.match(a, b)
        again = planar.match(a, b)
        np.testing.assert_array_equal(m.pixels_b, again.pixels_b)
        assert len(m) >= 0.9 * len(pnp.match(a, b))
        err = reprojection_errors(
            m, tiny_run.poses[i], tiny_run.poses[j], tiny_run.depth(i), tiny_run.intrinsics
        )
        ok = np.isfinite(err)
        judged += ok.sum()
        correct += (err[ok] <= 2.0).sum()
    assert judged > 0 and correct / judged >= 0.95
    with pytest.raises(ValueError, match="planar_stages"):
        ClassicalParams(planar_stages=(1, 8))


def test_descriptor_matches_with_second_neighbours():
    from pixelloop_bench.perception.descriptor_matching import nearest_matches

    rng = np.random.default_rng(0)
    db = rng.normal(size=(6, 128)).astype(np.float32)
    db /= np.linalg.norm(db, axis=1, keepdims=True)
    da = db[[0, 3]] + 0.5 * db[[1, 4]]  # nearest: 0 and 3; second: 1 and 4
    da /= np.linalg.norm(da, axis=1, keepdims=True)
    ia, ib, conf = nearest_matches(da, db, 0.95, True)
    assert ia.tolist() == [0, 1] and ib.tolist() == [0, 3] and (conf > 0).all()
    ia2, ib2, conf2 = nearest_matches(da, db, 0.95, True, second=True)
    assert ia2.tolist() == [0, 1, 0, 1] and ib2.tolist() == [0, 3, 1, 4]
    np.testing.assert_array_equal(conf2[:2], conf)
    assert (conf2[2:] == 0).all()


def test_settings_added_later_keep_the_cached_maps_keys():
    """Map keys hash the matcher's settings; a setting marked `keyed_if_set` enters them only
    when changed, so adding one does not rebuild every cached map. The digest below is the
    default matcher's description since the benchmark maps were built: if it changes, every
    cache is rebuilt (mark a new setting with `_later`, or change the digest on purpose)."""
    import hashlib
    import json

    from pixelloop_bench.topo.store import describe

    text = json.dumps(describe(ClassicalMatcher()), sort_keys=True, default=str)
    assert hashlib.sha256(text.encode()).hexdigest()[:16] == "1c4760471fd94e5d"
    params = describe(ClassicalMatcher(second=True, planar_enough=12))["params"]
    assert params["second"] is True and params["planar_enough"] == 12
    assert "planar_stages" not in params

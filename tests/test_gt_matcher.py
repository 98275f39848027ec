"""The ground-truth matcher: exact correspondences, unique pixels, density, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from pixelloop_bench.perception.gt_matcher import GTMatcher, farthest_point_sample
from pixelloop_bench.perception.types import View
from pixelloop_bench.perception.views import map_view
from pixelloop_bench.sim.camera import Intrinsics, backproject, project, transform


def _identity(depth, frame_id):
    return np.array(depth, np.float32)


_identity.name = "gt"


def _views(run, i, j):
    return map_view(run, i, _identity, True), map_view(run, j, _identity, True)


def test_reprojection_error_below_half_a_pixel(tiny_run):
    matcher = GTMatcher()
    for i, j in [(0, 1), (5, 8), (20, 22)]:
        a, b = _views(tiny_run, i, j)
        m = matcher.match(a, b)
        assert len(m) > 0.5 * matcher.max_matches(a.intrinsics)
        pa = m.pixels_a.astype(int)
        pts = backproject(a.gt_depth, a.intrinsics)[pa[:, 1], pa[:, 0]]
        u, v = project(transform(np.linalg.inv(b.pose) @ a.pose, pts), b.intrinsics)
        err = np.hypot(u - m.pixels_b[:, 0], v - m.pixels_b[:, 1])
        assert err.max() < 0.5
        # The matched pixel of b sees (nearly) the same point: no occluded matches.
        zb = b.gt_depth[m.pixels_b[:, 1], m.pixels_b[:, 0]]
        zp = transform(np.linalg.inv(b.pose) @ a.pose, pts)[:, 2]
        assert np.median(np.abs(zb - zp) / zp) < 0.01


def test_unique_pixels_density_and_determinism(tiny_run):
    a, b = _views(tiny_run, 3, 4)
    m1 = GTMatcher().match(a, b)
    m2 = GTMatcher().match(a, b)
    assert np.array_equal(m1.pixels_a, m2.pixels_a) and np.array_equal(m1.pixels_b, m2.pixels_b)
    assert len(np.unique(m1.pixels_a, axis=0)) == len(m1)
    assert len(np.unique(m1.pixels_b, axis=0)) == len(m1)
    assert len(m1) == 250  # 1,000 per 320x240 scaled to 160x120
    assert len(GTMatcher(density=0.5 * 1000 / 76800).match(a, b)) == 125
    assert np.all(m1.confidence == 1)


def test_needs_ground_truth(tiny_run):
    a, b = _views(tiny_run, 0, 1)
    plain = View(a.rgb, a.depth, a.intrinsics, a.frame_id)
    with pytest.raises(ValueError, match="ground_truth=True"):
        GTMatcher().match(plain, b)


def _fps_reference(pixels, k, start):
    d0 = ((pixels - np.asarray(start)) ** 2).sum(1)
    cand = np.flatnonzero(d0 == d0.min())
    first = cand[np.argmin(pixels[cand, 1] * 10_000 + pixels[cand, 0])]
    chosen = [first]
    dist = ((pixels - pixels[first]) ** 2).sum(1).astype(float)
    raster = pixels[:, 1] * 10_000 + pixels[:, 0]
    for _ in range(k - 1):
        top = dist.max()
        idx = np.flatnonzero(dist == top)
        nxt = idx[np.argmin(raster[idx])]
        chosen.append(nxt)
        dist = np.minimum(dist, ((pixels - pixels[nxt]) ** 2).sum(1))
    return np.array(chosen)


def test_farthest_point_sampling_matches_reference():
    rng = np.random.default_rng(3)
    intr = Intrinsics.from_hfov(37, 23, 90)
    v, u = np.nonzero(rng.random((23, 37)) < 0.4)
    pixels = np.column_stack([u, v])
    got = farthest_point_sample(pixels, 40, (intr.cx, intr.cy), intr)
    assert np.array_equal(got, _fps_reference(pixels, 40, (intr.cx, intr.cy)))
    assert len(farthest_point_sample(pixels[:5], 40, (0, 0), intr)) == 5


def test_max_baseline_drops_pairs_of_cameras_further_apart(tiny_run):
    """The reach diagnostic: no matches beyond `max_baseline` metres between the cameras, the
    same matches within; and the cache description only changes when it is set."""
    near, far = _views(tiny_run, 5, 6), _views(tiny_run, 5, 8)
    gap = [np.linalg.norm(a.pose[:3, 3] - b.pose[:3, 3]) for a, b in (near, far)]
    limit = 0.5 * (gap[0] + gap[1])
    assert gap[0] < limit < gap[1]
    limited = GTMatcher(max_baseline=limit)
    np.testing.assert_array_equal(limited.match(*near).pixels_b, GTMatcher().match(*near).pixels_b)
    assert len(limited.match(*far)) == 0 < len(GTMatcher().match(*far))
    assert "max_baseline" not in GTMatcher().params and limited.params["max_baseline"] == limit
    with pytest.raises(ValueError, match="max_baseline"):
        GTMatcher(max_baseline=0.0)


def _yawed(yaw_deg: float) -> np.ndarray:
    """A camera-to-world pose looking horizontally at heading `yaw_deg` (camera z forward)."""
    t = np.radians(yaw_deg)
    forward = np.array([np.cos(t), np.sin(t), 0.0])
    down = np.array([0.0, 0.0, -1.0])
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2] = np.cross(down, forward), down, forward
    return pose


def test_viewing_angle_of_turned_cameras():
    from pixelloop_bench.perception.gt_matcher import viewing_angle

    for a, b, want in [(0, 30, 30), (10, 190, 180), (-170, 170, 20), (45, 45, 0)]:
        assert viewing_angle(_yawed(a), _yawed(b)) == pytest.approx(want, abs=1e-9)


def test_max_turn_drops_pairs_of_cameras_turned_further(tiny_run):
    """The heading diagnostic: no matches between cameras turned further apart than
    `max_turn` degrees, the same matches otherwise; the cache description only changes when
    it is set."""
    from pixelloop_bench.perception.gt_matcher import viewing_angle

    pairs = [_views(tiny_run, i, i + k) for i in range(0, len(tiny_run) - 4, 3) for k in (2, 4)]
    pairs = [(a, b) for a, b in pairs if len(GTMatcher().match(a, b))]
    turned = max(pairs, key=lambda p: viewing_angle(p[0].pose, p[1].pose))
    straight = min(pairs, key=lambda p: viewing_angle(p[0].pose, p[1].pose))
    angles = [viewing_angle(a.pose, b.pose) for a, b in (straight, turned)]
    assert angles[0] + 5 < angles[1]
    limited = GTMatcher(max_turn=0.5 * (angles[0] + angles[1]))
    assert len(limited.match(*turned)) == 0
    np.testing.assert_array_equal(
        limited.match(*straight).pixels_b, GTMatcher().match(*straight).pixels_b
    )
    assert "max_turn" not in GTMatcher().params and "max_turn" in limited.params
    with pytest.raises(ValueError, match="max_turn"):
        GTMatcher(max_turn=0.0)

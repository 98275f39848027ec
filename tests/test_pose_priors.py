"""Prior poses for matching by projection: the camera motion of a wheel-odometry step, a kept
pose carried by odometry, chained through the map run's odometry, and dropped when old."""

from __future__ import annotations

import math

import numpy as np

from pixelloop_bench.agents.localization import Candidate
from pixelloop_bench.agents.pose_priors import PosePriors, camera_step
from pixelloop_bench.perception.classical import RelativePose
from pixelloop_bench.perception.types import Matches
from pixelloop_bench.sim.camera import camera_pose


def _odometry(before: tuple, after: tuple) -> np.ndarray:
    """Wheel odometry of a step as the environment reports it (robot frame before it)."""
    (x, y, yaw), (x1, y1, yaw1) = before, after
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = x1 - x, y1 - y
    return np.array([c * dx + s * dy, -s * dx + c * dy, yaw1 - yaw])


def _relative(frame_cam: np.ndarray, live_cam: np.ndarray) -> RelativePose:
    t = np.linalg.inv(frame_cam) @ live_cam  # live camera -> frame camera
    return RelativePose(t[:3, :3], t[:3, 3], 30)


PATH = [(1.0, 2.0, 0.7), (1.2, 2.1, 0.9), (1.3, 2.4, 1.3), (1.25, 2.7, 1.8)]


def test_camera_step_is_the_camera_motion_of_the_robot_step():
    for before, after in zip(PATH, PATH[1:], strict=False):
        c0, c1 = camera_pose(*before, 0.9), camera_pose(*after, 0.9)
        np.testing.assert_allclose(
            camera_step(_odometry(before, after)), np.linalg.inv(c0) @ c1, atol=1e-12
        )


def test_a_kept_pose_is_carried_by_wheel_odometry():
    frame_cam = camera_pose(2.0, 3.0, 1.0, 0.9)
    priors = PosePriors(max_age=3)
    priors.reset()
    assert priors.prior(5) is None
    priors.observe(
        [Candidate(5, Matches.empty(), _relative(frame_cam, camera_pose(*PATH[0], 0.9)))]
    )
    for before, after in zip(PATH, PATH[1:], strict=False):
        priors.move(_odometry(before, after))
    got, want = priors.prior(5), _relative(frame_cam, camera_pose(*PATH[-1], 0.9))
    np.testing.assert_allclose(got.R, want.R, atol=1e-12)
    np.testing.assert_allclose(got.t, want.t, atol=1e-12)
    assert priors.prior(6) is None  # no map odometry to chain through
    for _ in range(2):
        priors.observe([])
    assert priors.prior(5) is not None
    priors.observe([])  # the third perception since it was kept
    assert priors.prior(5) is None


class _MapOdometry:
    """Map run odometry from known camera poses: frame k -> frame k + 1."""

    def __init__(self, cams):
        self.cams = cams

    def step(self, k: int) -> np.ndarray:
        return np.linalg.inv(self.cams[k + 1]) @ self.cams[k]


def test_frames_near_a_kept_one_are_reached_through_the_map_odometry():
    cams = [camera_pose(1.0 + 0.3 * k, 2.0, 0.1 * k, 0.9) for k in range(8)]
    live = camera_pose(*PATH[0], 0.9)
    priors = PosePriors(chain=2)
    priors.reset(_MapOdometry(cams))
    priors.observe([Candidate(4, Matches.empty(), _relative(cams[4], live))])
    for f in (2, 3, 5, 6):
        got, want = priors.prior(f), _relative(cams[f], live)
        np.testing.assert_allclose(got.R, want.R, atol=1e-9)
        np.testing.assert_allclose(got.t, want.t, atol=1e-9)
    assert priors.prior(1) is None and priors.prior(7) is None  # beyond `chain`


def test_carried_poses_are_the_young_ones_newest_first():
    cam = camera_pose(2.0, 3.0, 1.0, 0.9)
    live = camera_pose(*PATH[0], 0.9)
    priors = PosePriors(carry=2, carry_frames=2, max_age=10)
    priors.reset()
    assert priors.carried() == []
    priors.observe([Candidate(3, Matches.empty(), _relative(cam, live))])
    priors.observe([Candidate(7, Matches.empty(), _relative(cam, live))])
    assert [f for f, _ in priors.carried()] == [7, 3]
    priors.observe([])  # frame 3 was kept two perceptions ago: too old to carry
    assert [f for f, _ in priors.carried()] == [7]
    assert priors.prior(3) is not None  # still a prior for guided matching
    assert PosePriors(carry=0).carried() == []


def test_carried_matches_from_a_true_pose_land_where_the_points_are(tiny_run):
    """Dead reckoning with a perfect pose: the carried matches between two map frames, from
    their sensor depth, reproject onto the true pixels."""
    from pixelloop_bench.agents.pose_priors import carried_matches
    from pixelloop_bench.perception.depth import NoisyDepth
    from pixelloop_bench.perception.gt_matcher import GTMatcher
    from pixelloop_bench.perception.precision import reprojection_errors
    from pixelloop_bench.perception.views import map_view

    noisy = NoisyDepth()
    i, j = 20, 23
    a, b = map_view(tiny_run, i, noisy), map_view(tiny_run, j, noisy)
    pose = _relative(tiny_run.poses[j], tiny_run.poses[i])
    m = carried_matches(a, b, pose, GTMatcher(depth_atol=0.05, depth_rtol=0.03))
    assert len(m) >= 100
    err = reprojection_errors(
        m, tiny_run.poses[i], tiny_run.poses[j], tiny_run.depth(i), tiny_run.intrinsics
    )
    ok = np.isfinite(err)
    assert ok.mean() > 0.9 and np.median(err[ok]) <= 1.0 and (err[ok] <= 2.0).mean() >= 0.9
    # a pose 30 cm off carries matches that miss
    off = RelativePose(pose.R, pose.t + np.array([0.3, 0.0, 0.0]), 0)
    bad = carried_matches(a, b, off, GTMatcher(depth_atol=0.05, depth_rtol=0.03))
    err = reprojection_errors(
        bad, tiny_run.poses[i], tiny_run.poses[j], tiny_run.depth(i), tiny_run.intrinsics
    )
    assert np.nanmedian(err) > 5.0


class _RecordingMatcher:
    """Verifies every pair and records the prior it was given."""

    def __init__(self, takes_prior: bool):
        self.priors = []
        if takes_prior:
            self.verify_features = self._verify_with_prior
        else:
            self.verify_features = self._verify

    def features(self, view):
        return view

    def _verify(self, fa, fb, a, b):
        self.priors.append("not given")
        return _twenty_matches(), None

    def _verify_with_prior(self, fa, fb, a, b, prior=None):
        self.priors.append(prior)
        return _twenty_matches(), None


def _twenty_matches() -> Matches:
    return Matches(
        np.zeros((20, 2), np.int32), np.zeros((20, 2), np.int32), np.ones(20, np.float32)
    )


def test_the_localizer_hands_kept_poses_to_a_matcher_that_takes_them():
    from types import SimpleNamespace

    from pixelloop_bench.agents.localization import LocalizerConfig, VisualLocalizer

    navmap = SimpleNamespace(shared={}, view=lambda i: f"view {i}", run=[0] * 10, loop_partners={})
    kept = _relative(camera_pose(2.0, 3.0, 1.0, 0.9), camera_pose(*PATH[0], 0.9))
    for takes in (True, False):
        matcher = _RecordingMatcher(takes)
        localizer = VisualLocalizer(navmap, matcher, LocalizerConfig(min_matches=8))
        priors = PosePriors()
        priors.reset()
        priors.observe([Candidate(4, Matches.empty(), kept)])
        localizer.priors = priors
        localizer.verify("live", "live", [4, 6])
        if takes:
            np.testing.assert_allclose(matcher.priors[0].t, kept.t)
            assert matcher.priors[1] is None  # frame 6: no kept pose, no map odometry
        else:
            assert matcher.priors == ["not given", "not given"]

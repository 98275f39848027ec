from __future__ import annotations

import math

import numpy as np
import pytest

from pixelloop_bench.agents.route_reversal import (
    MapOdometry,
    RouteReversal,
    planar_fit,
    planar_ransac,
)
from pixelloop_bench.perception.types import View
from pixelloop_bench.sim.camera import SensorSettings


def planar_transform(theta: float, right: float, forward: float) -> np.ndarray:
    """A camera transform: rotation about the vertical (y) axis, translation in x and z."""
    c, s = math.cos(theta), math.sin(theta)
    t = np.eye(4)
    t[0, 0], t[0, 2], t[2, 0], t[2, 2] = c, -s, s, c
    t[0, 3], t[2, 3] = right, forward
    return t


def test_planar_fit_and_ransac_recover_a_floor_motion():
    rng = np.random.default_rng(1)
    a = np.column_stack([rng.uniform(-2, 2, 60), rng.uniform(-1, 1, 60), rng.uniform(1, 5, 60)])
    truth = planar_transform(0.2, 0.1, -0.35)
    b = a @ truth[:3, :3].T + truth[:3, 3]
    assert planar_fit(a, b) == pytest.approx(truth, abs=1e-9)
    noisy = b + rng.normal(0, 0.01, b.shape)
    noisy[:30] = rng.uniform(-3, 3, (30, 3))  # half the matches wrong
    fit = planar_ransac(a, noisy)
    assert fit is not None
    assert np.abs(fit[[0, 2], 3] - truth[[0, 2], 3]).max() < 0.03
    assert abs(math.atan2(fit[2, 0], fit[0, 0]) - 0.2) < math.radians(1)
    assert planar_ransac(a[:5], b[:5]) is None  # too few to trust


def loop_ransac(a, b, tolerance=0.08, iterations=300, min_inliers=6):
    """planar_ransac as one fit per draw: the readable reference of the vectorized search."""
    rng = np.random.default_rng(0)
    tol = tolerance * np.maximum(1.0, b[:, 2] / 2.0)
    best, best_n = None, 0
    for _ in range(iterations):
        pair = rng.choice(len(a), 2, replace=False)
        t = planar_fit(a[pair], b[pair])
        inliers = np.linalg.norm((a @ t[:3, :3].T + t[:3, 3] - b)[:, [0, 2]], axis=1) < tol
        if inliers.sum() > best_n:
            best, best_n = inliers, int(inliers.sum())
    if best_n < min_inliers:
        return None
    for _ in range(3):
        t = planar_fit(a[best], b[best])
        inliers = np.linalg.norm((a @ t[:3, :3].T + t[:3, 3] - b)[:, [0, 2]], axis=1) < tol
        if inliers.sum() < min_inliers:
            break
        best = inliers
    return planar_fit(a[best], b[best])


@pytest.mark.parametrize("seed", range(6))
def test_planar_ransac_finds_the_fit_of_a_draw_by_draw_search(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(8, 200))
    a = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-1, 1, n), rng.uniform(0.5, 6, n)])
    truth = planar_transform(rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3), rng.uniform(-1, 1))
    b = a @ truth[:3, :3].T + truth[:3, 3] + rng.normal(0, 0.03, (n, 3))
    wrong = rng.random(n) < rng.uniform(0.2, 0.9)
    b[wrong] = rng.uniform(-3, 3, (int(wrong.sum()), 3))
    expected, fit = loop_ransac(a, b), planar_ransac(a, b)
    assert (expected is None) == (fit is None)
    if fit is not None:
        assert fit == pytest.approx(expected, abs=1e-12)


def test_frames_back_go_down_to_the_cheapest_frame_if_it_saves_enough():
    reversal = RouteReversal(max_frames=10, margin=0.5)
    costs = np.array([9.0, 8.0, 3.0, 4.0, 5.0, 6.0, 7.0, 7.5, 8.0, 9.0, 9.5, 10.0])
    assert reversal.frames_back(11, costs, score=9.0) == list(range(10, 1, -1))
    assert reversal.frames_back(11, costs, score=3.2) == []  # the view found is as good
    assert reversal.frames_back(5, costs, score=9.0) == [4, 3, 2]
    assert reversal.frames_back(0, costs, score=9.0) == []


def test_pass_back_takes_the_pass_whose_frames_behind_end_cheapest():
    """A route through one place twice, at frames 4 and 14: behind 14 the costs only rise,
    behind 4 they fall to 1 at frame 1. With `passes` the drive back goes behind frame 4."""
    table = np.array([6.0, 1.0, 3.0, 5.0, 7.0, 7.5, 8.0, 8.5, 9.0, 9.5, 7.9, 8.0, 8.2, 8.4, 9.0])

    def costs(f: int) -> float:
        return float(table[f])

    one, both = RouteReversal(max_frames=8), RouteReversal(max_frames=8, passes=True)
    assert one.pass_back([14, 4], costs, score=9.0) == (14, [13, 12, 11, 10])
    assert both.pass_back([14, 4], costs, score=9.0) == (4, [3, 2, 1])
    # a pass with nothing cheaper behind it is passed over
    assert both.pass_back([4, 14], costs, score=9.0) == (4, [3, 2, 1])
    # the reference's neighbours are the same pass: behind 13 the path would end at frame 5
    assert both.frames_back(13, table, score=9.0)[-1] == 5
    assert both.pass_back([14, 13], costs, score=9.0) == (14, [13, 12, 11, 10])
    assert both.pass_back([11, 4], costs, score=0.5) == (11, [])


def test_reversal_drives_through_the_points_by_odometry():
    reversal = RouteReversal(reach=0.1)
    reversal.reset()
    reversal.move(np.array([0.0, 0.0, math.pi / 2]))  # the robot turned left before the plan
    at = reversal.pose
    poses = np.array([[-1.0, 0.0, 0.0], [-2.0, 0.0, 0.0]])  # behind it, then further
    reversal.start(poses, [9, 8], at=at)
    assert reversal.active and reversal.reversals == 1
    assert reversal.target() == pytest.approx([-1.0, 0.0])
    reversal.move(np.array([0.0, 0.0, math.pi]))  # turn around: the point is now ahead
    assert reversal.target() == pytest.approx([1.0, 0.0], abs=1e-9)
    reversal.move(np.array([1.0, 0.0, 0.0]))
    assert reversal.target() == pytest.approx([1.0, 0.0], abs=1e-9)  # the next point
    reversal.move(np.array([0.95, 0.0, 0.0]))
    assert reversal.target() is None and not reversal.active
    assert reversal.look_back() is None  # without face_end: costmap following from here


def test_reversal_faces_the_last_map_view_at_the_end_of_the_path():
    reversal = RouteReversal(reach=0.1, face_end=True)
    reversal.reset()
    # one frame 1 m behind, whose map camera looked the robot's way (heading 0)
    reversal.start(np.array([[-1.0, 0.0, 0.0]]), [9])
    assert reversal.look_back() is None  # driving: no turn asked
    reversal.move(np.array([0.0, 0.0, math.pi]))  # turned round to drive back
    reversal.move(np.array([0.95, 0.0, 0.0]))
    assert reversal.target() is None and not reversal.active
    # now facing pi away from the map camera: turn by pi (either way), then localize
    assert abs(reversal.look_back()) == pytest.approx(math.pi)
    reversal.move(np.array([0.0, 0.0, math.pi - 0.1]))
    assert reversal.look_back() == 0.0  # within tolerance: perceive facing the map view
    reversal.perceived()
    assert reversal.look_back() is None
    reversal.start(np.array([[1.0, 0.0, math.pi]]), [9])  # 1 m ahead, looking back at us
    reversal.move(np.array([1.0, 0.0, 0.0]))
    assert reversal.target() is None and abs(reversal.look_back()) > 0.5
    reversal.localized()  # a perception found a reference while turning: costmap following
    assert reversal.look_back() is None
    reversal.start(np.array([[1.0, 0.0, math.pi]]), [9])  # 1 m ahead, looking back at us
    reversal.move(np.array([1.0, 0.0, 0.0]))
    assert reversal.target() is None and abs(reversal.look_back()) > 0.5
    reversal.stop()  # blocked while turning (the stuck rule): costmap following again
    assert reversal.look_back() is None


def test_map_odometry_follows_the_tiny_map_run(tiny_scene, cache_dir):
    """Camera positions of the frames behind a reference, from RGB and sensor depth only,
    against the ground-truth poses of the map run."""
    from pixelloop_bench.agents.navmap import NavMap
    from pixelloop_bench.mapping.maprun import load_map_run

    run = load_map_run(tiny_scene, SensorSettings(160, 120), cache_dir=cache_dir)
    odometry = MapOdometry(NavMap(run, "none", "classical", "noisy", cache_dir))
    reference = 12
    frames = list(range(reference - 1, reference - 9, -1))
    poses = odometry.camera_poses(odometry.navmap.view(reference), reference, frames)
    points = poses[:, :2]
    x0, y0, yaw0 = run.states[reference]
    c, s = math.cos(yaw0), math.sin(yaw0)
    errors = []
    for f, p in zip(frames, points, strict=False):
        dx, dy = run.states[f][0] - x0, run.states[f][1] - y0
        errors.append(np.hypot(*(p - [c * dx + s * dy, -s * dx + c * dy])))
    travelled = np.linalg.norm(
        np.diff(run.states[reference - 8 : reference + 1, :2], axis=0), axis=1
    )
    headings = [
        (run.states[f][2] - yaw0 - p[2] + math.pi) % (2 * math.pi) - math.pi
        for f, p in zip(frames, poses, strict=False)
    ]
    assert max(np.abs(headings)) < math.radians(5)
    assert len(points) == len(frames)
    assert travelled.sum() > 1.0  # the frames do span a drive
    assert max(errors) < 0.05 + 0.05 * travelled.sum()


def test_camera_poses_without_a_live_fit_fall_back_only_when_asked(tiny_scene, cache_dir):
    """A live view that matches nothing: the path from the identity guess (the live camera
    taken for the reference's), or, without `fallback`, no path (following a guess
    re-measured at every perception would turn the robot about)."""
    from pixelloop_bench.agents.navmap import NavMap
    from pixelloop_bench.mapping.maprun import load_map_run

    run = load_map_run(tiny_scene, SensorSettings(160, 120), cache_dir=cache_dir)
    odometry = MapOdometry(NavMap(run, "none", "classical", "noisy", cache_dir))
    reference, frames = 12, [11, 10, 9]
    mapped = odometry.navmap.view(reference)
    blank = View(np.full_like(mapped.rgb, 128), mapped.depth, mapped.intrinsics)
    guessed = odometry.camera_poses(blank, reference, frames)
    measured = odometry.camera_poses(mapped, reference, frames, fallback=False)
    assert len(guessed) == 3 and guessed[0, 0] < 0  # frame 11 lies behind
    assert odometry.camera_poses(blank, reference, frames, fallback=False).shape == (0, 3)
    assert measured == pytest.approx(guessed, abs=0.02)  # the view itself: the identity


def test_reversal_looks_back_to_anchor_and_re_measures_the_path():
    reversal = RouteReversal(reach=0.1, anchor_every=1.0, anchor_perceptions=2)
    reversal.reset()
    # six frames straight behind, the map camera looking the other way (heading 0)
    poses = np.array([[-0.5 * k, 0.0, 0.0] for k in range(1, 7)])
    reversal.start(poses, [9, 8, 7, 6, 5, 4])
    assert reversal.look_back() is None  # nothing driven yet
    reversal.move(np.array([0.0, 0.0, math.pi]))  # turned round to drive back
    for _ in range(11):
        reversal.move(np.array([0.1, 0.0, 0.0]))
        reversal.target()  # as the agent asks every step: reached points are dropped
    assert reversal.frames_left() == [7, 6, 5, 4]
    turn = reversal.look_back()  # 1.1 m driven: face the way the map camera looked
    assert turn == pytest.approx(math.pi) or turn == pytest.approx(-math.pi)
    reversal.move(np.array([0.0, 0.0, math.pi]))
    assert reversal.look_back() == 0.0  # facing it: perceive
    reversal.perceived()
    assert reversal.look_back() == 0.0  # one try left
    # localized: the rest of the path re-measured from here, 0.3 m further than thought
    reversal.anchor(np.array([[-0.7 - 0.5 * k, 0.0, 0.0] for k in range(4)]), [7, 6, 5, 4])
    assert reversal.anchors == 1 and reversal.reversals == 1
    assert reversal.look_back() is None  # driving on
    assert reversal.target() == pytest.approx([-0.7, 0.0], abs=1e-9)
    reversal.perceived()  # a perception while driving changes nothing
    assert reversal.frames_left() == [7, 6, 5, 4]


def test_optional_parts_are_off_on_or_set_from_a_mapping():
    from pixelloop_bench.agents.base import optional_part
    from pixelloop_bench.agents.registry import AgentSpec, make_agent
    from pixelloop_bench.config import ConfigError

    assert optional_part(RouteReversal, False) is None
    assert optional_part(RouteReversal, True).max_frames == RouteReversal.max_frames
    assert optional_part(RouteReversal, {"follow": True}).follow is True
    agent = make_agent(AgentSpec("p", "pixelloop", {"reverse": {"max_frames": 25}}))
    assert agent.reversal.max_frames == 25 and agent.look is None
    with pytest.raises(ConfigError, match="bad params"):
        make_agent(AgentSpec("p", "pixelloop", {"reverse": {"max_frame": 25}}))


def test_a_drive_back_that_ends_rearms_the_check_while_repeats_remain():
    reversal = RouteReversal(reach=0.1, repeat=1)
    reversal.reset()
    assert not reversal.ended()  # nothing driven yet
    reversal.start(np.array([[1.0, 0.0, 0.0]]), [9])
    assert not reversal.ended()  # driving
    reversal.move(np.array([0.95, 0.0, 0.0]))
    assert reversal.target() is None
    assert reversal.ended()  # the first drive back is done: one more allowed
    assert not reversal.ended()  # once only
    reversal.start(np.array([[1.0, 0.0, 0.0]]), [8])
    assert not reversal.ended()
    reversal.stop()  # blocked on the way: it ended, but no repeat is left
    assert reversal.reversals == 2 and not reversal.ended()
    assert not RouteReversal(repeat=0).ended()
    without = RouteReversal(reach=0.1)  # the default: no repeat
    without.start(np.array([[1.0, 0.0, 0.0]]), [9])
    without.ended()
    without.stop()
    assert not without.ended()


def test_arrive_stops_a_drive_back_at_a_view_as_cheap_as_its_end():
    poses = np.array([[-1.0, 0.0, 0.0], [-2.0, 0.0, 0.0], [-3.0, 0.0, 0.0]])
    reversal = RouteReversal(reach=0.1, arrive=True, repeat=1)
    reversal.reset()
    reversal.start(poses, [9, 8, 7], end_score=4.0)
    reversal.ended()
    reversal.localized(6.5)  # a view dearer than the path's last frame: drive on
    assert reversal.active and reversal.arrivals == 0
    # re-anchored on the way: the end's cost is still that of the last frame
    reversal.anchor(poses[1:], [8, 7])
    reversal.localized(4.2)
    assert reversal.active
    reversal.localized(4.0)  # as cheap as the end: stop here and follow this view
    assert not reversal.active and reversal.arrivals == 1
    assert reversal.ended()  # the check is re-armed as after any drive back
    reversal.localized(1.0)  # nothing to stop
    assert reversal.arrivals == 1
    without = RouteReversal(reach=0.1)  # the default drives every path to its end
    without.start(poses, [9, 8, 7], end_score=4.0)
    without.localized(0.5)
    assert without.active and without.arrivals == 0
    unscored = RouteReversal(arrive=True)  # a path started without an end score never arrives
    unscored.start(poses, [9, 8, 7])
    unscored.localized(0.0)
    assert unscored.active

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pixelloop_bench.agents.goal_homing import GoalHoming, goal_in_live, goal_point
from pixelloop_bench.sim.camera import Intrinsics


def test_goal_point_back_projects_the_median_depth_around_the_pixel():
    intr = Intrinsics(160, 120, 80.0, 80.0, 80.0, 60.0)
    depth = np.full((120, 160), 2.0, np.float32)
    depth[60, 120] = 0.0  # a hole at the pixel itself
    depth[59, 119] = 9.0  # and a speckle beside it: the median ignores both
    point = goal_point(depth, (120, 60), intr)
    assert point == pytest.approx([1.0, 0.0, 2.0])
    assert goal_point(np.zeros_like(depth), (120, 60), intr) is None


def test_goal_in_live_places_a_map_frames_pixel_seen_from_a_later_frame(tiny_run, cache_dir):
    """The goal pixel's floor point of map frame 8, placed from the view of frame 12 (RGB and
    sensor depth only), against the ground-truth poses."""
    from pixelloop_bench.agents.navmap import NavMap
    from pixelloop_bench.agents.route_reversal import MapOdometry

    navmap = NavMap(tiny_run, "none", "classical", "noisy", cache_dir)
    odometry = MapOdometry(navmap)
    goal_frame, live = 8, 12
    intr = tiny_run.intrinsics
    depth = navmap.view(goal_frame).depth
    pixel = (80, 100)  # floor, below the image centre
    point = goal_point(depth, pixel, intr)
    assert point is not None
    world = tiny_run.poses[goal_frame] @ np.append(point, 1.0)
    x, y, yaw = tiny_run.states[live]
    dx, dy = world[0] - x, world[1] - y
    truth = [math.cos(yaw) * dx + math.sin(yaw) * dy, -math.sin(yaw) * dx + math.cos(yaw) * dy]
    estimate = goal_in_live(odometry, navmap.view(live), live, goal_frame, point, chain=8)
    assert estimate is not None
    assert np.hypot(*(estimate - truth)) < 0.15
    assert np.hypot(*truth) > 0.5  # frame 12 is not where frame 8 stood


class ChainOnly:
    """Map odometry whose live view fits reference frame 5 only (not the goal frame), with
    known steps between consecutive map frames: each moves the camera 0.5 m forward."""

    def features(self, view):
        return "live"

    def __init__(self, live_to_reference: np.ndarray) -> None:
        self.live_to_reference = live_to_reference

    def frame(self, i: int):
        return i

    def pose(self, a, b, min_inliers, fallback):
        return self.live_to_reference if (a, b) == ("live", 5) else None

    def step(self, k: int) -> np.ndarray:
        t = np.eye(4)
        t[2, 3] = -0.5  # points seen from frame k + 1 are 0.5 m nearer
        return t


def test_goal_in_live_chains_through_the_reference_by_map_odometry():
    """The live camera stands 1 m behind reference frame 5."""
    live_to_reference = np.eye(4)
    live_to_reference[2, 3] = -1.0
    odometry = ChainOnly(live_to_reference)
    point = np.array([0.2, 0.9, 1.0])  # 1 m ahead of the goal frame's camera, 0.2 m right
    ahead = goal_in_live(odometry, None, 5, 7, point, chain=8)  # goal frame 1 m further on
    assert ahead == pytest.approx([3.0, -0.2])
    behind = goal_in_live(odometry, None, 5, 3, point, chain=8)  # goal frame 1 m back
    assert behind == pytest.approx([1.0, -0.2])
    assert goal_in_live(odometry, None, 5, 14, point, chain=8) is None  # too far to chain


def test_homing_follows_an_estimate_by_odometry_and_drops_one_reached_in_vain():
    homing = GoalHoming(near=3.0, max_range=4.0, reach=0.2, pause=5, patience=100)
    homing.reset()
    assert not homing.wants(3.5) and homing.wants(2.0)
    homing.measure(np.array([6.0, 0.0]))  # too far to believe
    assert homing.target() is None and homing.measured == 0
    homing.measure(np.array([1.0, 1.0]))
    homing.move(np.array([0.0, 0.0, math.pi / 2]))  # turned left: the goal is now ahead-right
    assert homing.target() == pytest.approx([1.0, -1.0])
    homing.move(np.array([1.0, -0.9, 0.0]))
    assert homing.target() is None  # reached, and the episode did not end: dropped
    assert homing.dropped == 1 and not homing.wants(1.0)  # paused
    for _ in range(5):
        homing.move(np.zeros(3))
    assert homing.wants(1.0)


def test_homing_gives_up_an_estimate_it_cannot_reach():
    homing = GoalHoming(patience=3, pause=10)
    homing.reset()
    homing.measure(np.array([1.0, 0.0]))
    assert all(homing.target() is not None for _ in range(3))
    assert homing.target() is None and homing.dropped == 1


def test_an_agent_with_homing_places_the_goal_on_a_tiny_episode(cache_dir):
    """On a tiny episode the agent with `home` places the goal point, and its estimates,
    carried by odometry, stay within 0.15 m of the true goal (median over the steps)."""
    from pixelloop_bench.agents.odometry_frame import to_robot
    from pixelloop_bench.agents.registry import load_agent_spec
    from pixelloop_bench.eval.runner import EpisodeRunner
    from pixelloop_bench.paths import repo_root
    from pixelloop_bench.protocol.schema import load_protocol

    root = repo_root()
    protocol = load_protocol(root / "episodes" / "smoke.json")
    episode = next(e for e in protocol.episodes if e.id == "tiny_ring-g1-s0")
    spec = load_agent_spec(root / "baselines" / "pixelloop.yaml")
    spec = dataclasses.replace(
        spec, loop_source="gt-covisibility", params={**spec.params, "home": True}
    )
    runner = EpisodeRunner(spec, protocol, cache_dir)
    errors = []

    def observe(step, obs, agent):
        if agent.homing._goal is None:
            return
        x, y, yaw = runner.env.pose
        gx, gy = episode.goal_position[0] - x, episode.goal_position[1] - y
        c, s = math.cos(yaw), math.sin(yaw)
        estimate = to_robot(agent.homing._goal, agent.homing._pose)
        errors.append(float(np.hypot(*(estimate - [c * gx + s * gy, -s * gx + c * gy]))))

    try:
        record = runner(episode, observe=observe)
    finally:
        runner.close()
    assert record["agent_stats"]["goal_fixes"] > 0
    assert errors and np.median(errors) < 0.15

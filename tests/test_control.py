from __future__ import annotations

import math

import numpy as np
import pytest

from pixelloop_bench.agents.backtrack import Backtracker
from pixelloop_bench.agents.bev import (
    ObstacleGrid,
    birds_eye,
    free_segments,
    keeps_clear,
    too_near,
)
from pixelloop_bench.agents.care import CARE
from pixelloop_bench.agents.controller import WaypointController
from pixelloop_bench.agents.driving import CostmapDriver
from pixelloop_bench.agents.memory import FloorMemory
from pixelloop_bench.agents.recovery import StuckRecovery
from pixelloop_bench.sim.camera import Intrinsics, camera_pose, project, transform

INTR = Intrinsics.from_hfov(160, 120, 90.0)


def render_depth(points_world: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """A z-buffer of world points (a synthetic depth image)."""
    cam = transform(np.linalg.inv(pose), points_world)
    u, v = project(cam, INTR)
    depth = np.full((120, 160), np.nan)
    ok = np.isfinite(u) & (u >= -0.5) & (u < 159.5) & (v >= -0.5) & (v < 119.5)
    for (uu, vv), z in zip(
        np.stack([u[ok], v[ok]], 1).round().astype(int), cam[ok, 2], strict=True
    ):
        if not z >= depth[vv, uu]:
            depth[vv, uu] = z
    return depth


def scene_points(wall_x: float | None = None) -> np.ndarray:
    xs, ys = np.meshgrid(np.arange(0.0, 6.0, 0.01), np.arange(-3.0, 3.0, 0.01))
    floor = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    if wall_x is None:
        return floor
    ys2, zs = np.meshgrid(np.arange(-3.0, 3.0, 0.01), np.arange(0.0, 2.0, 0.01))
    wall = np.stack([np.full(ys2.size, wall_x), ys2.ravel(), zs.ravel()], axis=1)
    return np.concatenate([floor[floor[:, 0] < wall_x], wall])


def test_birds_eye_splits_floor_and_obstacles():
    pose = camera_pose(0.0, 0.0, 0.0, 0.9)
    bev = birds_eye(render_depth(scene_points(wall_x=2.0), pose), INTR, 0.9)
    assert len(bev.floor) > 100 and len(bev.obstacles) > 100
    assert bev.floor[:, 0].min() > 1.1  # nothing closer than the lower image edge sees
    assert np.abs(bev.obstacles[:, 0] - 2.0).max() < 0.03
    grid = ObstacleGrid(bev.obstacles)
    targets = np.array([[1.5, 0.0], [3.0, 0.0], [1.5, 1.0]])
    assert free_segments(grid, targets, safety=0.15, leave=0.25).tolist() == [True, False, True]


def test_care_pushes_away_and_keeps_rotation_within_45_degrees():
    care = CARE()
    wps = np.array([[0.5, 0.0], [1.0, 0.0]])
    wall = np.stack([np.full(50, 1.2), np.linspace(-1, 1, 50)], axis=1)
    post = np.array([[0.5, 0.2]])
    adjusted = care.adjust(wps, post)
    assert adjusted[0, 1] < 0  # pushed right, away from the post on the left
    assert np.array_equal(care.adjust(wps, np.zeros((0, 2))), wps)
    pushed = care.adjust(np.array([[0.2, 0.0]]), np.array([[0.25, 0.01], [0.22, 0.02]]))
    bearing = math.atan2(pushed[0, 1], pushed[0, 0])
    assert abs(bearing) <= math.radians(45) + 1e-9
    # a wall of many points pushes no harder than one point at the same distance
    one = care.adjust(np.array([[1.0, 0.0]]), np.array([[1.2, 0.0]]))
    many = care.adjust(np.array([[1.0, 0.0]]), wall)
    assert np.linalg.norm(many - [1.0, 0.0]) <= np.linalg.norm(one - [1.0, 0.0]) + 1e-9


def test_care_ignores_obstacles_beyond_its_radius_of_every_waypoint():
    care = CARE()
    rng = np.random.default_rng(3)
    wps = np.column_stack([np.linspace(0.3, 1.5, 6), rng.uniform(-0.3, 0.3, 6)])
    near = wps[rng.integers(0, 6, 40)] + rng.uniform(-0.45, 0.45, (40, 2))
    far = rng.uniform(-6, 6, (4000, 2))
    dist = np.linalg.norm(far[:, None] - wps[None], axis=2).min(axis=1)
    far = far[dist > care.radius + 1e-3]
    pushed = care.adjust(wps, near)
    assert np.abs(pushed - wps).max() > 0.01  # the near points push
    assert care.adjust(wps, np.concatenate([far, near, far])) == pytest.approx(pushed, abs=1e-12)
    assert care.adjust(wps, far) == pytest.approx(wps, abs=1e-12)


def test_stuck_rule_counts_only_attempted_moves():
    rec = StuckRecovery()
    for _ in range(30):
        rec.observe(np.zeros(3), commanded_forward=0.0)  # turning in place on purpose
    assert not rec.stuck()
    for _ in range(15):
        rec.observe(np.array([0.005, 0.0, 0.0]), commanded_forward=0.05)  # pushing a wall
    assert rec.stuck()
    rec.start(np.array([[0.5, 0.3], [0.6, 0.4], [0.5, -2.0]]))  # obstacles on the left
    turns = [rec.action()[1] for _ in range(8)]
    assert not rec.active() and all(t == -0.1 for t in turns)
    assert sum(abs(t) for t in turns) == pytest.approx(math.radians(45), abs=0.06)


def test_memory_carries_points_with_odometry():
    mem = FloorMemory()
    mem.add(np.array([[2.0, 0.0]]), np.array([1.0]), np.zeros((0, 2)))
    mem.move(np.array([0.5, 0.0, 0.0]))  # drove half a metre forward
    mem.move(np.array([0.0, 0.0, math.pi / 2]))  # then turned left by 90 degrees
    floor, cost = mem.floor()
    assert np.allclose(floor, [[0.0, -1.5]], atol=1e-9) and cost.tolist() == [1.0]


def test_controller_heads_for_low_cost_and_searches_without_costs():
    pose = camera_pose(0.0, 0.0, 0.0, 0.9)
    depth = render_depth(scene_points(), pose)
    ctl = WaypointController()
    u = np.mgrid[0:120, 0:160][1]
    costmap = 10.0 - 0.01 * (160 - u)  # lower to the left of the image
    action, debug = ctl.act(costmap, depth, INTR, np.zeros(3))
    assert debug["mode"] == "waypoints" and action[1] > 0  # turns left
    ctl.reset()
    action, debug = ctl.act(np.full((120, 160), np.inf), depth, INTR, np.zeros(3))
    assert debug["mode"] == "search" and action[0] == 0.0 and abs(action[1]) == 0.1


def _drive(bt: Backtracker, fwd: float, turn: float, steps: int) -> None:
    for _ in range(steps):
        bt.move(np.array([fwd, 0.0, turn]))


def test_backtracker_retraces_the_path_to_the_last_localized_point():
    bt = Backtracker()
    bt.reset()
    _drive(bt, 0.05, 0.0, 20)  # 1 m forward, localized at the end
    bt.localized()
    _drive(bt, 0.0, math.pi / 2 / 10, 10)  # turn left 90 degrees
    _drive(bt, 0.05, 0.0, 30)  # 1.5 m to the left, lost all the way
    assert bt.target() is None
    for _ in range(bt.search_steps - 1):
        bt.searched("search")
    assert not bt.active  # a full turn is not over yet
    bt.searched("waypoints")  # anything but searching restarts the count
    for _ in range(bt.search_steps):
        bt.searched("search")
    assert bt.active and bt.retraces == 1
    # follow the targets with a perfect robot: turn to face each, then drive to it
    visited = []
    for _ in range(200):
        target = bt.target()
        if target is None:
            break
        bearing = math.atan2(target[1], target[0])
        bt.move(np.array([0.0, 0.0, bearing]))
        step = min(0.05, float(np.hypot(*target)))
        bt.move(np.array([step, 0.0, 0.0]))
        visited.append(bt._pose[:2].copy())
    assert not bt.active
    end = bt._pose[:2]
    assert np.hypot(end[0] - 1.0, end[1]) <= bt.reach + 1e-9  # back where it was localized
    # the way back is the way it came: along x = 1 (the leg it drove), never cutting across
    assert max(abs(p[0] - 1.0) for p in visited) < 0.06


def test_backtracker_gives_up_without_a_localized_point_and_stops_when_localized():
    bt = Backtracker()
    bt.reset()
    _drive(bt, 0.05, 0.0, 20)
    for _ in range(bt.search_steps):
        bt.searched("search")
    assert not bt.active  # never localized: nowhere to go back to
    bt.localized()
    _drive(bt, 0.05, 0.0, 20)
    for _ in range(bt.search_steps):
        bt.searched("search")
    assert bt.active
    bt.localized()  # relocalized on the way back
    assert not bt.active and bt.target() is None


def test_backtracker_ignores_weak_localizations():
    bt = Backtracker(mark_matches=20)
    bt.reset()
    _drive(bt, 0.05, 0.0, 20)
    bt.localized(25)  # marked at x = 1
    _drive(bt, 0.05, 0.0, 20)  # on to x = 2, lost
    for _ in range(bt.search_steps - 1):
        bt.searched("search")
    bt.localized(8)  # weak: does not restart the count of search steps ...
    bt.searched("search")
    assert bt.active  # ... so the full turn ends here and the retrace starts
    bt.localized(8)  # nor does it stop the retrace, nor mark x = 2
    assert bt.active
    target = bt.target()
    assert target is not None and target[0] < 0  # heading back
    bt.localized(20)
    assert not bt.active


def test_controller_drives_to_a_given_target_without_costs():
    pose = camera_pose(0.0, 0.0, 0.0, 0.9)
    depth = render_depth(scene_points(), pose)
    ctl = WaypointController()
    no_costs = np.full((120, 160), np.inf)
    action, debug = ctl.act(no_costs, depth, INTR, np.zeros(3), target=np.array([1.0, -0.3]))
    assert debug["mode"] == "retrace" and action[1] < 0  # the target is to the right
    assert np.allclose(debug["waypoints"][-1], [1.0, -0.3])


def test_a_target_behind_a_door_edge_is_driven_to_around_the_edge():
    """A panel 2 m ahead hides a target 2.4 m ahead: the straight line runs into the panel, the
    way over free floor passes its edge."""
    xs, ys = np.meshgrid(np.arange(0.0, 6.0, 0.01), np.arange(-3.0, 3.0, 0.01))
    floor = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    py, pz = np.meshgrid(np.arange(-1.0, 0.2, 0.01), np.arange(0.0, 2.0, 0.01))
    panel = np.stack([np.full(py.size, 2.0), py.ravel(), pz.ravel()], axis=1)
    depth = render_depth(np.concatenate([floor, panel]), camera_pose(0.0, 0.0, 0.0, 0.9))
    seen, target = np.zeros((120, 160)), np.array([2.4, 0.0])  # floor seen, costs unused
    waypoints = {}
    for via_floor in (False, True):
        ctl = WaypointController()
        _, debug = ctl.act(seen, depth, INTR, np.zeros(3), target, via_floor=via_floor)
        waypoints[via_floor] = debug["waypoints"][-1]
        grid = ObstacleGrid(debug["obstacles"])
    assert np.allclose(waypoints[False], target)
    assert not free_segments(grid, waypoints[False][None], safety=0.15, leave=0.25)[0]
    assert free_segments(grid, waypoints[True][None], safety=0.15, leave=0.25)[0]
    assert waypoints[True][1] > 0.2 and np.linalg.norm(waypoints[True] - target) < 1.0


def test_memory_keeps_blocked_points_as_obstacles_for_its_horizon():
    mem = FloorMemory(horizon=3)
    mem.block(np.array([[0.3, 0.0]]))  # nothing seen yet
    mem.move(np.array([0.0, 0.0, math.pi / 2]))
    assert np.allclose(mem.obstacles(), [[0.0, -0.3]], atol=1e-9)
    for _ in range(2):
        mem.add(np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)))
    assert len(mem.obstacles()) == 1
    mem.add(np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)))
    assert len(mem.obstacles()) == 0  # gone with the view it was added to


def _world_costs(depth: np.ndarray, pose: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Per pixel, the straight-line distance from the floor point it sees to `goal`."""
    v, u = np.mgrid[0:120, 0:160]
    cam = np.stack([(u - INTR.cx) / INTR.fx * depth, (v - INTR.cy) / INTR.fy * depth, depth], -1)
    world = transform(pose, cam.reshape(-1, 3)).reshape(120, 160, 3)
    cost = np.linalg.norm(world[..., :2] - goal, axis=-1)
    return np.where(np.isfinite(depth), cost, np.inf).astype(np.float32)


def _stuck_then_recovered(mark_blocked: bool) -> tuple[dict, CostmapDriver]:
    """Push towards a goal 4 m ahead without moving until the stuck rule turns the robot;
    then the first driving step after the recovery turn."""
    driver = CostmapDriver(mark_blocked=mark_blocked)
    driver.reset(0.9)
    points, goal, yaw = scene_points(), np.array([4.0, 0.0]), 0.0
    odometry = np.zeros(3)
    for _ in range(60):
        pose = camera_pose(0.0, 0.0, yaw, 0.9)
        depth = render_depth(points, pose)
        action, debug = driver.act(_world_costs(depth, pose, goal), depth, INTR, odometry)
        if debug["mode"] != "recovery" and driver.recovery.triggered:
            return debug, driver
        odometry = np.array([0.0, 0.0, float(action[1])])  # blocked: turns happen, moves not
        yaw += float(action[1])
    raise AssertionError("the stuck rule never fired")


def test_a_blocked_heading_is_not_driven_into_again_after_the_stuck_turn():
    plain, _ = _stuck_then_recovered(mark_blocked=False)
    marked, driver = _stuck_then_recovered(mark_blocked=True)
    bearing = {
        name: math.atan2(d["waypoints"][-1][1], d["waypoints"][-1][0])
        for name, d in (("plain", plain), ("marked", marked))
    }
    # the goal (and the blocked heading) is now about 45 degrees to one side of the robot
    assert plain["mode"] == "waypoints" and abs(bearing["plain"]) > math.radians(25)
    assert marked["mode"] == "waypoints"
    blocked = -math.copysign(math.radians(45), driver.recovery._direction)
    assert abs(bearing["marked"] - blocked) > abs(bearing["plain"] - blocked) + math.radians(30)


def _wall_end() -> np.ndarray:
    """Obstacle points, 5 cm apart as the floor memory keeps them, of a wall on the robot's
    right whose end is just ahead of it: the wall's face runs 0.09 m from the robot's centre,
    its end face 0.1 m ahead."""
    side = np.stack([np.arange(-1.0, 0.1, 0.05), np.full(22, -0.09)], axis=1)
    end = np.stack([np.full(29, 0.1), np.arange(-0.09, -1.5, -0.05)], axis=1)
    return np.concatenate([side, end])


def _closest(obstacles: np.ndarray, target: np.ndarray, upto: float) -> float:
    s = np.linspace(0.0, upto, 200)[:, None] * target / np.linalg.norm(target)
    return float(np.linalg.norm(s[:, None] - obstacles[None], axis=2).min())


def test_the_first_stretch_comes_no_nearer_to_a_wall_end_the_robot_is_pressed_against():
    wall = _wall_end()
    into, along, away = np.array([1.0, -0.35]), np.array([1.0, 0.0]), np.array([0.3, 1.0])
    ok = keeps_clear(wall, np.stack([into, along, away]), leave=0.25, radius=0.1)
    assert _closest(wall, into, 0.25) < 0.06  # round the end: nearer than it stands (0.09)
    assert ok.tolist() == [False, True, True]
    # away from obstacles every path is free; with no radius the rule is off
    assert keeps_clear(wall + [5.0, 0.0], into[None], 0.25, 0.1).all()
    assert keeps_clear(wall, into[None], 0.25, radius=0.0).all()


def test_the_controller_does_not_cut_round_a_wall_end_it_is_pressed_against():
    """The cheapest floor lies beyond the wall's end, to the right: straight at it the path
    grazes the end (the robot would stick there); it heads further out instead."""
    wall = _wall_end()
    xs, ys = np.meshgrid(np.arange(0.3, 2.5, 0.1), np.arange(-2.0, 2.0, 0.1))
    floor = np.stack([xs.ravel(), ys.ravel()], axis=1)
    floor = floor[ObstacleGrid(wall).blocked(floor, 0.15) == 0]
    cost = np.linalg.norm(floor - [0.8, -1.5], axis=1)
    chosen = {}
    for radius in (0.0, 0.1):
        ctl = WaypointController(radius=radius)
        chosen[radius] = ctl.waypoints(floor, cost, ObstacleGrid(wall))[-1]
    # the robot stands 0.09 m from the wall; the rule allows 1 cm less (and samples the path)
    assert _closest(wall, chosen[0.0], 0.25) < 0.065  # the old rule: round the end
    assert _closest(wall, chosen[0.1], 0.25) > 0.075
    assert chosen[0.1][1] > chosen[0.0][1]  # further left, out past the end


def _wall_too_near_on_the_right() -> np.ndarray:
    """Open floor, with no depth on the image's right half (a wall nearer than the sensor's
    minimum range hides it) and speckle holes everywhere."""
    depth = render_depth(scene_points(), camera_pose(0.0, 0.0, 0.0, 0.9))
    depth[:, 80:] = np.nan
    depth[np.random.default_rng(0).random(depth.shape) < 0.1] = np.nan
    return depth


def test_missing_near_floor_depth_is_an_obstacle_too_near_to_see():
    depth = _wall_too_near_on_the_right()
    pts = too_near(depth, INTR, 0.9)
    bearing = np.degrees(np.arctan2(pts[:, 1], pts[:, 0]))
    assert len(pts) == 80 and np.allclose(np.linalg.norm(pts, axis=1), 0.15)
    assert bearing.max() <= 0.0 and bearing.min() > -45.0  # the right half of the view
    assert len(too_near(render_depth(scene_points(), camera_pose(0, 0, 0, 0.9)), INTR, 0.9)) == 0
    plain, blind = birds_eye(depth, INTR, 0.9), birds_eye(depth, INTR, 0.9, blind_near=True)
    assert len(blind.obstacles) == len(plain.obstacles) + 40  # every second column


def test_the_controller_does_not_head_into_what_is_too_near_to_see():
    """The cheapest floor in view lies at the edge of what hides the right half of the view:
    straight at it the path brushes that; seeing it as an obstacle, the path keeps clear."""
    depth = _wall_too_near_on_the_right()
    u = np.mgrid[0:120, 0:160][1]
    costmap = (10.0 - 0.05 * u).astype(np.float32)  # lower to the right
    near = too_near(depth, INTR, 0.9)
    clearance = {}
    for blind in (False, True):
        ctl = WaypointController(blind_near=blind)
        _, debug = ctl.act(costmap, depth, INTR, np.zeros(3))
        assert debug["mode"] == "waypoints"
        clearance[blind] = _closest(near, debug["waypoints"][-1], 0.25)
    assert clearance[False] < 0.05
    assert clearance[True] >= 0.09

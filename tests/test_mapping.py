from __future__ import annotations

import math

import numpy as np
import pytest

from pixelloop_bench.mapping.maprun import load_map_run
from pixelloop_bench.mapping.recorder import run_key
from pixelloop_bench.mapping.route import (
    RouteConfig,
    coverage,
    plan_route,
    revisit_events,
    route_stats,
    select_frames,
)
from pixelloop_bench.sim.camera import SensorSettings, camera_pose
from pixelloop_bench.sim.kinematics import wrap_angle
from pixelloop_bench.sim.renderer import Renderer


@pytest.fixture(scope="module")
def route(tiny_scene):
    return plan_route(tiny_scene, RouteConfig.for_split("smoke"))


def test_route_obeys_the_kinematics_and_never_collides(route, tiny_scene):
    steps = route.steps
    moves = np.linalg.norm(np.diff(steps[:, :2], axis=0), axis=1)
    turns = np.abs([wrap_angle(b - a) for a, b in zip(steps[:-1, 2], steps[1:, 2], strict=True)])
    assert moves.max() <= 0.05 + 1e-9 and turns.max() <= 0.1 + 1e-9
    assert tiny_scene.navgrid.segments_navigable(steps[:-1, :2], steps[1:, :2]).all()
    assert route.collisions == 0
    # smooth: the heading follows the motion (no sideways steps)
    moving = moves > 0.02
    heading = np.arctan2(*np.diff(steps[:, :2], axis=0)[moving][:, ::-1].T)
    dyaw = np.array([wrap_angle(t) for t in np.diff(steps[:, 2])])
    mean_yaw = steps[:-1, 2][moving] + dyaw[moving] / 2
    assert np.abs([wrap_angle(h - y) for h, y in zip(heading, mean_yaw, strict=True)]).max() < 1e-6


def test_route_meets_its_constraints(route, tiny_scene):
    cfg = route.config
    stats = route_stats(route, tiny_scene.navgrid, tiny_scene.floorplan)
    assert cfg.min_length <= stats["length_m"] <= cfg.max_length
    assert stats["subtrajectories"] >= cfg.min_subtrajectories
    assert stats["rooms_visited"] == stats["rooms"] == 4
    assert stats["coverage"] >= cfg.min_coverage
    events = revisit_events(route)
    assert len(events) >= cfg.min_revisits
    assert all(
        e.distance <= cfg.revisit_radius and e.frame - e.earlier >= cfg.revisit_gap for e in events
    )
    heading = [e.heading_change for e in events]
    assert min(heading) < math.radians(45) and max(heading) > math.radians(90)


def test_frames_every_spacing_or_turn(route):
    cfg = route.config
    st = route.steps
    for a, b in zip(route.frames[:-1], route.frames[1:], strict=True):
        driven = np.linalg.norm(np.diff(st[a : b + 1, :2], axis=0), axis=1).sum()
        turned = sum(abs(wrap_angle(st[k + 1, 2] - st[k, 2])) for k in range(a, b))
        assert driven >= cfg.frame_spacing - 1e-9 or turned >= cfg.frame_turn - 1e-9
        assert driven < cfg.frame_spacing + 0.05 + 1e-9  # no more than one step beyond
    assert np.array_equal(select_frames(st, cfg), route.frames)


def test_route_is_deterministic_and_seeded(route, tiny_scene):
    again = plan_route(tiny_scene, RouteConfig.for_split("smoke"))
    assert np.array_equal(again.steps, route.steps)
    other = plan_route(tiny_scene, RouteConfig.for_split("smoke", seed=3))
    assert len(other.steps) != len(route.steps) or not np.array_equal(other.steps, route.steps)


def test_coverage_is_geodesic(tiny_scene, route):
    """A route confined to one room does not cover the room behind the wall."""
    first_room = route.steps[route.subtrajectory == 0]
    part = type(route)(first_room, np.zeros(len(first_room), int), np.arange(1), route.config)
    assert coverage(part, tiny_scene.navgrid, 2.0) < coverage(route, tiny_scene.navgrid, 2.0)


def test_map_run_frames_match_a_fresh_render(tiny_scene, cache_dir):
    run = load_map_run(tiny_scene, SensorSettings(), cache_dir=cache_dir)
    assert len(run) == len(run.poses) == len(run.states) > 20
    assert run.arclength[0] == 0 and np.all(np.diff(run.arclength) >= 0)
    i = len(run) // 2
    frame = run.frame(i)
    x, y, yaw = run.states[i]
    pose = camera_pose(x, y, yaw, tiny_scene.navgrid.ground_z + 0.9)
    assert np.allclose(frame.pose, pose, atol=1e-5)
    with Renderer(tiny_scene.render_bodies(), run.intrinsics) as r:
        fresh = r.render(pose)
    # the stored pose is rounded to 1e-6: a few edge pixels may flip, nothing more
    assert (frame.rgb != fresh.rgb).any(axis=2).mean() < 0.01
    assert (frame.instance != fresh.instance).mean() < 0.01
    same = frame.instance == fresh.instance
    assert np.nanmedian(np.abs(frame.depth - fresh.depth)[same]) <= 0.0006  # millimetre PNGs
    with pytest.raises(IndexError, match="out of range"):
        run.rgb(len(run))


def test_run_keys_follow_scene_route_and_sensor(tiny_scene):
    base = run_key(tiny_scene, RouteConfig.for_split("smoke"), SensorSettings())
    assert base.startswith(tiny_scene.key)
    assert base != run_key(tiny_scene, RouteConfig.for_split("smoke"), SensorSettings(320, 240))
    assert base != run_key(tiny_scene, RouteConfig.for_split("smoke", seed=1), SensorSettings())


def test_map_runs_built_in_parallel_equal_those_built_in_turn(tmp_path, cache_dir, capsys):
    """`map-run --workers 2` (as `eval` calls it) writes the same frames as building the runs
    one after another in this process, and prints them in scene order."""
    import argparse
    import filecmp

    from pixelloop_bench.commands.world import cmd_map_run
    from pixelloop_bench.scenes.scene import load_scene

    names = ["tiny_ring", "tiny_corridor"]
    in_turn = [
        load_map_run(load_scene(n, cache_dir), SensorSettings(), cache_dir=cache_dir) for n in names
    ]
    args = argparse.Namespace(scene=names, width=160, height=120, workers=2, cache_dir=tmp_path)
    assert cmd_map_run(args) == 0
    printed = [
        line.split(":")[0] for line in capsys.readouterr().out.splitlines() if line[:1] != " "
    ]
    assert printed == names
    for name, run in zip(names, in_turn, strict=True):
        parallel = load_map_run(load_scene(name, tmp_path), SensorSettings(), cache_dir=tmp_path)
        assert parallel.root != run.root and parallel.root.name == run.root.name
        files = sorted(p.relative_to(run.root) for p in run.root.rglob("*") if p.is_file())
        assert files and files == sorted(
            p.relative_to(parallel.root) for p in parallel.root.rglob("*") if p.is_file()
        )
        _, mismatch, errors = filecmp.cmpfiles(run.root, parallel.root, files, shallow=False)
        assert mismatch == [] and errors == []

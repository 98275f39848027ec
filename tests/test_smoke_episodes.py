"""Smoke episodes on the tiny CI scenes that must show real behaviour: on a shortcut whose
route makes a long detour, loops shorten the way; GT perception, per-worker independence and
route reversal as the agents run them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pixelloop_bench.agents.registry import load_agent_spec
from pixelloop_bench.eval.runner import EpisodeRunner
from pixelloop_bench.paths import repo_root
from pixelloop_bench.protocol.schema import Episode, load_protocol

ROOT = repo_root()


@pytest.fixture(scope="module")
def smoke():
    return load_protocol(ROOT / "episodes" / "smoke.json")


def _run(
    smoke,
    cache_dir,
    episode: str | Episode,
    loops: str,
    baseline: str = "pixelloop.yaml",
    **options,
) -> dict:
    """The record of one episode (a smoke protocol id, or an episode built here)."""
    if isinstance(episode, str):
        episode = next(e for e in smoke.episodes if e.id == episode)
    spec = load_agent_spec(ROOT / "baselines" / baseline).with_options(loop_source=loops, **options)
    runner = EpisodeRunner(spec, smoke, cache_dir)
    try:
        return runner(episode)
    finally:
        runner.close()


def _start_cost(smoke, cache_dir, episode, loops: str) -> float:
    """Lowest cost the map gives to what the start frame sees."""
    from pixelloop_bench.agents.navmap import NavMap
    from pixelloop_bench.mapping.maprun import load_map_run
    from pixelloop_bench.scenes.scene import load_scene

    run = load_map_run(load_scene(episode.scene, cache_dir), smoke.sensor, cache_dir=cache_dir)
    navmap = NavMap(run, loops, "classical", "noisy", cache_dir)
    return float(np.min(navmap.goal_plan(episode, smoke.sensor).costmap(episode.start_frame)))


def _shortcut_episode(smoke, cache_dir) -> Episode:
    """tiny_corridor from map frame 75 to the goal seen in map frame 6: 4.9 m apart, and every
    map frame within 1 m of the start at least 3x as far along the route. (The smoke
    protocol's shortcut episodes are none: the route passes each start again nearer the goal,
    tiny_corridor-g1-s0's at frame 84, and an agent localizes on any frame it sees.)"""
    from pixelloop_bench.mapping.maprun import load_map_run
    from pixelloop_bench.protocol.generate import ProtocolConfig, goal_pixel
    from pixelloop_bench.scenes.scene import load_scene

    scene = load_scene("tiny_corridor", cache_dir)
    run = load_map_run(scene, smoke.sensor, cache_dir=cache_dir)
    start, goal = 75, 6
    u, v, point = goal_pixel(scene, run, goal, ProtocolConfig(name="smoke").goal_depth)
    x, y, yaw = (float(c) for c in run.states[start])
    d0 = scene.oracle.geodesic_distance((x, y), point)
    near = np.flatnonzero(np.hypot(*(run.states[:, :2] - [x, y]).T) < 1.0)
    assert min(run.route_distance(k, goal) for k in near) > 3 * d0
    base = next(e for e in smoke.episodes if e.scene == "tiny_corridor")
    return dataclasses.replace(
        base,
        id="tiny_corridor-f75-f6",
        start_frame=start,
        start_pose=(x, y, yaw),
        goal_frame=goal,
        goal_pixel=(u, v),
        goal_position=tuple(float(c) for c in point),
        d0=round(d0, 4),
        detour_ratio=round(run.route_distance(start, goal) / d0, 4),
    )


def test_loops_shorten_a_shortcut_episode(smoke, cache_dir):
    """Without loops the map leads the long way round; with the oracle's loops it knows the
    shortcut, and the agent reaches the goal in fewer steps (95 against 204 when written).
    Route reversal is off in both runs: what this compares is the loops."""
    episode = _shortcut_episode(smoke, cache_dir)
    with_cost = _start_cost(smoke, cache_dir, episode, "gt-covisibility")
    without_cost = _start_cost(smoke, cache_dir, episode, "none")
    assert with_cost < 0.5 * without_cost
    assert with_cost < 3 * episode.d0
    params = {
        **load_agent_spec(ROOT / "baselines" / "pixelloop.yaml").params,
        "reverse": False,
        "watch": False,
    }
    with_loops = _run(smoke, cache_dir, episode, "gt-covisibility", params=params)
    without = _run(smoke, cache_dir, episode, "none", params=params)
    assert with_loops["error"] is None and without["error"] is None
    assert with_loops["success"]
    assert with_loops["steps"] < 0.75 * without["steps"]
    assert with_loops["agent_stats"]["localized"] > 0.6 * with_loops["agent_stats"]["perceived"]


def test_image_graph_takes_the_loop_shortcut(smoke, cache_dir):
    """The GNM-style image graph on the same shortcut episode: with the oracle's loops its
    plan hops across the loop and the robot arrives in fewer steps, over a shorter path, than
    along the map run without loops (the whole route back to the goal frame)."""
    episode = "tiny_corridor-g1-s0"
    with_loops = _run(smoke, cache_dir, episode, "gt-covisibility", "image-graph.yaml")
    without = _run(smoke, cache_dir, episode, "none", "image-graph.yaml")
    assert with_loops["error"] is None and without["error"] is None
    assert with_loops["success"] and without["success"]
    assert with_loops["steps"] < 0.75 * without["steps"]
    assert with_loops["p"] < 0.75 * without["p"]
    stats = with_loops["agent_stats"]
    assert stats["localized"] > 0.8 * stats["perceived"]
    # without planning (public-GNM style) the walk goes greedily by frames apart in time: the
    # start is 6 frames into the run, the goal 72, and the shortcut is not found
    greedy = _run(smoke, cache_dir, episode, "gt-covisibility", "gnm.yaml")
    assert greedy["error"] is None and greedy["success"]
    assert greedy["steps"] > 1.5 * with_loops["steps"]


def test_object_graph_takes_the_loop_shortcut(smoke, cache_dir):
    """The ObjectReact-style object graph on the shortcut episode of the PixelLoop test: the
    oracle's loops join the objects of the loop frames, the map's costs at the start drop,
    and the robot arrives in fewer steps (109 against 320 when written)."""
    from pixelloop_bench.agents.navmap import NavMap
    from pixelloop_bench.agents.object_graph_agent import ObjectGraphAgent
    from pixelloop_bench.mapping.maprun import load_map_run
    from pixelloop_bench.scenes.scene import load_scene
    from pixelloop_bench.topo.object_graph import ObjectPlan

    episode = _shortcut_episode(smoke, cache_dir)
    run = load_map_run(load_scene(episode.scene, cache_dir), smoke.sensor, cache_dir=cache_dir)
    start_cost, joined = {}, {}
    for loops in ("gt-covisibility", "none"):
        navmap = NavMap(run, loops, "classical", "noisy", cache_dir)
        agent = ObjectGraphAgent()
        agent.navmap = navmap
        graph = agent.object_graph()
        goal = navmap.goal(episode, smoke.sensor)
        plan = ObjectPlan(graph, goal)
        start_cost[loops] = float(plan.costmap(episode.start_frame).min())
        joined[loops] = graph.same_object_edges
    assert joined["gt-covisibility"] > joined["none"] > 0
    assert start_cost["gt-covisibility"] < 0.5 * start_cost["none"]
    params = {**load_agent_spec(ROOT / "baselines" / "objectreact.yaml").params, "reverse": False}
    with_loops = _run(
        smoke, cache_dir, episode, "gt-covisibility", "objectreact.yaml", params=params
    )
    without = _run(smoke, cache_dir, episode, "none", "objectreact.yaml", params=params)
    assert with_loops["error"] is None and without["error"] is None
    assert with_loops["success"]
    assert with_loops["steps"] < 0.75 * without["steps"]


@pytest.mark.parametrize("baseline", ["pixelloop.yaml", "image-graph.yaml"])
def test_gt_perception_gets_the_live_pose_and_rendered_depth(smoke, cache_dir, baseline):
    """The upper-bound backend (gt matcher, gt depth) matches the live image with its true
    pose and rendered depth, so either agent stays localized and reaches the shortcut goal."""
    episode = "tiny_corridor-g1-s0"
    rec = _run(smoke, cache_dir, episode, "gt-covisibility", baseline, matcher="gt", depth="gt")
    assert rec["error"] is None and rec["matcher"] == "gt"
    assert rec["success"]
    assert rec["agent_stats"]["localized"] > 0.75 * rec["agent_stats"]["perceived"]


def test_an_episode_does_not_depend_on_what_its_worker_ran_before(smoke, cache_dir):
    """The guarantee behind `--workers N` giving identical results."""
    spec = load_agent_spec(ROOT / "baselines" / "pixelloop.yaml").with_options(
        loop_source="gt-covisibility"
    )
    runner = EpisodeRunner(spec, smoke, cache_dir)
    by_id = {e.id: e for e in smoke.episodes}
    try:
        first = runner(by_id["tiny_ring-g1-s1"])
        runner(by_id["tiny_ring-g0-s0"])
        again = runner(by_id["tiny_ring-g1-s1"])
    finally:
        runner.close()
    assert first["steps"] == again["steps"]
    assert first["trajectory"] == again["trajectory"]


def test_driving_back_reaches_a_goal_behind_sooner(smoke, cache_dir):
    """tiny_ring-g0-s0 starts facing away from a goal 16 frames back along the route. Without
    loops, the agent that drives back along the route by visual odometry of the map run comes
    within 1 m of the goal sooner than the agent that drives to the cheapest floor in view
    (39 steps against 69), and both arrive.

    Whole episodes are not compared: after the drive back the robot stands near the goal with
    it out of view, and which way its search turns decides the rest (reversing / not, steps:
    700 keypoints 155 / 103, 800: 109 / 203, 1000: 724 / 190)."""
    episode = next(e for e in smoke.episodes if e.id == "tiny_ring-g0-s0")
    assert episode.goal_frame < episode.start_frame
    base = load_agent_spec(ROOT / "baselines" / "pixelloop.yaml").params
    plain = _run(
        smoke, cache_dir, episode.id, "none", params={**base, "reverse": False, "watch": False}
    )
    back = _run(smoke, cache_dir, episode.id, "none", params={**base, "reverse": True})
    assert plain["error"] is None and back["error"] is None
    assert plain["agent_stats"]["reversals"] == 0 and back["agent_stats"]["reversals"] == 1
    assert back["success"] and plain["success"]
    goal = np.array(episode.goal_position[:2])

    def first_near(rec: dict) -> int:
        gap = np.linalg.norm(np.array(rec["trajectory"])[:, :2] - goal, axis=1)
        return int(np.argmax(gap < 1.0)) if (gap < 1.0).any() else len(gap)

    assert first_near(back) + 15 < first_near(plain)
    # `follow`: the path back is re-measured from a localization on the way, and still leads
    follow = _run(
        smoke, cache_dir, episode.id, "none", params={**base, "reverse": {"follow": True}}
    )
    assert follow["agent_stats"]["anchors"] >= 1 and back["agent_stats"]["anchors"] == 0
    assert follow["success"]

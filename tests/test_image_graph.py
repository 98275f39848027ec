"""The image-level map of the GNM-style agent (hops over consecutive frames and loop pairs)
against networkx, and the frame conversions its waypoints go through."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from pixelloop_bench.agents.image_graph_agent import camera_to_robot
from pixelloop_bench.agents.odometry_frame import from_robot, to_robot
from pixelloop_bench.topo.image_graph import greedy_to, image_graph, plan_to


def _reference(n: int, loops: list[tuple[int, int]]) -> nx.Graph:
    g = nx.path_graph(n)
    g.add_edges_from(loops)
    return g


@pytest.mark.parametrize("loops", [[], [(2, 17)], [(0, 19), (5, 12), (12, 5), (8, 14)]])
def test_hops_and_paths_are_shortest_paths_of_the_frame_graph(loops):
    n, goal = 20, 15
    plan = plan_to(image_graph(n, loops), goal)
    ref = nx.single_source_shortest_path_length(_reference(n, loops), goal)
    assert plan.hops.tolist() == [float(ref[i]) for i in range(n)]
    edges = set(_reference(n, loops).edges)
    for start in range(n):
        path = plan.path(start)
        assert path[0] == start and path[-1] == goal
        assert len(path) - 1 == ref[start]
        hops = zip(path, path[1:], strict=False)
        assert all((a, b) in edges or (b, a) in edges for a, b in hops)


def test_a_loop_pair_is_a_shortcut_and_the_path_can_be_cut_short():
    plain = plan_to(image_graph(30, []), 29)
    looped = plan_to(image_graph(30, [(1, 28)]), 29)
    assert plain.hops[0] == 29 and looped.hops[0] == 3
    assert looped.path(0) == [0, 1, 28, 29]
    assert looped.path(0, max_len=2) == [0, 1]
    assert looped.path(29) == [29]


def test_without_planning_a_loop_is_taken_only_where_it_lands_nearer_in_time():
    """Route 0..29, loop (10, 27). Goal 5 from 28: down the run to 27, across to 10, on to 5
    (the plan agrees). Goal 29 from 12: the loop needs two steps away from the goal first, so
    the greedy walk drives up the run all the way (17 hops; the plan: 2 + 1 + 2 = 5)."""
    graph = image_graph(30, [(10, 27)])
    down = greedy_to(graph, 5)
    assert down.path(28) == [28, 27, 10, 9, 8, 7, 6, 5]
    assert down.hops[28] == 23.0  # frames apart in the map run, not hops
    assert plan_to(graph, 5).path(28) == down.path(28)
    up = greedy_to(graph, 29)
    assert up.path(12) == list(range(12, 30))
    assert len(plan_to(graph, 29).path(12)) - 1 == 5
    for start in range(30):  # every walk ends at the goal, each step nearer in time
        walk = up.path(start)
        steps = zip(walk, walk[1:], strict=False)
        assert walk[-1] == 29 and all(abs(b - 29) < abs(a - 29) for a, b in steps)
    with pytest.raises(ValueError, match="outside the map run"):
        greedy_to(graph, 30)


def test_unreachable_goal_and_bad_loops():
    plan = plan_to(image_graph(1, []), 0)
    assert plan.hops.tolist() == [0.0] and plan.path(0) == [0]
    with pytest.raises(ValueError, match="outside the map run"):
        image_graph(10, [(3, 10)])
    with pytest.raises(ValueError, match="at least one frame"):
        image_graph(0, [])


def test_robot_frame_conversions_invert_each_other():
    pose = np.array([1.5, -0.7, math.radians(130)])
    for point in ([0.8, 0.3], [-2.0, 1.1], [0.0, 0.0]):
        odo = from_robot(np.array(point), pose)
        assert to_robot(odo, pose) == pytest.approx(point)
    # a point 2 m ahead of the camera and 0.5 m to its right is 2 m forward, 0.5 m right
    assert camera_to_robot(np.array([0.5, 0.1, 2.0])) == pytest.approx([2.0, -0.5])


def test_waypoint_is_the_sub_goal_camera_seen_from_the_live_camera(tiny_scene, cache_dir):
    """Live view = map frame 10, localized at frame 9: the waypoint two hops ahead is frame
    11's camera, from matches, sensor depth and the map run's odometry only; compared with the
    map run's ground-truth poses."""
    from dataclasses import replace

    from pixelloop_bench.agents.base import AgentContext
    from pixelloop_bench.agents.image_graph_agent import ImageGraphAgent
    from pixelloop_bench.agents.localization import Candidate
    from pixelloop_bench.agents.navmap import NavMap
    from pixelloop_bench.mapping.maprun import load_map_run
    from pixelloop_bench.paths import repo_root
    from pixelloop_bench.protocol.schema import load_protocol

    smoke = load_protocol(repo_root() / "episodes" / "smoke.json")
    run = load_map_run(tiny_scene, smoke.sensor, cache_dir=cache_dir)
    episode = next(e for e in smoke.episodes if e.scene == tiny_scene.name)
    episode = replace(episode, goal_frame=20, goal_pixel=(80, 60))
    navmap = NavMap(run, "none", "classical", "noisy", cache_dir)
    agent = ImageGraphAgent(lookahead=2)
    agent.reset(
        episode, AgentContext(run, smoke.sensor, smoke.sensor.intrinsics, None, {"navmap": navmap})
    )
    live, node = navmap.view(10), navmap.view(9)
    features = agent.matcher.features(live)
    matches = agent.matcher.match_features(features, agent.matcher.features(node), live, node)
    assert len(matches) >= 8
    point, subgoal = agent.waypoint(live, features, Candidate(9, matches))
    assert subgoal == 11
    truth = to_robot(run.states[11][:2], run.states[10])
    assert math.hypot(*truth) > 0.1  # the frames are apart
    assert np.linalg.norm(point - truth) < 0.05

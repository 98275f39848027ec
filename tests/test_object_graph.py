"""The object-level map of the ObjectReact-style agent: regions, their edges within and across
frames, path lengths (against networkx) and the painted costmaps."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from scipy.sparse import csr_matrix

from pixelloop_bench.perception.segmentation import RegionSegmenter, relabel, split_large
from pixelloop_bench.sim.camera import Intrinsics
from pixelloop_bench.topo.graph import TopoGraph
from pixelloop_bench.topo.object_graph import (
    ObjectPlan,
    build_object_graph,
    intra_edges,
    paint_regions,
    same_object_pairs,
)
from pixelloop_bench.topo.plan import Goal

INTR = Intrinsics(width=8, height=6, fx=4.0, fy=4.0, cx=4.0, cy=3.0)


def test_regions_follow_colour_and_depth_edges_and_need_depth():
    """Left half red at 2 m, right half red at 4 m (a depth edge only), bottom rows green at
    2 m, one column without depth: no region crosses an edge, the column has none."""
    h, w = 60, 80
    rgb = np.zeros((h, w, 3), np.uint8)
    rgb[:, :, 0] = 200
    rgb[40:, :40] = (0, 200, 0)
    depth = np.full((h, w), 2.0, np.float32)
    depth[:, 40:] = 4.0
    depth[:, 10] = np.nan
    labels = RegionSegmenter(max_share=1.0, min_size=40).segment(rgb, depth)
    assert (labels[:, 10] == -1).all() and (labels[:, 11:] >= 0).all()
    red_near, red_far, green = labels[:40, 11:40], labels[:, 40:], labels[40:, 11:40]
    for a, b in ((red_near, red_far), (red_near, green), (red_far, green)):
        assert not set(np.unique(a)) & set(np.unique(b))
    assert len(np.unique(labels[labels >= 0])) == labels.max() + 1  # consecutive labels


def test_large_regions_are_cut_by_a_grid():
    labels = np.zeros((40, 40), np.int64)
    labels[:, 30:] = 1
    cut = relabel(split_large(labels, 0.25))  # cells of 20 x 20 px; at most 400 px stay whole
    assert cut.max() + 1 == 5  # region 0 (1200 px) in its 4 cells, region 1 (400 px) whole
    assert len(np.unique(cut[:, 30:])) == 1
    parts = [np.unique(cut[r : r + 20, c : min(c + 20, 30)]) for r in (0, 20) for c in (0, 20)]
    assert all(len(p) == 1 for p in parts) and len(np.unique(np.concatenate(parts))) == 4
    with pytest.raises(ValueError, match="max_share"):
        RegionSegmenter(max_share=0.0)


def test_relabel_numbers_regions_in_raster_order_and_keeps_minus_one():
    labels = np.array([[7, 7, -1], [3, 9, 3]])
    assert relabel(labels).tolist() == [[0, 0, -1], [1, 2, 1]]


def test_regions_are_joined_along_a_delaunay_triangulation():
    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    assert len(intra_edges(square)) == 5  # four sides and one diagonal
    assert intra_edges(square[:2]).tolist() == [[0, 1]]
    line = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])  # collinear: every pair
    assert intra_edges(line).tolist() == [[0, 1], [0, 2], [1, 2]]
    assert len(intra_edges(square[:1])) == 0


def test_same_object_pairs_are_mutual_best_partners_with_enough_shared_points():
    """Regions 0, 1 in frame 0; 2, 3 in frame 1; 4 in frame 2. Region 0 shares 5 pixel-map
    nodes with 2 and 3 with 3; region 1 shares 4 with 3; region 4 shares 2 with 0."""
    region_frame = np.array([0, 0, 1, 1, 2])
    obs_region, obs_node = [], []
    node = 0
    for a, b, n in ((0, 2, 5), (0, 3, 3), (1, 3, 4), (4, 0, 2)):
        for _ in range(n):
            obs_region += [a, b]
            obs_node += [node, node]
            node += 1
    pairs = same_object_pairs(np.array(obs_region), np.array(obs_node), region_frame, 3)
    # (0, 3) has 3 shared but 3's best in frame 0 is 1 (4 shared); (0, 4) has too few
    assert pairs.tolist() == [[0, 2], [1, 3]]
    pairs = same_object_pairs(np.array(obs_region), np.array(obs_node), region_frame, 1)
    assert pairs.tolist() == [[0, 2], [0, 4], [1, 3]]


def test_a_node_seen_in_three_frames_counts_from_its_earliest_region():
    """Regions 0, 1, 2 in frames 0, 1, 2; three pixel-map nodes seen in all three: pairs
    (0, 1) and (0, 2) share 3 nodes, (1, 2) is not counted (the star of `same_object_pairs`)."""
    obs_region = np.array([0, 1, 2] * 3)
    obs_node = np.repeat([0, 1, 2], 3)
    pairs = same_object_pairs(obs_region, obs_node, np.array([0, 1, 2]), 3)
    assert pairs.tolist() == [[0, 1], [0, 2]]


class _GivenLabels:
    """A segmenter returning fixed labels per frame (looked up by the frame's depth)."""

    def __init__(self, labels):
        self.labels = labels

    def segment(self, rgb, depth):
        return self.labels[int(rgb[0, 0, 0])]


def _two_frame_map():
    """Two 8 x 6 frames, each in three vertical bands (regions 0, 1, 2) at depths 1, 2, 3 m;
    pixel-map nodes join band 2 of frame 0 to band 0 of frame 1 (4 points)."""
    labels = np.zeros((6, 8), np.int32)
    labels[:, 3:6] = 1
    labels[:, 6:] = 2
    depth = np.stack([np.choose(labels, [1.0, 2.0, 3.0]).astype(np.float32)] * 2)
    obs = [(0, 6, 1), (0, 7, 2), (0, 6, 3), (0, 7, 4), (1, 0, 1), (1, 1, 2), (1, 0, 3), (1, 1, 4)]
    obs_frame = np.array([o[0] for o in obs], np.int32)
    obs_pixel = np.array([o[1:] for o in obs], np.int32)
    obs_node = np.array([0, 1, 2, 3, 0, 1, 2, 3], np.int32)
    topo = TopoGraph(
        obs_frame=obs_frame,
        obs_pixel=obs_pixel,
        obs_point=np.zeros((8, 3), np.float32),
        obs_node=obs_node,
        frame_start=np.array([0, 4, 8]),
        adjacency=csr_matrix((4, 4)),
        depth=depth,
        intrinsics=INTR,
    )
    rgb = [np.full((6, 8, 3), f, np.uint8) for f in range(2)]
    return topo, rgb, _GivenLabels([labels, labels])


def test_path_lengths_are_shortest_paths_of_the_region_graph():
    topo, rgb, segmenter = _two_frame_map()
    graph = build_object_graph(topo, lambda f: rgb[f], segmenter, min_shared=3)
    assert graph.num_nodes == 6 and graph.same_object_edges == 1
    ref = nx.Graph()
    for f in range(2):
        base = 3 * f
        c = graph.centroid[base : base + 3].astype(np.float64)
        for a, b in ((0, 1), (1, 2), (0, 2)):  # three collinear centroids: every pair
            ref.add_edge(base + a, base + b, weight=float(np.linalg.norm(c[a] - c[b])))
    ref.add_edge(2, 3, weight=0.0)  # the same object in both frames
    goal = Goal(frame=1, pixel=(7, 2))  # band 2 of frame 1: node 5
    plan = ObjectPlan(graph, goal)
    want = nx.single_source_dijkstra_path_length(ref, 5)
    assert plan.node_dist == pytest.approx([want[i] for i in range(6)], abs=1e-6)
    costmap = plan.costmap(0)
    assert costmap[0, 0] == pytest.approx(want[0], abs=1e-6)
    assert costmap[:, 6:] == pytest.approx(np.full((6, 2), want[2]), abs=1e-6)
    assert plan.costmap(1)[:, 6:].max() == 0.0
    with pytest.raises(ValueError, match="min_shared"):
        build_object_graph(topo, lambda f: rgb[f], segmenter, min_shared=0)


def test_without_shared_points_the_frames_are_apart():
    topo, rgb, segmenter = _two_frame_map()
    graph = build_object_graph(topo, lambda f: rgb[f], segmenter, min_shared=5)
    plan = ObjectPlan(graph, Goal(frame=1, pixel=(0, 0)))
    assert graph.same_object_edges == 0
    assert np.isinf(plan.costmap(0)).all() and np.isfinite(plan.costmap(1)).all()


def test_live_regions_are_painted_with_the_median_of_their_matches():
    labels = np.array([[0, 0, 1, 1], [0, 0, 1, -1], [2, 2, 2, 2]])
    pixels = np.array([[0, 0], [1, 0], [0, 1], [2, 0], [3, 1], [1, 2]])
    values = np.array([1.0, 5.0, 2.0, 4.0, 9.0, np.inf])  # (3, 1) has no region
    out = paint_regions(labels, pixels, values)
    assert out[0, 0] == out[1, 1] == 2.0  # median of 1, 5, 2
    assert out[0, 3] == out[1, 2] == 4.0
    assert np.isinf(out[2]).all() and np.isinf(out[1, 3])  # inf match only; no region
    assert np.isinf(paint_regions(labels, pixels[:0], values[:0])).all()


def test_eval_scores_the_object_map_of_an_object_graph_agent():
    from pixelloop_bench.agents.registry import load_agent_spec
    from pixelloop_bench.eval.pipeline import object_map_settings
    from pixelloop_bench.paths import repo_root

    base = repo_root() / "baselines"
    pixel = load_agent_spec(base / "pixelloop.yaml")
    objects = load_agent_spec(base / "objectreact.yaml")
    assert object_map_settings([pixel]) is None
    settings = object_map_settings([pixel, objects])
    assert settings == {"segmenter": objects.params["segmenter"], "min_shared": 3}

"""The pixel-level topological map: contraction, EMST, planning, exact costmap fill, storage,
loops."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import minimum_spanning_tree
from scipy.spatial.distance import cdist

from pixelloop_bench.mapping.maprun import load_map_run
from pixelloop_bench.perception.gt_matcher import GTMatcher
from pixelloop_bench.sim.camera import Intrinsics, SensorSettings
from pixelloop_bench.topo.costmap import brute_force, fill_costmaps
from pixelloop_bench.topo.emst import emst
from pixelloop_bench.topo.graph import assemble_graph, build_graph
from pixelloop_bench.topo.plan import Goal, Planner, dijkstra_from, query_costmap
from pixelloop_bench.topo.store import ensure_graph, load_graph, map_key, save_graph

UNIT = Intrinsics(3, 2, 1.0, 1.0, 0.0, 0.0)  # point of pixel (u, v) at depth z: (u z, v z, z)


def _gt_depth(depth, frame_id):
    return np.array(depth, np.float32)


_gt_depth.name = "gt"


def _key(f, u, v, intr=UNIT):
    return f * intr.height * intr.width + v * intr.width + u


def test_contraction_on_a_hand_built_case():
    depth = np.ones((3, 2, 3), np.float32)
    depth[1] = 2.0
    # A: f0(0,0) = f1(2,0) = f2(1,1);  B: f0(2,1) = f1(0,1);  C: f0(1,0) = f2(0,0)
    pairs = [
        ((0, 0, 0), (1, 2, 0)),
        ((1, 2, 0), (2, 1, 1)),
        ((0, 2, 1), (1, 0, 1)),
        ((0, 1, 0), (2, 0, 0)),
    ]
    ka = np.array([_key(*a) for a, _ in pairs])
    kb = np.array([_key(*b) for _, b in pairs])
    g = assemble_graph(ka, kb, depth, UNIT)
    assert g.num_observations == 8 - 1  # f1(2,0) is matched twice: one observation
    assert g.num_nodes == 3
    node = {
        tuple(map(int, (f, *p))): n
        for f, p, n in zip(g.obs_frame, g.obs_pixel, g.obs_node, strict=True)
    }
    a, b, c = node[(0, 0, 0)], node[(0, 2, 1)], node[(0, 1, 0)]
    assert node[(1, 2, 0)] == node[(2, 1, 1)] == a and node[(1, 0, 1)] == b
    assert node[(2, 0, 0)] == c
    adj = g.adjacency.toarray()
    assert np.allclose(adj, adj.T)
    # Frame 0 tree: A-C 1, C-B sqrt 2 (not A-B); frame 1: A-B sqrt 20; frame 2: C-A sqrt 2.
    assert adj[a, c] == pytest.approx(1.0)  # the shorter of the parallel edges
    assert adj[c, b] == pytest.approx(math.sqrt(2))
    assert adj[a, b] == pytest.approx(math.sqrt(20))
    dist = dijkstra_from(g.adjacency, a)
    assert dist[c] == pytest.approx(1.0) and dist[b] == pytest.approx(1 + math.sqrt(2))
    assert g.find_observation(1, 2, 0) is not None and g.find_observation(1, 1, 0) is None


def _mst_weight(points):
    u = np.unique(points, axis=0)
    return minimum_spanning_tree(cdist(u, u)).sum()


@pytest.mark.parametrize("n", [1, 2, 4, 5, 9, 60, 400])
def test_emst_equals_mst_of_complete_graph(n):
    rng = np.random.default_rng(n)
    pts = rng.random((n, 3))
    if n >= 5:
        pts[-3:] = pts[:3]  # duplicates
        pts[-4] = pts[0]
    i, j, w = emst(pts)
    assert len(i) == n - 1
    assert w.sum() == pytest.approx(_mst_weight(pts), rel=1e-12, abs=1e-12)
    assert np.allclose(w, np.linalg.norm(pts[i] - pts[j], axis=1))
    if n > 1:  # spanning: one connected component
        from scipy.sparse.csgraph import connected_components

        m = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
        assert connected_components(m, directed=False)[0] == 1


def test_emst_on_coplanar_and_collinear_points():
    rng = np.random.default_rng(0)
    plane = np.column_stack([rng.random((80, 2)), np.full(80, 2.0)])
    line = np.column_stack([rng.random(30), np.zeros(30), np.zeros(30)])
    for pts in (plane, line):
        assert emst(pts)[2].sum() == pytest.approx(_mst_weight(pts), rel=1e-12)


def test_dijkstra_equals_networkx():
    rng = np.random.default_rng(1)
    n = 300
    a, b = rng.integers(0, n, 900), rng.integers(0, n, 900)
    w = rng.random(900) + 0.01
    keep = a != b
    graph = nx.Graph()
    graph.add_nodes_from(range(n))
    for x, y, z in zip(a[keep], b[keep], w[keep], strict=True):
        if not graph.has_edge(x, y) or graph[x][y]["weight"] > z:
            graph.add_edge(int(x), int(y), weight=float(z))
    from pixelloop_bench.topo.graph import node_adjacency

    adj = node_adjacency(a, b, w, n)
    ours = dijkstra_from(adj, 0)
    ref = nx.single_source_dijkstra_path_length(graph, 0)
    for v in range(n):
        assert ours[v] == pytest.approx(ref.get(v, math.inf))
    assert np.isinf(ours).any() or len(ref) == n


def _synthetic_depth(rng, frames, h, w):
    v, u = np.mgrid[0:h, 0:w]
    depth = np.empty((frames, h, w), np.float32)
    for f in range(frames):
        depth[f] = 1.5 + 0.03 * u + 0.02 * v + 0.2 * np.sin(u / 5.0 + f)
        depth[f][(u > w // 2) & (v < h // 3)] += 2.0  # a depth edge
        depth[f][rng.random((h, w)) < 0.05] = np.nan  # holes
    return depth


def _sites(rng, depth, intr, m, goal_frame_scale=1.0):
    """Random observations with graph-like distances: a cone from a far source, stretched per
    observation (most are dominated, some are not), a few unreachable."""
    f_idx, v_idx, u_idx = np.nonzero(np.isfinite(depth))
    pick = rng.choice(len(f_idx), m, replace=False)
    f, u, v = f_idx[pick], u_idx[pick], v_idx[pick]
    z = depth[f, v, u].astype(np.float64)
    pts = np.column_stack([(u - intr.cx) / intr.fx * z, (v - intr.cy) / intr.fy * z, z])
    src = np.array([3.0, -1.0, 6.0])
    d = np.linalg.norm(pts - src, axis=1) * (1 + 0.4 * rng.random(m)) + rng.random(m)
    d[rng.random(m) < 0.03] = np.inf
    return f, np.column_stack([u, v]), pts, d


def test_costmap_fill_equals_brute_force():
    rng = np.random.default_rng(7)
    h, w = 45, 61  # not multiples of the tile size
    intr = Intrinsics.from_hfov(w, h, 90)
    depth = _synthetic_depth(rng, 3, h, w)
    f, pix, pts, d = _sites(rng, depth[:2], intr, 400)
    order = np.argsort(f, kind="stable")
    f, pix, pts, d = f[order], pix[order], pts[order], d[order]
    start = np.searchsorted(f, np.arange(4))
    costs = fill_costmaps(depth, intr, start, pix, pts, d)
    for k in range(2):
        ref = brute_force(depth[k], intr, pix[f == k], d[f == k])
        assert np.array_equal(np.isfinite(ref), np.isfinite(costs[k]))
        ok = np.isfinite(ref)
        assert np.abs(costs[k][ok] - ref[ok]).max() < 1e-5
        assert np.isinf(costs[k][np.isnan(depth[k])]).all()
    assert np.isinf(costs[2]).all()  # a frame without observations


def test_costmap_fill_degenerate_sites():
    """Duplicate points, equal costs, exactly dominated sites, a site without depth, and a
    frame whose sites are all unreachable: still brute force."""
    rng = np.random.default_rng(3)
    h, w = 37, 70
    intr = Intrinsics.from_hfov(w, h, 90)
    depth = _synthetic_depth(rng, 2, h, w)
    _, pix, pts, d = _sites(rng, depth[:1], intr, 60)
    pix = np.vstack([pix, pix[:5], pix[5:6]])
    pts = np.vstack([pts, pts[:5], pts[5:6] + [0.0, 0.0, 0.3]])
    d = np.concatenate([d, d[:5], d[5:6] + 0.3])  # copies, and one site exactly dominated
    d[10:14] = d[9]  # ties
    hole = np.argwhere(np.isnan(depth[0]))[0]
    pix = np.vstack([pix, [[hole[1], hole[0]]]])
    pts = np.vstack([pts, [[0.0, 0.0, 1.0]]])
    d = np.append(d, 0.0)  # no depth at its pixel: not a site
    m = len(d)
    costs = fill_costmaps(
        depth,
        intr,
        [0, m, m + 3],
        np.vstack([pix, pix[:3]]),
        np.vstack([pts, pts[:3]]),
        np.append(d, [np.inf] * 3),
    )
    ref = brute_force(depth[0], intr, pix, d)
    ok = np.isfinite(ref)
    assert np.array_equal(ok, np.isfinite(costs[0]))
    assert np.abs(costs[0][ok] - ref[ok]).max() < 1e-5
    assert np.isinf(costs[1]).all()  # its sites are all unreachable
    with pytest.raises(ValueError, match="inside the 70x37 image"):
        fill_costmaps(depth[:1], intr, [0, 1], [[70, 0]], [[0.0, 0.0, 1.0]], [0.0])


def test_query_costmap_equals_brute_force():
    rng = np.random.default_rng(11)
    h, w = 60, 80
    intr = Intrinsics.from_hfov(w, h, 90)
    depth = _synthetic_depth(rng, 1, h, w)[0]
    _, pix, pts, _ = _sites(rng, depth[None], intr, 150)
    # Values like a reference costmap's: nearly 1-Lipschitz, so few are dominated.
    values = np.linalg.norm(pts - [0.5, 0.2, 3.0], axis=1) + 0.05 * rng.random(len(pts))
    values[:3] = np.inf
    got = query_costmap(depth, intr, pix, values)
    ref = brute_force(depth, intr, pix, values)
    ok = np.isfinite(ref)
    assert np.array_equal(ok, np.isfinite(got))
    assert np.abs(got[ok] - ref[ok]).max() < 1e-5
    assert got[pix[5, 1], pix[5, 0]] == pytest.approx(values[5], rel=1e-6)


@pytest.fixture(scope="module")
def tiny_run(tiny_scene, cache_dir):
    return load_map_run(tiny_scene, SensorSettings(80, 60), cache_dir=cache_dir)


@pytest.fixture(scope="module")
def tiny_graph(tiny_run):
    return build_graph(tiny_run, GTMatcher(), _gt_depth)


def test_cached_goal_plan_gives_the_costmaps_of_a_fresh_one(tiny_graph, tmp_path):
    goal = Goal(12, (40, 30))
    fresh = Planner(tiny_graph, cache_dir=tmp_path).plan(goal)
    costs = fresh.all_costmaps()
    assert (tmp_path / f"{goal.key}.npz").exists()
    cached = Planner(tiny_graph, cache_dir=tmp_path).plan(goal)  # from the disk
    assert cached is not fresh and np.array_equal(cached.node_dist, fresh.node_dist)
    assert np.array_equal(cached.costmap(3), costs[3])
    assert np.array_equal(cached.all_costmaps(), costs)


def test_graph_save_load_roundtrip(tiny_graph, tmp_path):
    path = tmp_path / "g.npz"
    save_graph(tiny_graph, path)
    back = load_graph(path)
    for name in ("obs_frame", "obs_pixel", "obs_point", "obs_node", "frame_start", "depth"):
        assert np.array_equal(getattr(back, name), getattr(tiny_graph, name), equal_nan=True)
    assert (back.adjacency != tiny_graph.adjacency).nnz == 0
    assert back.intrinsics == tiny_graph.intrinsics
    sizes = back.sizes()
    assert sizes["nodes"] == tiny_graph.num_nodes and sizes["edges"] > sizes["nodes"] // 2


def test_map_cache_key_and_ensure(tiny_run, tmp_path):
    g1 = ensure_graph(tiny_run, GTMatcher(), _gt_depth, cache_dir=tmp_path)
    g2 = ensure_graph(tiny_run, GTMatcher(), _gt_depth, cache_dir=tmp_path)  # from the cache
    assert g1.meta["key"] == g2.meta["key"] and (tmp_path / "maps").is_dir()
    assert g1.num_nodes == g2.num_nodes
    assert map_key(tiny_run, GTMatcher(), _gt_depth, [(0, 20)]) != g1.meta["key"]
    assert map_key(tiny_run, GTMatcher(density=0.001), _gt_depth) != g1.meta["key"]


def test_goal_plan_costmaps(tiny_graph):
    g = tiny_graph
    planner = Planner(g)
    frame = 10
    depth = g.depth[frame]
    obs = {tuple(p) for p in g.obs_pixel[g.frame_slice(frame)]}
    vv, uu = np.nonzero(np.isfinite(depth))
    u, v = next((int(a), int(b)) for a, b in zip(uu, vv, strict=True) if (a, b) not in obs)
    plan = planner.plan(Goal(frame, (u, v)))
    assert not plan.snapped
    costs = plan.all_costmaps()
    assert costs.shape == g.depth.shape and costs.dtype == np.float32
    assert costs[frame][v, u] == 0.0
    assert np.isfinite(costs[frame][np.isfinite(depth)]).all()
    assert np.array_equal(plan.costmap(frame), costs[frame])
    assert planner.plan(Goal(frame, (u, v))) is plan  # LRU
    # Exactly brute force on a frame (with the goal as a site of its frame).
    pix = np.vstack([g.obs_pixel[g.frame_slice(frame)], [[u, v]]])
    d = np.append(plan.obs_dist[g.frame_slice(frame)], 0.0)
    ref = brute_force(depth, g.intrinsics, pix, d)
    ok = np.isfinite(ref)
    assert np.abs(ref[ok] - costs[frame][ok]).max() < 1e-5
    # A goal pixel without depth is moved to the nearest pixel with depth.
    holes = np.argwhere(~np.isfinite(g.depth.reshape(len(g.depth), -1)))
    if len(holes):
        f_hole, flat = holes[0]
        hv, hu = divmod(int(flat), g.intrinsics.width)
        assert planner.plan(Goal(int(f_hole), (hu, hv))).snapped


def _covisible_pairs(run, window=3, radius=1.0, max_turn=0.8):
    """A simple GT-covisibility-like loop list: frames far apart in the run whose cameras are
    within `radius` metres and `max_turn` radians of each other (test helper only)."""
    st = run.states
    pairs = []
    for i in range(len(run)):
        for j in range(i + window + 5, len(run)):
            turn = abs((st[i, 2] - st[j, 2] + math.pi) % (2 * math.pi) - math.pi)
            if np.hypot(*(st[i, :2] - st[j, :2])) < radius and turn < max_turn:
                pairs.append((i, j))
    return pairs[::2]


def test_loops_shorten_distances(tiny_run, tiny_graph):
    pairs = _covisible_pairs(tiny_run)
    assert pairs, "the tiny route should revisit places"
    looped = build_graph(tiny_run, GTMatcher(), _gt_depth, pairs)
    assert looped.meta["loop_pairs"] > 0 and looped.num_observations > tiny_graph.num_observations
    goal = Goal(0, (40, 40))
    best = []
    for g in (tiny_graph, looped):
        d = Planner(g).plan(goal).obs_dist
        best.append(np.array([d[g.frame_slice(f)].min() for f in range(g.num_frames)]))
    without, with_loops = best
    assert np.all(with_loops <= without * 1.01 + 0.05)
    assert (without - with_loops).max() > 1.0  # a real shortcut somewhere

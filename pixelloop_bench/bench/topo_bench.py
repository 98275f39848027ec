"""Topological-map benchmarks: graph build (time, peak memory, sizes), per-goal planning
(Dijkstra + dense costmaps of every map frame) against a straightforward networkx version on
the same graph, the query-costmap fill, and planning time against run length.

The networkx reference runs `single_source_dijkstra_path_length` on the whole graph and fills
pixels one at a time (min over the frame's observations, numpy per pixel); its fill is timed
on a sample of pixels and extrapolated to all pixels of all frames, which the table says.
Timings are wall-clock medians; the load average of the machine is printed with them.
"""

from __future__ import annotations

import math
import os
import time
import tracemalloc

import numpy as np

from pixelloop_bench.mapping.maprun import load_map_run
from pixelloop_bench.perception.depth import GTDepth
from pixelloop_bench.perception.gt_matcher import GTMatcher
from pixelloop_bench.perception.views import map_view
from pixelloop_bench.scenes.scene import load_scene
from pixelloop_bench.sim.camera import SensorSettings, backproject
from pixelloop_bench.topo.graph import TopoGraph, build_graph
from pixelloop_bench.topo.plan import Goal, Planner, query_costmap


def build_stats(scene_name: str, sensor: SensorSettings, cache_dir=None) -> tuple[dict, TopoGraph]:
    """Build the gt/gt map of a scene's run from scratch: seconds, peak traced memory, sizes."""
    run = load_map_run(load_scene(scene_name, cache_dir), sensor, cache_dir=cache_dir)
    tracemalloc.start()
    t0 = time.perf_counter()
    graph = build_graph(run, GTMatcher(), GTDepth())
    seconds = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    stats = {
        "scene": scene_name,
        "size": f"{sensor.width}x{sensor.height}",
        "build_s": seconds,
        "match_s": graph.meta["match_s"],
        "emst_s": graph.meta["emst_s"],
        "peak_mb": peak / 2**20,
        **graph.sizes(),
        "obs_per_frame": graph.num_observations / graph.num_frames,
    }
    return stats, graph


def sample_goals(graph: TopoGraph, n: int, seed: int = 0) -> list[Goal]:
    """Goals at pixels with depth of frames spread over the run."""
    rng = np.random.default_rng(seed)
    goals = []
    for f in np.linspace(0, graph.num_frames - 1, n + 2)[1:-1].round().astype(int):
        vv, uu = np.nonzero(np.isfinite(graph.depth[f]))
        k = rng.integers(len(vv))
        goals.append(Goal(int(f), (int(uu[k]), int(vv[k]))))
    return goals


def warm_up(planner: Planner) -> None:
    """Load (or compile) the fill kernel once, so that timings do not include it."""
    planner.plan(sample_goals(planner.graph, 1, seed=1)[0]).costmap(0)
    planner._plans.clear()


def planning_times(planner: Planner, goals: list[Goal]) -> dict:
    """Median seconds of Dijkstra and of all costmaps per goal (fresh plans)."""
    dij, fill = [], []
    for goal in goals:
        planner._plans.clear()
        t0 = time.perf_counter()
        plan = planner.plan(goal)
        t1 = time.perf_counter()
        plan.all_costmaps()
        t2 = time.perf_counter()
        dij.append(t1 - t0)
        fill.append(t2 - t1)
    return {"dijkstra_s": float(np.median(dij)), "fill_s": float(np.median(fill))}


def networkx_reference(planner: Planner, goal: Goal, sample_pixels: int = 2000) -> dict:
    """networkx Dijkstra from the goal (measured) and a per-pixel fill (sampled, extrapolated)."""
    import networkx as nx

    g = planner.graph
    t0 = time.perf_counter()
    coo = g.adjacency.tocoo()
    nxg = nx.Graph()
    nxg.add_nodes_from(range(g.num_nodes))
    upper = coo.row < coo.col
    nxg.add_weighted_edges_from(
        zip(coo.row[upper].tolist(), coo.col[upper].tolist(), coo.data[upper].tolist(), strict=True)
    )
    node, edges, site, _ = planner.goal_site(goal)
    source = node
    if node is None:
        source = "goal"
        nxg.add_weighted_edges_from((source, int(n), float(w)) for n, w in zip(*edges, strict=True))
    build_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    lengths = nx.single_source_dijkstra_path_length(nxg, source)
    dijkstra_s = time.perf_counter() - t0
    dist = np.array([lengths.get(i, math.inf) for i in range(g.num_nodes)])
    # Per-pixel fill on a sample of pixels of a few frames.
    rng = np.random.default_rng(0)
    intr = g.intrinsics
    frames = rng.choice(g.num_frames, 3, replace=False)
    pts_all, done, total_valid = [], 0, int(np.isfinite(g.depth).sum())
    t0 = time.perf_counter()
    for f in frames:
        s = g.frame_slice(int(f))
        q = g.obs_point[s].astype(np.float64)
        d = dist[g.obs_node[s]]
        pts = backproject(g.depth[f], intr).reshape(-1, 3)
        valid = np.flatnonzero(np.isfinite(pts[:, 2]))
        for p in rng.choice(valid, sample_pixels // len(frames), replace=False):
            pts_all.append(float(np.min(np.linalg.norm(q - pts[p], axis=1) + d)))
            done += 1
    per_pixel = (time.perf_counter() - t0) / max(done, 1)
    return {
        "nx_build_s": build_s,
        "nx_dijkstra_s": dijkstra_s,
        "nx_fill_s": per_pixel * total_valid,
        "nx_per_pixel_us": per_pixel * 1e6,
        "sampled_pixels": done,
    }


def query_times(run, graph: TopoGraph, planner: Planner, repeats: int = 3) -> dict:
    """Median query-costmap fill from gt matches of frame i+2 (the live image) to frame i."""
    matcher = GTMatcher()
    goal = sample_goals(graph, 1)[0]
    costs = planner.plan(goal).all_costmaps()
    times, counts = [], []
    for i in np.linspace(2, graph.num_frames - 3, 10).round().astype(int):
        live = map_view(run, int(i) + 2, GTDepth(), True)
        ref = map_view(run, int(i), GTDepth(), True)
        m = matcher.match(live, ref)
        values = costs[i][m.pixels_b[:, 1], m.pixels_b[:, 0]]
        for _ in range(repeats):
            t0 = time.perf_counter()
            query_costmap(live.depth, live.intrinsics, m.pixels_a, values)
            times.append(time.perf_counter() - t0)
        counts.append(len(m))
    return {"query_ms": 1e3 * float(np.median(times)), "matches": float(np.mean(counts))}


def long_graph(graph: TopoGraph, frames: int) -> TopoGraph:
    """A synthetic run of `frames` frames: copies of the map chained end to start by a few
    edges (for the scaling figures)."""
    from scipy.sparse import bmat, coo_matrix

    copies = -(-frames // graph.num_frames)
    n, o = graph.num_nodes, graph.num_observations
    blocks = [[None] * copies for _ in range(copies)]
    for c in range(copies):
        blocks[c][c] = graph.adjacency
    adj = bmat(blocks, format="csr")
    last = graph.obs_node[graph.frame_slice(graph.num_frames - 1)][:20].astype(np.int64)
    first = graph.obs_node[graph.frame_slice(0)][:20].astype(np.int64)
    rows = np.concatenate([last + c * n for c in range(copies - 1)] + [np.zeros(0, np.int64)])
    cols = np.concatenate(
        [first + (c + 1) * n for c in range(copies - 1)] + [np.zeros(0, np.int64)]
    )
    bridge = coo_matrix((np.full(len(rows), 0.3), (rows, cols)), shape=adj.shape)
    adj = (adj + bridge + bridge.T).tocsr()
    f = graph.num_frames
    long = TopoGraph(
        obs_frame=np.concatenate([graph.obs_frame + c * f for c in range(copies)]),
        obs_pixel=np.tile(graph.obs_pixel, (copies, 1)),
        obs_point=np.tile(graph.obs_point, (copies, 1)),
        obs_node=np.concatenate([graph.obs_node + c * n for c in range(copies)]),
        frame_start=np.concatenate(
            [graph.frame_start[:-1] + c * o for c in range(copies)] + [[copies * o]]
        ),
        adjacency=adj,
        depth=np.tile(graph.depth, (copies, 1, 1)),
        intrinsics=graph.intrinsics,
    )
    keep = long.frame_start[frames]
    used, node = np.unique(long.obs_node[:keep], return_inverse=True)
    return TopoGraph(
        obs_frame=long.obs_frame[:keep],
        obs_pixel=long.obs_pixel[:keep],
        obs_point=long.obs_point[:keep],
        obs_node=node.astype(np.int32),
        frame_start=long.frame_start[: frames + 1],
        adjacency=long.adjacency[used][:, used].tocsr(),
        depth=long.depth[:frames],
        intrinsics=long.intrinsics,
    )


def _table(rows: list[dict], cols: list[str], fmt: dict | None = None) -> list[str]:
    fmt = fmt or {}
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        cells = []
        for c in cols:
            v = r.get(c, "")
            cells.append(fmt.get(c, "{:.3g}").format(v) if isinstance(v, float) else str(v))
        out.append("| " + " | ".join(cells) + " |")
    return out


def run_topo_bench(
    scenes: tuple[str, ...] = ("bench_0",),
    sizes: tuple[tuple[int, int], ...] = ((160, 120), (320, 240)),
    goals: int = 3,
    scaling_frames: tuple[int, ...] = (350, 1000, 3000),
    scaling_size: tuple[int, int] = (160, 120),
    cache_dir=None,
) -> str:
    """All figures as Markdown."""
    lines = [
        "# Topological map benchmarks",
        "",
        f"Load average at start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores "
        "(other work on the machine slows every figure down).",
        "",
    ]
    build_rows, plan_rows, query_rows = [], [], []
    graphs = {}
    for size in sizes:
        sensor = SensorSettings(*size)
        for name in scenes:
            stats, graph = build_stats(name, sensor, cache_dir)
            build_rows.append(stats)
            graphs[(name, size)] = graph
    lines += ["## Graph build (gt matcher, gt depth)", ""]
    lines += _table(
        build_rows,
        [
            "scene",
            "size",
            "frames",
            "nodes",
            "observations",
            "edges",
            "obs_per_frame",
            "graph_mb",
            "depth_mb",
            "build_s",
            "match_s",
            "emst_s",
            "peak_mb",
        ],
        {
            "graph_mb": "{:.0f}",
            "depth_mb": "{:.0f}",
            "peak_mb": "{:.0f}",
            "build_s": "{:.1f}",
            "match_s": "{:.1f}",
            "emst_s": "{:.1f}",
            "obs_per_frame": "{:.0f}",
        },
    )
    for (name, size), graph in graphs.items():
        planner = Planner(graph, cache_size=1)
        warm_up(planner)
        goal_list = sample_goals(graph, goals)
        ours = planning_times(planner, goal_list)
        ref = networkx_reference(planner, goal_list[0])
        total = ours["dijkstra_s"] + ours["fill_s"]
        nx_total = ref["nx_dijkstra_s"] + ref["nx_fill_s"]
        plan_rows.append(
            {
                "scene": name,
                "size": f"{size[0]}x{size[1]}",
                "frames": graph.num_frames,
                **ours,
                "plan_s": total,
                **ref,
                "nx_total_s": nx_total,
                "speedup": nx_total / total,
            }
        )
        if size == (320, 240) or len(sizes) == 1:
            run = load_map_run(
                load_scene(name, cache_dir), SensorSettings(*size), cache_dir=cache_dir
            )
            query_rows.append(
                {"scene": name, "size": f"{size[0]}x{size[1]}", **query_times(run, graph, planner)}
            )
    lines += ["", "## Per-goal planning: Dijkstra + costmaps of every map frame", ""]
    lines += _table(
        plan_rows,
        [
            "scene",
            "size",
            "frames",
            "dijkstra_s",
            "fill_s",
            "plan_s",
            "nx_dijkstra_s",
            "nx_per_pixel_us",
            "nx_fill_s",
            "nx_total_s",
            "speedup",
        ],
        {"speedup": "{:.0f}x", "nx_fill_s": "{:.0f}", "nx_total_s": "{:.0f}"},
    )
    lines += [
        "",
        "Medians over fresh goals; the compiled fill kernel is loaded before timing. networkx: the "
        "same graph; its per-pixel fill is timed on ~2,000 sampled pixels and extrapolated to "
        "all pixels with depth (nx_fill_s); graph conversion to networkx is not counted.",
        "",
        "## Query costmap (live image from its matches to one map frame)",
        "",
    ]
    lines += _table(query_rows, ["scene", "size", "matches", "query_ms"])
    # Scaling with run length.
    base = graphs.get((scenes[0], scaling_size))
    if base is None:
        _, base = build_stats(scenes[0], SensorSettings(*scaling_size), cache_dir)
    scale_rows = []
    for frames in scaling_frames:
        graph = long_graph(base, frames)
        planner = Planner(graph, cache_size=1)
        warm_up(planner)
        t = planning_times(planner, sample_goals(graph, 1))
        scale_rows.append(
            {
                "frames": frames,
                "nodes": graph.num_nodes,
                **t,
                "plan_s": t["dijkstra_s"] + t["fill_s"],
            }
        )
        del planner, graph
    lines += [
        "",
        f"## Planning time against run length ({scaling_size[0]}x{scaling_size[1]}, "
        "copies of the map chained end to start)",
        "",
    ]
    lines += _table(scale_rows, ["frames", "nodes", "dijkstra_s", "fill_s", "plan_s"])
    return "\n".join(lines) + "\n"

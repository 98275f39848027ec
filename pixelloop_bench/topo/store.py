"""Topological maps in the cache: `cache_root() / "maps" / <key> / graph.npz`.

The key hashes everything the graph depends on: the run, the matcher and its parameters, the
depth model and its parameters, the loop pairs, the window and the graph version. Files are
compressed npz written atomically, so a half-written map is never read.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
from scipy.sparse import csr_matrix

from pixelloop_bench.cache_integrity import intact_file
from pixelloop_bench.io import atomic_write_bytes
from pixelloop_bench.mapping.maprun import MapRun
from pixelloop_bench.paths import cache_root
from pixelloop_bench.perception.types import DepthModel, Matcher
from pixelloop_bench.sim.camera import Intrinsics
from pixelloop_bench.topo.graph import (
    DEFAULT_WINDOW,
    GRAPH_VERSION,
    TopoGraph,
    build_graph,
    normalise_pairs,
)

GRAPH_FILE = "graph.npz"
WINDOW_MATCHES_FILE = "window-matches.npz"  # shared by maps that differ only in loops


def describe(obj: object) -> dict:
    """Name and parameters of a matcher or depth model, for cache keys and table titles."""
    params = getattr(obj, "params", None)
    if dataclasses.is_dataclass(params) and not isinstance(params, type):
        # a setting added after maps were cached (metadata `keyed_if_set`) enters the key
        # only when it differs from its default: the maps it cannot change keep their keys
        later = {
            f.name
            for f in dataclasses.fields(params)
            if f.metadata.get("keyed_if_set") and getattr(params, f.name) == f.default
        }
        params = {k: v for k, v in dataclasses.asdict(params).items() if k not in later}
    elif params is None:
        params = {"repr": repr(obj)} if type(obj).__repr__ is not object.__repr__ else {}
    return {"name": getattr(obj, "name", type(obj).__name__), "params": params}


def map_key(
    run: MapRun,
    matcher: Matcher,
    depth_model: DepthModel,
    loop_pairs: Iterable[Sequence[int]] = (),
    window: int = DEFAULT_WINDOW,
) -> str:
    """Cache key of a map (readable prefix + content hash)."""
    payload = {
        "run": run.key,
        "matcher": describe(matcher),
        "depth": describe(depth_model),
        "loops": normalise_pairs(loop_pairs, len(run)),
        "window": window,
        "version": GRAPH_VERSION,
    }
    text = json.dumps(payload, sort_keys=True, default=str)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    return f"{run.key}-{matcher.name}-{depth_model.name}-{digest}"


def map_dir(key: str, cache_dir: str | Path | None = None) -> Path:
    return cache_root(cache_dir) / "maps" / key


def save_graph(graph: TopoGraph, path: str | Path) -> None:
    """Compressed npz, written atomically."""
    adj = graph.adjacency
    buf = io.BytesIO()
    np.savez_compressed(
        buf,
        obs_frame=graph.obs_frame,
        obs_pixel=graph.obs_pixel,
        obs_point=graph.obs_point,
        obs_node=graph.obs_node,
        frame_start=graph.frame_start,
        adj_data=adj.data,
        adj_indices=adj.indices,
        adj_indptr=adj.indptr,
        adj_shape=np.array(adj.shape),
        depth=graph.depth,
        intrinsics=json.dumps(graph.intrinsics.to_dict()),
        meta=json.dumps(graph.meta, default=str),
    )
    atomic_write_bytes(path, buf.getvalue(), seal=True)


def load_graph(path: str | Path) -> TopoGraph:
    with np.load(path) as z:
        adj = csr_matrix(
            (z["adj_data"], z["adj_indices"], z["adj_indptr"]), shape=tuple(z["adj_shape"])
        )
        return TopoGraph(
            obs_frame=z["obs_frame"],
            obs_pixel=z["obs_pixel"],
            obs_point=z["obs_point"],
            obs_node=z["obs_node"],
            frame_start=z["frame_start"],
            adjacency=adj,
            depth=z["depth"],
            intrinsics=Intrinsics(**json.loads(str(z["intrinsics"]))),
            meta=json.loads(str(z["meta"])),
        )


def ensure_graph(
    run: MapRun,
    matcher: Matcher,
    depth_model: DepthModel,
    loop_pairs: Iterable[Sequence[int]] = (),
    window: int = DEFAULT_WINDOW,
    cache_dir: str | Path | None = None,
) -> TopoGraph:
    """The map of the run for this backend and these loops, built into the cache if needed."""
    loop_pairs = normalise_pairs(loop_pairs, len(run))
    key = map_key(run, matcher, depth_model, loop_pairs, window)
    path = map_dir(key, cache_dir) / GRAPH_FILE
    if intact_file(path):
        graph = load_graph(path)
    else:
        no_loops = map_key(run, matcher, depth_model, (), window)
        shared = map_dir(no_loops, cache_dir) / WINDOW_MATCHES_FILE
        graph = build_graph(run, matcher, depth_model, loop_pairs, window, shared)
        graph.meta["key"] = key
        graph.meta["matcher_params"] = describe(matcher)["params"]
        graph.meta["depth_params"] = describe(depth_model)["params"]
        save_graph(graph, path)
    graph.meta["key"] = key
    return graph

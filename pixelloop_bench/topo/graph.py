"""The pixel-level topological map of a mapping run.

Frame i is matched to frames i+1 .. i+W (and to its loop partners). Every matched pixel with
sensor depth is an *observation* (frame, u, v) with its camera-frame 3D point from that
frame's sensor depth; matches whose pixel lacks sensor depth on either side are dropped, since
such a pixel has no 3D point to join the frame's tree. A pixel matched in several pairs is one
observation, and matched observations are the same place, so the zero-cost match edges are
contracted: nodes are the connected components of the match graph. Within each frame the
observations are joined by the exact Euclidean minimum spanning tree of their camera-frame
points (weights = 3-D distances), so the map needs no global frame. Node-level edges keep
the shortest of parallel tree edges; tree edges inside one node vanish.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components

from pixelloop_bench.mapping.maprun import MapRun
from pixelloop_bench.perception.types import DepthModel, Matcher, View, uses_ground_truth
from pixelloop_bench.perception.views import map_view
from pixelloop_bench.sim.camera import Intrinsics
from pixelloop_bench.topo.emst import emst

GRAPH_VERSION = "1"
DEFAULT_WINDOW = 3
MIN_EDGE = 1e-9  # metres; floor for edge weights so a sparse matrix never holds a zero


@dataclass
class TopoGraph:
    """Observations (sorted by frame, then raster index), nodes and the node-level graph."""

    obs_frame: np.ndarray  # (O,) int32
    obs_pixel: np.ndarray  # (O, 2) int32 (u, v)
    obs_point: np.ndarray  # (O, 3) float32 camera-frame point from the sensor depth
    obs_node: np.ndarray  # (O,) int32
    frame_start: np.ndarray  # (F + 1,) int64: observations of frame f are [start[f], start[f+1])
    adjacency: csr_matrix  # (N, N) symmetric, metres
    depth: np.ndarray  # (F, H, W) float32 sensor depth of every map frame, nan = no return
    intrinsics: Intrinsics
    meta: dict = field(default_factory=dict)

    @property
    def num_frames(self) -> int:
        return len(self.frame_start) - 1

    @property
    def num_nodes(self) -> int:
        return self.adjacency.shape[0]

    @property
    def num_observations(self) -> int:
        return len(self.obs_frame)

    @property
    def num_edges(self) -> int:
        """Undirected node-level edges."""
        return self.adjacency.nnz // 2

    def frame_slice(self, f: int) -> slice:
        return slice(int(self.frame_start[f]), int(self.frame_start[f + 1]))

    def node_obs_count(self) -> np.ndarray:
        """(N,) observations per node."""
        return np.bincount(self.obs_node, minlength=self.num_nodes)

    def find_observation(self, f: int, u: int, v: int) -> int | None:
        """Index of the observation of frame f at pixel (u, v), None if there is none."""
        s = self.frame_slice(f)
        w = self.intrinsics.width
        keys = self.obs_pixel[s, 1].astype(np.int64) * w + self.obs_pixel[s, 0]
        k = int(np.searchsorted(keys, v * w + u))
        if k < len(keys) and keys[k] == v * w + u:
            return s.start + k
        return None

    def sizes(self) -> dict:
        """Nodes, observations, edges and memory (MB) of the graph and of the stored depth."""
        arrays = (self.obs_frame, self.obs_pixel, self.obs_point, self.obs_node, self.frame_start)
        adj = self.adjacency
        graph_bytes = sum(a.nbytes for a in arrays)
        graph_bytes += adj.data.nbytes + adj.indices.nbytes + adj.indptr.nbytes
        return {
            "frames": self.num_frames,
            "nodes": self.num_nodes,
            "observations": self.num_observations,
            "edges": self.num_edges,
            "graph_mb": graph_bytes / 2**20,
            "depth_mb": self.depth.nbytes / 2**20,
        }


def window_pairs(n: int, window: int = DEFAULT_WINDOW) -> list[tuple[int, int]]:
    """(i, j) for j in i+1 .. i+window."""
    return [(i, j) for i in range(n) for j in range(i + 1, min(n, i + window + 1))]


def normalise_pairs(pairs: Iterable[Sequence[int]], n: int) -> list[tuple[int, int]]:
    """Sorted unique (i, j) with i < j, both in range."""
    out = set()
    for p in pairs:
        i, j = (int(p[0]), int(p[1]))
        if not (0 <= i < n and 0 <= j < n):
            raise ValueError(f"pair {(i, j)} out of range for a run of {n} frames")
        if i != j:
            out.add((min(i, j), max(i, j)))
    return sorted(out)


class _Views:
    """LRU of map views, so each frame is read and its depth model run once per window."""

    def __init__(self, run: MapRun, depth_model: DepthModel, gt: bool, size: int) -> None:
        self.run, self.depth_model, self.gt, self.size = run, depth_model, gt, size
        self._cache: OrderedDict[int, View] = OrderedDict()
        self._features: dict[int, tuple[View, object]] = {}
        intr = run.intrinsics
        self.depth = np.full((len(run), intr.height, intr.width), np.nan, np.float32)
        self.seen = np.zeros(len(run), bool)

    def features(self, matcher, i: int):
        """The matcher's features of view i, kept as long as the view."""
        view = self[i]
        feats = self._features.get(i)
        if feats is None or feats[0] is not view:
            feats = (view, matcher.features(view))
            self._features[i] = feats
            for k in [k for k in self._features if k not in self._cache]:
                del self._features[k]
        return feats[1]

    def __getitem__(self, i: int) -> View:
        if i in self._cache:
            self._cache.move_to_end(i)
            return self._cache[i]
        view = map_view(self.run, i, self.depth_model, ground_truth=self.gt)
        if not self.seen[i]:
            self.depth[i] = view.depth
            self.seen[i] = True
        self._cache[i] = view
        while len(self._cache) > self.size:
            self._cache.popitem(last=False)
        return view


def build_graph(
    run: MapRun,
    matcher: Matcher,
    depth_model: DepthModel,
    loop_pairs: Iterable[Sequence[int]] = (),
    window: int = DEFAULT_WINDOW,
    window_matches: str | Path | None = None,
) -> TopoGraph:
    """Match window and loop pairs, contract matched pixels into nodes, join each frame's
    observations by their EMST. `window_matches`: an npz file caching the window pairs'
    matches (they do not depend on the loops, so maps that differ only in their loops share
    them)."""
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    t0 = time.perf_counter()
    n = len(run)
    intr = run.intrinsics
    h, w = intr.height, intr.width
    pairs = window_pairs(n, window)
    loops = [p for p in normalise_pairs(loop_pairs, n) if p[1] - p[0] > window]
    views = _Views(run, depth_model, uses_ground_truth(matcher), size=window + 2)
    depth = views.depth
    sides: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    matched = 0
    todo = pairs + loops
    cached = _load_window_matches(window_matches)
    if cached is not None:
        sides.append(cached[:4])
        matched += cached[4]
        todo = loops
    for k, (i, j) in enumerate(todo):
        if cached is None and k == len(pairs) and window_matches is not None:
            _save_window_matches(window_matches, sides, matched)
        m = _match(matcher, views, i, j)
        matched += len(m)
        pa, pb = m.pixels_a.astype(np.int64), m.pixels_b.astype(np.int64)
        za = depth[i][pa[:, 1], pa[:, 0]]
        zb = depth[j][pb[:, 1], pb[:, 0]]
        ok = np.isfinite(za) & (za > 0) & np.isfinite(zb) & (zb > 0)
        ka = i * h * w + pa[ok, 1] * w + pa[ok, 0]
        kb = j * h * w + pb[ok, 1] * w + pb[ok, 0]
        sides.append((ka, kb, za[ok], zb[ok]))
    if cached is None and not loops and window_matches is not None:
        _save_window_matches(window_matches, sides, matched)
    for i in np.flatnonzero(~views.seen):
        views[int(i)]
    t_match = time.perf_counter() - t0
    ka = np.concatenate([s[0] for s in sides]) if sides else np.zeros(0, np.int64)
    kb = np.concatenate([s[1] for s in sides]) if sides else np.zeros(0, np.int64)
    graph = assemble_graph(ka, kb, depth, intr)
    graph.meta.update(
        {
            "run": run.key,
            "matcher": matcher.name,
            "depth_model": depth_model.name,
            "window": window,
            "window_pairs": len(pairs),
            "loop_pairs": len(loops),
            "matches": matched,
            "kept_matches": len(ka),
            "match_s": t_match,
            "build_s": time.perf_counter() - t0,
            "version": GRAPH_VERSION,
        }
    )
    return graph


def _match(matcher: Matcher, views: _Views, i: int, j: int):
    """matcher.match(views[i], views[j]), reusing each view's features while it is in the
    window when the matcher splits the work (`features` + `match_features`)."""
    if not (hasattr(matcher, "features") and hasattr(matcher, "match_features")):
        return matcher.match(views[i], views[j])
    fi, fj = views.features(matcher, i), views.features(matcher, j)
    return matcher.match_features(fi, fj, views[i], views[j])


def _load_window_matches(path):
    from pixelloop_bench.cache_integrity import intact_file

    if path is None or not intact_file(path):
        return None
    with np.load(path) as z:
        return z["ka"], z["kb"], z["za"], z["zb"], int(z["matched"])


def _save_window_matches(path, sides, matched: int) -> None:
    import io

    from pixelloop_bench.io import atomic_write_bytes

    cat = [np.concatenate([s[k] for s in sides]) if sides else np.zeros(0) for k in range(4)]
    buf = io.BytesIO()
    np.savez_compressed(buf, ka=cat[0], kb=cat[1], za=cat[2], zb=cat[3], matched=matched)
    atomic_write_bytes(Path(path), buf.getvalue(), seal=True)


def assemble_graph(
    keys_a: np.ndarray, keys_b: np.ndarray, depth: np.ndarray, intr: Intrinsics
) -> TopoGraph:
    """The graph from matched pixel keys (frame * H * W + v * W + u, both sides with valid
    sensor depth) and the frames' sensor depth."""
    t0 = time.perf_counter()
    n_frames, h, w = depth.shape
    keys, inverse = np.unique(np.concatenate([keys_a, keys_b]), return_inverse=True)
    n_obs = len(keys)
    oa, ob = inverse[: len(keys_a)], inverse[len(keys_a) :]
    link = coo_matrix((np.ones(len(oa), np.int8), (oa, ob)), shape=(n_obs, n_obs))
    if n_obs:
        _, node = connected_components(link, directed=False)
    else:
        node = np.zeros(0, np.int64)
    frame, rest = np.divmod(keys, h * w)
    v, u = np.divmod(rest, w)
    z = depth[frame, v, u].astype(np.float64)
    pts = np.column_stack([(u - intr.cx) / intr.fx * z, (v - intr.cy) / intr.fy * z, z])
    start = np.searchsorted(frame, np.arange(n_frames + 1))
    rows, cols, wts = [], [], []
    for f in range(n_frames):
        s, e = start[f], start[f + 1]
        i, j, length = emst(pts[s:e])
        rows.append(node[s + i])
        cols.append(node[s + j])
        wts.append(length)
    t_emst = time.perf_counter() - t0
    adjacency = node_adjacency(
        np.concatenate(rows),
        np.concatenate(cols),
        np.concatenate(wts),
        int(node.max(initial=-1)) + 1,
    )
    graph = TopoGraph(
        obs_frame=frame.astype(np.int32),
        obs_pixel=np.column_stack([u, v]).astype(np.int32),
        obs_point=pts.astype(np.float32),
        obs_node=node.astype(np.int32),
        frame_start=start.astype(np.int64),
        adjacency=adjacency,
        depth=depth,
        intrinsics=intr,
    )
    graph.meta.update({"emst_s": t_emst, "assemble_s": time.perf_counter() - t0})
    return graph


def node_adjacency(a: np.ndarray, b: np.ndarray, w: np.ndarray, n: int) -> csr_matrix:
    """Symmetric (n, n) CSR of undirected edges, the shortest of parallel edges, self-loops
    dropped, weights floored at MIN_EDGE."""
    keep = a != b
    a, b, w = a[keep], b[keep], np.maximum(w[keep], MIN_EDGE)
    lo, hi = np.minimum(a, b).astype(np.int64), np.maximum(a, b).astype(np.int64)
    order = np.lexsort((w, hi, lo))
    lo, hi, w = lo[order], hi[order], w[order]
    first = np.ones(len(lo), bool)
    first[1:] = (lo[1:] != lo[:-1]) | (hi[1:] != hi[:-1])
    lo, hi, w = lo[first], hi[first], w[first]
    mat = coo_matrix((np.r_[w, w], (np.r_[lo, hi], np.r_[hi, lo])), shape=(n, n)).tocsr()
    mat.sort_indices()
    return mat

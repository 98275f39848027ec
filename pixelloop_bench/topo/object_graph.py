"""The object-level topological map of a mapping run, in the manner of ObjectReact.

Nodes are the image regions of every map frame (`perception/segmentation.py`). Within a frame,
regions are joined along the Delaunay triangulation of their pixel centroids, weighted by the
3D distance between their camera-frame centroids (from the frame's sensor depth; no global
frame). Across frames, two regions are the same object when they are each other's best
partner by the number of pixel-map nodes they share (the pixel-level map's matches of window
and loop pairs, `topo/graph.py`; each node counted from its earliest frame's region, see
`same_object_pairs`) and share at least `min_shared`: a zero-cost edge. Loop
closures are therefore object-level here: a loop pair's matches join its frames' objects.

A goal's plan is the shortest-path length from every region to the region holding the goal
pixel, and a map frame's costmap paints each region with its length (the WayObject costmap):
one cost per object, where the pixel-level map has one per pixel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.spatial import Delaunay, QhullError

from pixelloop_bench.topo.graph import MIN_EDGE, TopoGraph
from pixelloop_bench.topo.plan import Goal, dijkstra_from, nearest_depth_pixel


@dataclass
class ObjectGraph:
    labels: np.ndarray  # (F, H, W) int16 region of each pixel in its frame, -1 = none
    offsets: np.ndarray  # (F + 1,) int64: regions of frame f are nodes offsets[f] .. [f+1]-1
    centroid: np.ndarray  # (N, 3) float32 camera-frame centroid in its own frame
    adjacency: csr_matrix  # (N, N) symmetric, metres (zero-cost edges stored as MIN_EDGE)
    same_object_edges: int = 0  # inter-frame edges (window and loop pairs)

    @property
    def num_nodes(self) -> int:
        return len(self.centroid)

    @property
    def num_frames(self) -> int:
        return len(self.offsets) - 1

    def node_of(self, frame: int, pixel: tuple[int, int]) -> int | None:
        """The node of the region at pixel (u, v) of a frame; None where there is none."""
        label = int(self.labels[frame, pixel[1], pixel[0]])
        return None if label < 0 else int(self.offsets[frame]) + label


def region_centroids(labels: np.ndarray, depth: np.ndarray, intr) -> tuple[np.ndarray, np.ndarray]:
    """(R, 2) pixel centroids and (R, 3) camera-frame 3D centroids of a frame's regions."""
    n = int(labels.max()) + 1
    vv, uu = np.nonzero(labels >= 0)
    lab = labels[vv, uu]
    z = depth[vv, uu].astype(np.float64)
    pts = np.column_stack([(uu - intr.cx) / intr.fx * z, (vv - intr.cy) / intr.fy * z, z])
    count = np.maximum(np.bincount(lab, minlength=n), 1)[:, None]
    pix = np.column_stack([np.bincount(lab, uu, n), np.bincount(lab, vv, n)]) / count
    xyz = np.column_stack([np.bincount(lab, pts[:, k], n) for k in range(3)]) / count
    return pix, xyz


def intra_edges(pixel_centroids: np.ndarray) -> np.ndarray:
    """(E, 2) region pairs of one frame joined along the Delaunay triangulation of their
    pixel centroids (every pair when there are fewer than 3 or they are collinear)."""
    n = len(pixel_centroids)
    if n < 2:
        return np.empty((0, 2), np.int64)
    try:
        tri = Delaunay(pixel_centroids).simplices
        pairs = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [0, 2]]])
    except QhullError:
        a, b = np.triu_indices(n, 1)
        pairs = np.column_stack([a, b])
    pairs = np.sort(pairs, axis=1)
    return np.unique(pairs, axis=0)


def same_object_pairs(
    obs_region: np.ndarray, obs_node: np.ndarray, region_frame: np.ndarray, min_shared: int
) -> np.ndarray:
    """(E, 2) region pairs of different frames that are each other's best partner by the
    number of pixel-map nodes they share, with at least `min_shared` shared. A node is
    counted for the region of its first observation (its earliest frame) paired with the
    region of each of its other observations: a star per node, not every pair, so two later
    regions of one node are joined only through the first."""
    order = np.argsort(obs_node, kind="stable")
    node, region = obs_node[order], obs_region[order]
    first = np.r_[0, np.flatnonzero(np.diff(node)) + 1]
    anchor = np.repeat(region[first], np.diff(np.r_[first, len(node)]))
    a, b = np.minimum(anchor, region), np.maximum(anchor, region)
    keep = region_frame[a] != region_frame[b]
    a, b = a[keep], b[keep]
    if not len(a):
        return np.empty((0, 2), np.int64)
    pairs, shared = np.unique(np.column_stack([a, b]), axis=0, return_counts=True)
    ok = shared >= min_shared
    pairs, shared = pairs[ok], shared[ok]
    best = np.ones(len(pairs), bool)
    for side in (0, 1):  # the best partner of each region in each other frame
        other = pairs[:, 1 - side]
        key = pairs[:, side].astype(np.int64) * (region_frame.max() + 1) + region_frame[other]
        rank = np.lexsort((-shared, key))
        top = np.ones(len(rank), bool)
        top[1:] = key[rank][1:] != key[rank][:-1]
        is_top = np.zeros(len(pairs), bool)
        is_top[rank[top]] = True
        best &= is_top
    return pairs[best]


def build_object_graph(topo: TopoGraph, rgb_of, segmenter, min_shared: int = 3) -> ObjectGraph:
    """The object graph of a pixel-level map: `rgb_of(f)` gives map frame f's colour image,
    the regions are `segmenter.segment(rgb, sensor depth)`."""
    if min_shared < 1:
        raise ValueError(f"min_shared must be >= 1, got {min_shared}")
    f_count, h, w = topo.depth.shape
    labels = np.empty((f_count, h, w), np.int16)
    offsets = np.zeros(f_count + 1, np.int64)
    centroids, rows, cols, weights = [], [], [], []
    for f in range(f_count):
        lab = segmenter.segment(rgb_of(f), topo.depth[f])
        if lab.max() >= np.iinfo(np.int16).max:
            raise ValueError(f"map frame {f}: {lab.max() + 1} regions, more than int16 holds")
        labels[f] = lab
        pix, xyz = region_centroids(lab, topo.depth[f], topo.intrinsics)
        offsets[f + 1] = offsets[f] + len(xyz)
        pairs = intra_edges(pix)
        if len(pairs):
            rows.append(pairs[:, 0] + offsets[f])
            cols.append(pairs[:, 1] + offsets[f])
            weights.append(np.linalg.norm(xyz[pairs[:, 0]] - xyz[pairs[:, 1]], axis=1))
        centroids.append(xyz)
    n = int(offsets[-1])
    region_frame = np.repeat(np.arange(f_count), np.diff(offsets))
    obs_label = labels[topo.obs_frame, topo.obs_pixel[:, 1], topo.obs_pixel[:, 0]].astype(np.int64)
    has = obs_label >= 0
    obs_region = offsets[topo.obs_frame[has]] + obs_label[has]
    same = same_object_pairs(obs_region, topo.obs_node[has], region_frame, min_shared)
    rows.append(same[:, 0])
    cols.append(same[:, 1])
    weights.append(np.zeros(len(same)))
    r, c = np.concatenate(rows), np.concatenate(cols)
    wgt = np.maximum(np.concatenate(weights), MIN_EDGE)
    adj = coo_matrix((np.r_[wgt, wgt], (np.r_[r, c], np.r_[c, r])), shape=(n, n)).tocsr()
    adj.sum_duplicates()
    centroid = np.concatenate(centroids).astype(np.float32)
    return ObjectGraph(labels, offsets, centroid, adj, len(same))


class ObjectPlan:
    """Path lengths from every region to the goal's region, and map-frame costmaps painted
    with them (the goal plan of the object-graph agent)."""

    def __init__(self, graph: ObjectGraph, goal: Goal) -> None:
        self.graph, self.goal = graph, goal
        # the goal snaps to the nearest pixel in a region (regions lie where there is depth)
        in_region = np.where(graph.labels[goal.frame] >= 0, 1.0, np.nan)
        pixel = nearest_depth_pixel(in_region, goal.pixel)
        self.snapped = pixel is not None and tuple(pixel) != tuple(goal.pixel)
        node = None if pixel is None else graph.node_of(goal.frame, pixel)
        if node is None:
            self.node_dist = np.full(graph.num_nodes, np.inf)
        else:
            self.node_dist = dijkstra_from(graph.adjacency, node)
        self._frames: dict[int, np.ndarray] = {}

    def costmap(self, frame: int) -> np.ndarray:
        """(H, W) float32: each region painted with its path length, inf outside regions."""
        if frame not in self._frames:
            lab = self.graph.labels[frame].astype(np.int64)
            dist = self.node_dist[self.graph.offsets[frame] + np.maximum(lab, 0)]
            self._frames[frame] = np.where(lab >= 0, dist, np.inf).astype(np.float32)
        return self._frames[frame]


def paint_regions(labels: np.ndarray, pixels: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(H, W) float32 live costmap: each region holding matched pixels with finite values is
    painted with their median (the cost of the map object it matched), the rest inf."""
    out = np.full(labels.shape, np.inf, np.float32)
    values = np.asarray(values, np.float64)
    pixels = np.asarray(pixels, np.int64).reshape(-1, 2)
    lab = labels[pixels[:, 1], pixels[:, 0]].astype(np.int64)
    ok = (lab >= 0) & np.isfinite(values)
    if not ok.any():
        return out
    lab, values = lab[ok], values[ok]
    order = np.lexsort((values, lab))
    lab, values = lab[order], values[order]
    starts = np.r_[0, np.flatnonzero(np.diff(lab)) + 1]
    ends = np.r_[starts[1:], len(lab)]
    medians = 0.5 * (values[(starts + ends - 1) // 2] + values[(starts + ends) // 2])
    cost = np.full(int(labels.max()) + 1, np.inf)
    cost[lab[starts]] = medians
    valid = labels >= 0
    out[valid] = cost[labels[valid]]
    return out

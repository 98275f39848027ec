"""Exact Euclidean minimum spanning tree of a small 3-D point set.

The EMST is a subgraph of the Delaunay triangulation, so the MST of the (few) Delaunay edges
(``scipy.spatial.Delaunay`` + ``scipy.sparse.csgraph.minimum_spanning_tree``) is an EMST of the
points. Exactly repeated points are first reduced to one representative each and hung on it
with zero-length edges (a sparse MST would read a zero weight as "no edge"). When Delaunay is
not usable (fewer than 5 distinct points, all points coplanar or collinear so Qhull fails, or
Qhull leaves points out of the triangulation), the tree is computed on the complete graph
with Prim's algorithm in O(n^2) time and O(n) memory, which is exact too.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import minimum_spanning_tree
from scipy.spatial import Delaunay, QhullError

_SIMPLEX_PAIRS = np.array([(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)])


def emst(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges (i, j, length) of a Euclidean minimum spanning tree of (n, 3) points: n - 1 edges
    for n >= 1 points (i < j index into `points`)."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must be (n, 3), got {pts.shape}")
    if not np.isfinite(pts).all():
        raise ValueError("points must be finite")
    n = len(pts)
    if n <= 1:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    first, rep = _distinct(pts)
    ui, uj = _unique_emst(pts[first])
    # Distinct points map back to their first occurrence; repeats hang on it with length 0.
    dup = np.flatnonzero(rep != np.arange(n))
    i = np.concatenate([first[ui], rep[dup]])
    j = np.concatenate([first[uj], dup])
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    length = np.linalg.norm(pts[lo] - pts[hi], axis=1)
    return lo.astype(np.int64), hi.astype(np.int64), length


def _distinct(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the first occurrence of each distinct point (ascending), and for every point
    the index of the first occurrence of its value."""
    order = np.lexsort((np.arange(len(pts)), pts[:, 2], pts[:, 1], pts[:, 0]))
    srt = pts[order]
    new = np.ones(len(pts), bool)
    new[1:] = (srt[1:] != srt[:-1]).any(axis=1)
    group = np.cumsum(new) - 1
    rep = np.empty(len(pts), np.int64)
    rep[order] = order[new][group]
    return np.sort(order[new]), rep


def _unique_emst(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """EMST edges of distinct points."""
    n = len(pts)
    if n <= 1:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    if n < 5:
        return _prim(pts)
    try:
        tri = Delaunay(pts)
    except QhullError:
        return _prim(pts)
    if len(tri.coplanar):  # points Qhull left out of the triangulation
        return _prim(pts)
    e = tri.simplices[:, _SIMPLEX_PAIRS].reshape(-1, 2).astype(np.int64)
    key = np.unique(np.minimum(e[:, 0], e[:, 1]) * n + np.maximum(e[:, 0], e[:, 1]))
    a, b = np.divmod(key, n)
    w = np.linalg.norm(pts[a] - pts[b], axis=1)  # > 0: points are distinct
    tree = minimum_spanning_tree(coo_matrix((w, (a, b)), shape=(n, n))).tocoo()
    if tree.nnz != n - 1:  # not expected: the triangulation should be connected
        return _prim(pts)
    return tree.row.astype(np.int64), tree.col.astype(np.int64)


def _prim(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """MST of the complete graph (Prim, dense, vectorised per step)."""
    n = len(pts)
    best = np.linalg.norm(pts - pts[0], axis=1)
    parent = np.zeros(n, np.int64)
    done = np.zeros(n, bool)
    done[0] = True
    best[0] = np.inf
    rows, cols = np.empty(n - 1, np.int64), np.empty(n - 1, np.int64)
    for k in range(n - 1):
        v = int(np.argmin(best))
        rows[k], cols[k] = parent[v], v
        done[v] = True
        best[v] = np.inf
        d = np.linalg.norm(pts - pts[v], axis=1)
        closer = ~done & (d < best)
        best[closer] = d[closer]
        parent[closer] = v
    return rows, cols

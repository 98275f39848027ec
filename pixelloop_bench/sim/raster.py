"""Exact 2-D rasterisation on a unit grid: cell (r, c) covers [c, c+1) x [r, r+1).

Segments are rasterised as a "supercover" (every cell they pass through) and triangles by a
cell-centre test, vectorised over many items at once in chunks of bounded memory.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

# Tolerance in grid units (cells) for "touching" tests.
TOUCH = 1e-7
# Maximum number of candidate cells expanded at once (bounds temporary memory).
_CHUNK = 2_000_000


def _chunks(counts: np.ndarray, budget: int = _CHUNK) -> Iterator[slice]:
    """Consecutive index slices whose summed counts stay near ``budget``."""
    csum = np.cumsum(counts)
    start = 0
    while start < len(counts):
        base = csum[start - 1] if start else 0
        stop = int(np.searchsorted(csum, base + budget, side="right"))
        stop = max(stop, start + 1)
        yield slice(start, stop)
        start = stop


def _expand(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For items with ``counts``, return (item index, local index 0..count-1) per expanded entry."""
    item = np.repeat(np.arange(len(counts)), counts)
    offsets = np.cumsum(counts) - counts
    local = np.arange(len(item)) - offsets[item]
    return item, local


def supercover_cells(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All cells touched by the closed segments a[i] -> b[i] given in grid coordinates.

    Returns (segment index, rows, cols), possibly with duplicates.  Cells are found at the segment
    end points and at every crossing of a grid line (both cells on either side of the crossing;
    all four at a grid vertex), which visits every cell the segment passes through.
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    n = len(a)
    pm = np.array([-TOUCH, TOUCH])

    # End points, widened by the touch tolerance so points on a grid line touch both sides.
    ends = np.concatenate([a, b])
    ex = np.floor(ends[:, 0, None, None] + pm[None, :, None])  # (2n, 2, 1)
    ey = np.floor(ends[:, 1, None, None] + pm[None, None, :])  # (2n, 1, 2)
    segs = [np.repeat(np.tile(np.arange(n), 2), 4)]
    cols = [np.broadcast_to(ex, (2 * n, 2, 2)).ravel()]
    rows = [np.broadcast_to(ey, (2 * n, 2, 2)).ravel()]

    # Crossings of vertical lines x = k (axis 0) and horizontal lines y = k (axis 1): the two
    # cells on either side of the line (k - 1, k) times the two sides of the crossing point.
    for axis in (0, 1):
        other = 1 - axis
        lo = np.minimum(a[:, axis], b[:, axis])
        hi = np.maximum(a[:, axis], b[:, axis])
        delta = b[:, axis] - a[:, axis]
        k0 = np.ceil(lo - TOUCH)
        counts = np.where(delta != 0, np.floor(hi + TOUCH) - k0 + 1, 0).clip(min=0).astype(np.intp)
        for sl in _chunks(counts):
            item, local = _expand(counts[sl])
            seg = item + sl.start
            k = k0[seg] + local
            t = np.clip((k - a[seg, axis]) / delta[seg], 0.0, 1.0)
            u = a[seg, other] + t * (b[seg, other] - a[seg, other])
            along = np.broadcast_to(
                k[None, None] + np.array([-1.0, 0.0])[:, None, None], (2, 2, len(k))
            )
            across = np.broadcast_to(np.floor(u[None, None] + pm[None, :, None]), (2, 2, len(k)))
            segs.append(np.tile(seg, 4))
            (cols if axis == 0 else rows).append(along.ravel())
            (rows if axis == 0 else cols).append(across.ravel())

    return (
        np.concatenate(segs).astype(np.intp),
        np.concatenate(rows).astype(np.intp),
        np.concatenate(cols).astype(np.intp),
    )


def centre_cells(tri: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Cells of a grid of ``shape`` whose centre lies inside (or on the boundary of) 2-D
    triangles (T, 3, 2); only the part of each bounding box inside the grid is examined."""
    if len(tri) == 0:
        return np.empty(0, np.intp), np.empty(0, np.intp)
    lo = tri.min(axis=1)
    hi = tri.max(axis=1)
    ny, nx = shape
    c0 = np.ceil(lo[:, 0] - 0.5 - TOUCH).astype(np.intp).clip(0, nx)
    r0 = np.ceil(lo[:, 1] - 0.5 - TOUCH).astype(np.intp).clip(0, ny)
    c1 = np.floor(hi[:, 0] - 0.5 + TOUCH).astype(np.intp).clip(-1, nx - 1)
    r1 = np.floor(hi[:, 1] - 0.5 + TOUCH).astype(np.intp).clip(-1, ny - 1)
    ncol = (c1 - c0 + 1).clip(min=0)
    nrow = (r1 - r0 + 1).clip(min=0)
    counts = ncol * nrow
    e = np.roll(tri, -1, axis=1) - tri  # edge vectors p_{i+1} - p_i
    orient = np.sign(e[:, 0, 0] * e[:, 1, 1] - e[:, 0, 1] * e[:, 1, 0])
    out_r, out_c = [], []
    for sl in _chunks(counts):
        item, local = _expand(counts[sl])
        t = item + sl.start
        cc = c0[t] + local % ncol[t]
        rr = r0[t] + local // ncol[t]
        q = np.stack([cc + 0.5, rr + 0.5], axis=1)
        inside = np.ones(len(t), dtype=bool)
        for i in range(3):
            d = q - tri[t, i]
            w = e[t, i, 0] * d[:, 1] - e[t, i, 1] * d[:, 0]
            inside &= orient[t] * w >= -TOUCH * np.hypot(e[t, i, 0], e[t, i, 1])
        out_r.append(rr[inside])
        out_c.append(cc[inside])
    return np.concatenate(out_r), np.concatenate(out_c)


def mark(mask: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> None:
    ny, nx = mask.shape
    ok = (rows >= 0) & (rows < ny) & (cols >= 0) & (cols < nx)
    mask[rows[ok], cols[ok]] = True

"""Compiled kernel of the costmap fill rule: value(p) = min_j (|P(p) - q_j| + d_j) over a
frame's sites (q_j camera-frame points, d_j their costs), for every pixel p with depth.

Exact and fast for two reasons.

1. Most observations are *dominated*: j is dominated by k when d_k + |q_j - q_k| <= d_j, and
   k is then at least as low as j at every point (triangle inequality). Taken in order of
   increasing d, an observation is kept exactly when no kept one dominates it, so one pass
   finds the sites; graph distances grow along a frame's spanning tree faster than straight
   lines, so a map frame keeps tens of its thousands of observations.
2. Costs are 1-Lipschitz in the point. Pixels are visited in 32 x 32 tiles, split into four
   16 x 16 tiles, split into four 8 x 8 tiles; every tile has a bounding sphere of its
   points, and a site is kept for a tile only if it can be lowest somewhere in that sphere
   (`_prune`), each level pruning its parent's survivors. Small tiles then test theirs
   against the exact maximum over their pixels of the site lowest at their centre, and their
   pixels are evaluated against what is left.

Values are float64 inside and the pruning tests carry a margin, so the result is brute force
up to rounding (tests check it). Arrays are packed (points, sites, candidate lists, boxes) so
that the hot helpers take few of them: every array argument costs reference counting.
"""

from __future__ import annotations

import math

import numba
import numpy as np

BIG = 32  # pixels per side of the tiles that prune a frame's sites (measured best)
MID = BIG // 2  # ... of their quarters, which prune their big tile's survivors
SMALL = MID // 2  # ... of the quarters of those, whose pixels are evaluated
PER_SMALL = SMALL * SMALL
PER_BIG = 16 * PER_SMALL
MARGIN = 1e-9  # metres of slack in every pruning test, against rounding
# Rows of the box array of one big tile: its 16 small tiles (mid tile by mid tile), then
# its 4 mid tiles, then itself.
MID_BOX, BIG_BOX = 16, 20


@numba.njit(cache=True)
def _greedy(q, d, order, keep, kq, kd) -> int:
    """Of the sites `order` (by increasing d), those no earlier kept one dominates; written to
    keep, count returned (kq, kd: scratch copies of the kept points and costs)."""
    n = 0
    for j in order:
        dj = d[j]
        q0, q1, q2 = q[j, 0], q[j, 1], q[j, 2]
        dominated = False
        for s in range(n):
            e0, e1, e2 = q0 - kq[s, 0], q1 - kq[s, 1], q2 - kq[s, 2]
            gap = dj - kd[s]  # >= 0: sites come in order of d
            if e0 * e0 + e1 * e1 + e2 * e2 <= gap * gap:
                dominated = True
                break
        if not dominated:
            keep[n] = j
            kq[n, 0], kq[n, 1], kq[n, 2], kd[n] = q0, q1, q2, dj
            n += 1
    return n


@numba.njit(cache=True)
def undominated(q: np.ndarray, d: np.ndarray, order: np.ndarray) -> np.ndarray:
    """Indices of the sites (finite d) not dominated by another; `order`: all of them by
    increasing d (numpy's argsort, several times faster than a compiled one)."""
    finite = np.empty(len(order), np.int64)
    n = 0
    for j in order:
        if d[j] < math.inf:  # false for nan
            finite[n] = j
            n += 1
    keep = np.empty(n, np.int64)
    m = _greedy(q, d, finite[:n], keep, np.empty((n, 3)), np.empty(n))
    return keep[:m]


@numba.njit(cache=True, inline="always")
def _lo(a, b):
    return b if b < a else a


@numba.njit(cache=True, inline="always")
def _hi(a, b):
    return b if b > a else a


@numba.njit(cache=True, inline="always")
def _points_box(depth, rx, ry, v0, u0, pts, a, box, t) -> None:
    """Camera-frame points of the small tile at pixel (u0, v0) into pts[:, a:a + PER_SMALL]
    (raster order; nan without depth or beyond the border), their bounding box into box[t] =
    (lo0, lo1, lo2, hi0, hi1, hi2); lo = inf when none has depth."""
    h, w = depth.shape
    lo0 = lo1 = lo2 = math.inf
    hi0 = hi1 = hi2 = -math.inf
    for i in range(PER_SMALL):
        v, u = v0 + i // SMALL, u0 + i % SMALL
        zz = depth[v, u] if v < h and u < w else math.nan
        if zz > 0 and zz < math.inf:
            xx, yy = rx[u] * zz, ry[v] * zz
            pts[0, a + i], pts[1, a + i], pts[2, a + i] = xx, yy, zz
            lo0, hi0 = _lo(lo0, xx), _hi(hi0, xx)
            lo1, hi1 = _lo(lo1, yy), _hi(hi1, yy)
            lo2, hi2 = _lo(lo2, zz), _hi(hi2, zz)
        else:
            pts[0, a + i] = pts[1, a + i] = pts[2, a + i] = math.nan
    box[t, 0], box[t, 1], box[t, 2], box[t, 3], box[t, 4], box[t, 5] = lo0, lo1, lo2, hi0, hi1, hi2


@numba.njit(cache=True, inline="always")
def _union(box, a, b, t) -> None:
    """box[t] = the box around box[a:b]."""
    for c in range(3):
        lo, hi = math.inf, -math.inf
        for k in range(a, b):
            lo, hi = _lo(lo, box[k, c]), _hi(hi, box[k, 3 + c])
        box[t, c], box[t, 3 + c] = lo, hi


@numba.njit(cache=True, inline="always")
def _sphere(box, t):
    """(c0, c1, c2, r) of box[t]; r = -1 for an empty box."""
    if box[t, 0] == math.inf:
        return 0.0, 0.0, 0.0, -1.0
    e0, e1, e2 = box[t, 3] - box[t, 0], box[t, 4] - box[t, 1], box[t, 5] - box[t, 2]
    r = 0.5 * math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    c0 = 0.5 * (box[t, 0] + box[t, 3])
    return c0, 0.5 * (box[t, 1] + box[t, 4]), 0.5 * (box[t, 2] + box[t, 5]), r


@numba.njit(cache=True, inline="always")
def _cone(x0, x1, x2, site, j) -> float:
    e0, e1, e2 = x0 - site[j, 0], x1 - site[j, 1], x2 - site[j, 2]
    return site[j, 3] + math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)


@numba.njit(cache=True, inline="always")
def _prune(c0, c1, c2, r, site, cand, src, n, dst, g) -> int:
    """Sites of cand[src, :n] that can be lowest somewhere in the sphere (c, r), written to
    cand[dst], count returned, the one lowest at the centre (k) first. For p = c + e,
    |e| <= r, and u_j the unit vector from q_j to c, convexity of the norm gives

        g_j + e.u_j  <=  |p - q_j| + d_j  <=  g_j + e.u_j + r^2 / (2 (|c - q_j| - r))

    (g_j the value at c; the right side when |c - q_j| > r), so j can undercut k in the sphere
    only if g_j - g_k <= r |u_j - u_k| + r^2 / (2 (|c - q_k| - r)), and only if its lowest
    possible value max(d_j, g_j - r) is below k's highest, g_k + r."""
    best, best_g = -1, math.inf
    for s in range(n):
        g[s] = _cone(c0, c1, c2, site, cand[src, s])
        if g[s] < best_g:
            best, best_g = s, g[s]
    if best < 0:
        return 0
    k = cand[src, best]
    k0, k1, k2 = c0 - site[k, 0], c1 - site[k, 1], c2 - site[k, 2]
    dk = best_g - site[k, 3]
    curve = r * r / (2.0 * (dk - r)) if dk > r else math.inf
    if dk > 0:
        k0, k1, k2 = k0 / dk, k1 / dk, k2 / dk
    cand[dst, 0] = k
    m = 1
    high = best_g + r + MARGIN
    for s in range(n):
        j = cand[src, s]
        if s == best or site[j, 3] > high or g[s] - r > high:
            continue
        slack = 2.0 * r
        dj = g[s] - site[j, 3]
        if dj > 0 and curve < math.inf:
            e0 = (c0 - site[j, 0]) / dj - k0
            e1 = (c1 - site[j, 1]) / dj - k1
            e2 = (c2 - site[j, 2]) / dj - k2
            slack = _lo(slack, r * math.sqrt(e0 * e0 + e1 * e1 + e2 * e2) + curve)
        if g[s] - best_g <= slack + MARGIN:
            cand[dst, m] = j
            m += 1
    return m


@numba.njit(cache=True, inline="always")
def _fill_small(pts, a, box, t, site, cand, n, g, vals, out, v0, u0) -> None:
    """Exact values of the small tile at pixel (u0, v0) (points pts[:, a:a + PER_SMALL], box
    box[t]) into out, given the sites cand[2, :n] that may be lowest in its mid tile."""
    c0, c1, c2, r = _sphere(box, t)
    if r < 0:
        return
    m = _prune(c0, c1, c2, r, site, cand, 2, n, 3, g)
    if m == 0:
        return
    k = cand[3, 0]
    qk0, qk1, qk2, dk = site[k, 0], site[k, 1], site[k, 2], site[k, 3]
    top = -math.inf
    for i in range(PER_SMALL):
        e0, e1, e2 = pts[0, a + i] - qk0, pts[1, a + i] - qk1, pts[2, a + i] - qk2
        val = dk + math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        vals[i] = val
        if val > top:  # false for nan
            top = val
    for s in range(1, m):
        j = cand[3, s]
        if site[j, 3] > top + MARGIN or _cone(c0, c1, c2, site, j) - r > top + MARGIN:
            continue
        qj0, qj1, qj2, dj = site[j, 0], site[j, 1], site[j, 2], site[j, 3]
        for i in range(PER_SMALL):
            e0, e1, e2 = pts[0, a + i] - qj0, pts[1, a + i] - qj1, pts[2, a + i] - qj2
            val = dj + math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
            if val < vals[i]:  # false for nan
                vals[i] = val
    for i in range(PER_SMALL):
        if vals[i] < math.inf:  # false for nan (no depth, beyond the border)
            out[v0 + i // SMALL, u0 + i % SMALL] = vals[i]


@numba.njit(cache=True, inline="always")
def _small_origin(bv, bu, t):
    """Pixel (v, u) of small tile t (0..15: mid tile t // 4, then its quarter t % 4, both in
    2 x 2 raster order) of the big tile at (bv, bu)."""
    k, s = t // 4, t % 4
    return bv + (k // 2) * MID + (s // 2) * SMALL, bu + (k % 2) * MID + (s % 2) * SMALL


@numba.njit(cache=True)
def _envelope(depth, rx, ry, site, out) -> None:
    """out = the lower envelope of the cones of site (n, 4) = (q0, q1, q2, d) on the pixels
    with depth (out is inf on entry)."""
    n = site.shape[0]
    if n == 0:
        return
    h, w = depth.shape
    pts = np.empty((3, PER_BIG))  # the points of one big tile
    cand = np.empty((4, n), np.int64)  # all sites, then survivors per level
    cand[0] = np.arange(n)
    g = np.empty(n)
    box = np.empty((BIG_BOX + 1, 6))
    vals = np.empty(PER_SMALL)
    for bv in range(0, h, BIG):
        for bu in range(0, w, BIG):
            for t in range(16):
                v0, u0 = _small_origin(bv, bu, t)
                _points_box(depth, rx, ry, v0, u0, pts, t * PER_SMALL, box, t)
            for k in range(4):
                _union(box, 4 * k, 4 * k + 4, MID_BOX + k)
            _union(box, MID_BOX, MID_BOX + 4, BIG_BOX)
            c0, c1, c2, r = _sphere(box, BIG_BOX)
            if r < 0:
                continue
            nb = _prune(c0, c1, c2, r, site, cand, 0, n, 1, g)
            for k in range(4):
                c0, c1, c2, r = _sphere(box, MID_BOX + k)
                if r < 0:
                    continue
                nm = _prune(c0, c1, c2, r, site, cand, 1, nb, 2, g)
                for t in range(4 * k, 4 * k + 4):
                    v0, u0 = _small_origin(bv, bu, t)
                    _fill_small(pts, t * PER_SMALL, box, t, site, cand, nm, g, vals, out, v0, u0)


@numba.njit(cache=True)
def fill_frame(depth, rx, ry, obs, q, d, order, out) -> None:
    """The costmap of one frame: out[v, u] = min_j (|P(u, v) - q_j| + d_j) for pixels with
    depth (> 0, finite), inf elsewhere, over the observations j (pixels obs (S, 2) as (u, v),
    points q (S, 3), costs d (S,), `order` = argsort(d)) whose pixel has depth and whose cost
    is finite; then every observation pixel with depth gets its own cost. rx[u] = (u - cx) /
    fx and ry[v] = (v - cy) / fy: the rays of the intrinsics."""
    out[:] = math.inf
    has = np.empty(len(d), np.bool_)
    cost = np.empty(len(d))
    for j in range(len(d)):
        zz = depth[obs[j, 1], obs[j, 0]]
        has[j] = zz > 0 and zz < math.inf
        cost[j] = d[j] if has[j] else math.inf
    keep = undominated(q, cost, order)
    site = np.empty((len(keep), 4))
    for i in range(len(keep)):
        j = keep[i]
        site[i, 0], site[i, 1], site[i, 2], site[i, 3] = q[j, 0], q[j, 1], q[j, 2], cost[j]
    _envelope(depth, rx, ry, site, out)
    for j in range(len(d)):
        if has[j]:
            out[obs[j, 1], obs[j, 0]] = d[j]


@numba.njit(cache=True)
def fill_frames(depth, rx, ry, frame_start, obs, q, d, order, out) -> None:
    """`fill_frame` for every frame f of depth (F, H, W), its observations being rows
    frame_start[f]:frame_start[f + 1] of obs, q and d; order[frame_start[f]:...] are those
    rows (0-based within the frame) by increasing d."""
    for f in range(depth.shape[0]):
        a, b = frame_start[f], frame_start[f + 1]
        fill_frame(depth[f], rx, ry, obs[a:b], q[a:b], d[a:b], order[a:b], out[f])

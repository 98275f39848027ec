"""Lower envelope of cones over images: value(p) = min_j (|p - q_j| + d_j), exactly.

This is the costmap fill rule. Pixels are stored tile by tile, (F, T, K, 3) camera-frame points
(K = tile x tile pixels in Morton order, so every quarter, sixteenth, ... of a tile is a
contiguous run; nan where there is no depth), and every tile and sub-tile has a bounding sphere
(centre c, radius r). Each frame has its own sites (q_j, d_j). With g_j = |c - q_j| + d_j and
u_j the unit vector from q_j to c, for every pixel p = c + e of a (sub-)tile (|e| <= r)

    g_j + e.u_j  <=  |p - q_j| + d_j  <=  g_j + e.u_j + r^2 / (2 (|c - q_j| - r))

(convexity of the norm; its curvature when |c - q_j| > r). So with k the site lowest at the
centre, site j can be below k somewhere in the tile only if

    g_j - g_k <= min(2 r, r |u_j - u_k| + r^2 / (2 (|c - q_k| - r))),

so far sites in nearly the same direction are told apart on big tiles too. Tiles keep only the
candidates that pass; a tile left with more than LEAF_CANDIDATES is split into its four
quarters, each pruned again from its parent's candidates, down to 2 x 2 pixels; then every pixel
is evaluated against its candidates. All work is vectorised over buckets of tiles with similar
candidate counts (and of frames with similar site counts). Bounds carry a margin against
rounding and values are float64, so the result equals brute force.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

BOUND_MARGIN = 1e-6  # metres of slack in every pruning bound, against rounding
LEAF_CANDIDATES = 4  # a (sub-)tile with at most this many candidates is evaluated, not split
_CHUNK = 1 << 21  # elements per vectorised step


def morton_order(tile: int) -> np.ndarray:
    """(K,) raster index (dy * tile + dx) of each Morton slot of a tile (tile a power of 2)."""
    k = np.arange(tile * tile)
    dx = np.zeros_like(k)
    dy = np.zeros_like(k)
    for bit in range(int(np.log2(tile))):
        dx |= ((k >> (2 * bit)) & 1) << bit
        dy |= ((k >> (2 * bit + 1)) & 1) << bit
    return dy * tile + dx


@dataclass
class Tiles:
    """Pixels of F images in tile-major Morton layout, with bounding spheres of every tile and
    sub-tile: centres[l] (F, T, 4**l, 3), radii[l] (F, T, 4**l) (-inf when empty)."""

    points: np.ndarray  # (F, T, K, 3) float32, nan = no depth (or outside the image)
    centres: list[np.ndarray]
    radii: list[np.ndarray]
    tile: int
    height: int
    width: int

    @classmethod
    def from_points(cls, pts: np.ndarray, tile: int) -> Tiles:
        """From (F, H, W, 3) camera-frame points (nan = no depth); tile a power of 2 >= 2."""
        if tile < 2 or tile & (tile - 1):
            raise ValueError(f"tile must be a power of 2 >= 2, got {tile}")
        n, h, w, _ = pts.shape
        ty, tx = -(-h // tile), -(-w // tile)
        pad = np.full((n, ty * tile, tx * tile, 3), np.nan, np.float32)
        pad[:, :h, :w] = pts
        tiled = pad.reshape(n, ty, tile, tx, tile, 3).transpose(0, 1, 3, 2, 4, 5)
        tiled = tiled.reshape(n, ty * tx, tile * tile, 3)[:, :, morton_order(tile)]
        tiled = np.ascontiguousarray(tiled)
        levels = int(np.log2(tile))  # levels 0 .. levels-1: tile side down to 2 pixels
        # Boxes of the 2 x 2 sub-tiles from the pixels, coarser ones from their quarters.
        quads = tiled.reshape(n, ty * tx, 4 ** (levels - 1), 4, 3)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            lo = np.nanmin(quads, axis=3)
            hi = np.nanmax(quads, axis=3)
        los, his = [lo], [hi]
        for _ in range(levels - 1):
            lo = np.fmin.reduce(lo.reshape(n, ty * tx, -1, 4, 3), axis=3)
            hi = np.fmax.reduce(hi.reshape(n, ty * tx, -1, 4, 3), axis=3)
            los.insert(0, lo)
            his.insert(0, hi)
        centres, radii = [], []
        for lo, hi in zip(los, his, strict=True):
            c, r = _sphere_of_box(lo.astype(np.float64), hi.astype(np.float64))
            centres.append(c)
            radii.append(r)
        return cls(tiled, centres, radii, tile, h, w)

    @property
    def num_frames(self) -> int:
        return self.points.shape[0]

    def subset(self, frames: np.ndarray) -> Tiles:
        """The tiles of some frames only (copies)."""
        return Tiles(
            self.points[frames],
            [c[frames] for c in self.centres],
            [r[frames] for r in self.radii],
            self.tile,
            self.height,
            self.width,
        )

    @property
    def levels(self) -> int:
        return len(self.radii)

    def index(self, frames: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Flat indices into (F, T, K) value arrays of pixels (u, v) of the given frames."""
        u, v = np.asarray(u, np.int64), np.asarray(v, np.int64)
        tx = -(-self.width // self.tile)
        t = (v // self.tile) * tx + u // self.tile
        slot = np.argsort(morton_order(self.tile))[(v % self.tile) * self.tile + u % self.tile]
        n_t, n_k = self.points.shape[1], self.points.shape[2]
        return (np.asarray(frames, np.int64) * n_t + t) * n_k + slot

    def new_values(self) -> np.ndarray:
        """(F, T, K) float64 start values: +inf on pixels with depth, -inf elsewhere (so tile
        maxima see valid pixels only; `to_images` turns them back into +inf)."""
        return np.where(np.isnan(self.points[..., 2]), -np.inf, np.inf)

    def to_images(self, values: np.ndarray) -> np.ndarray:
        """(F', T, K) tile values to (F', H, W) float32 images, inf where there is no depth."""
        values = np.where(values == -np.inf, np.inf, values).astype(np.float32)
        n = values.shape[0]
        ty, tx, s = -(-self.height // self.tile), -(-self.width // self.tile), self.tile
        raster = np.empty_like(values)
        raster[:, :, morton_order(s)] = values
        img = raster.reshape(n, ty, tx, s, s).transpose(0, 1, 3, 2, 4).reshape(n, ty * s, tx * s)
        return img[:, : self.height, : self.width]


def _sphere_of_box(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre and radius (half diagonal, padded for float32 points) of boxes; empty boxes
    (nan) get radius -inf."""
    centre = (lo + hi) / 2
    radius = np.linalg.norm(hi - lo, axis=-1) / 2
    empty = ~np.isfinite(radius)
    centre[empty] = 0.0
    scale = np.abs(centre).max(axis=-1)
    radius = np.where(empty, -np.inf, radius + 1e-6 * (1 + scale))
    return centre, radius


def envelope(
    tiles: Tiles, frames: np.ndarray, site_q: np.ndarray, site_d: np.ndarray
) -> np.ndarray:
    """(len(frames), T, K) float64 envelope of the listed frames' sites: site_q (F', S, 3),
    site_d (F', S), one row per listed frame, padded with d = inf. Pixels without depth (and
    all pixels of a frame without finite sites) get inf."""
    frames = np.asarray(frames, np.int64)
    n_t, n_k = tiles.points.shape[1], tiles.points.shape[2]
    out = np.full((len(frames), n_t, n_k), np.inf)
    site_d = np.asarray(site_d, np.float64)
    order = np.argsort(site_d, axis=1, kind="stable")
    site_d = np.take_along_axis(site_d, order, axis=1)
    site_q = np.take_along_axis(np.asarray(site_q, np.float64), order[..., None], axis=1)
    count = np.isfinite(site_d).sum(axis=1)
    # Frames in buckets of similar site counts, so that padding stays small.
    lower, cap = 0, 1
    while lower < site_d.shape[1]:
        rows = np.flatnonzero((count > lower) & (count <= cap))
        lower, cap = cap, cap * 2
        if len(rows) == 0:
            continue
        width = int(count[rows].max())
        step = max(1, _CHUNK // (n_t * max(width, n_k)))
        for a in range(0, len(rows), step):
            r = rows[a : a + step]
            vals = out[r]
            _frames_envelope(tiles, vals, frames[r], site_q[r, :width], site_d[r, :width])
            out[r] = vals
    return out


def _frames_envelope(tiles: Tiles, vals, frames, site_q, site_d) -> None:
    n_f, s = site_d.shape
    n_t = tiles.points.shape[1]
    row = np.repeat(np.arange(n_f), n_t)
    t = np.tile(np.arange(n_t), n_f)
    ctx = (tiles, vals, frames, site_q, site_d)
    # Level 0 with all sites: dense per frame, no gathers.
    r = tiles.radii[0][frames, :, 0].reshape(-1, 1)
    diff = tiles.centres[0][frames, :, 0][:, :, None, :] - site_q[:, None, :, :]  # (F', T, S, 3)
    d = np.broadcast_to(site_d[:, None, :], (n_f, n_t, s)).reshape(-1, s)
    cand = _keep(diff.reshape(-1, s, 3), d, r, np.broadcast_to(np.arange(s), (n_f * n_t, s)))
    live = r[:, 0] >= 0
    _descend(ctx, 0, row[live], t[live], np.zeros(int(live.sum()), np.int64), cand[live], True)


def _descend(ctx, lev, row, t, sub, cand, pruned: bool = False) -> None:
    """Prune the candidates of (sub-)tiles at level `lev`; evaluate the tiles left with few,
    split the others into quarters."""
    tiles = ctx[0]
    if not pruned:
        cand = _prune(ctx, lev, row, t, sub, cand)
    count = (cand >= 0).sum(axis=1)
    last = lev == tiles.levels - 1
    top = int(count.max()) if len(count) else 0
    lower, cap = 0, 1
    while lower < top:
        sel = np.flatnonzero((count > lower) & (count <= cap))
        if len(sel):
            if cap <= LEAF_CANDIDATES or last:
                _evaluate(ctx, lev, row[sel], t[sel], sub[sel], cand[sel, :cap])
            else:
                # Quarters in Morton order are sub-tiles 4 s .. 4 s + 3 of the next level.
                n = len(sel)
                _descend(
                    ctx,
                    lev + 1,
                    np.repeat(row[sel], 4),
                    np.repeat(t[sel], 4),
                    np.repeat(sub[sel], 4) * 4 + np.tile(np.arange(4), n),
                    np.repeat(cand[sel, :cap], 4, axis=0),
                )
        lower, cap = cap, cap * 2


def _prune(ctx, lev, row, t, sub, cand) -> np.ndarray:
    """Candidates of each (sub-)tile that can be lowest somewhere in it, kept ones first;
    -1 = dropped."""
    tiles, _, frames, site_q, site_d = ctx
    f = frames[row]
    c = tiles.centres[lev][f, t, sub]
    r = tiles.radii[lev][f, t, sub][:, None]
    ok = cand >= 0
    ci = np.maximum(cand, 0)
    diff = c[:, None, :] - site_q[row[:, None], ci]
    d = np.where(ok, site_d[row[:, None], ci], np.inf)
    return _keep(diff, d, r, ci)


def _keep(diff: np.ndarray, d: np.ndarray, r: np.ndarray, ci: np.ndarray) -> np.ndarray:
    """The bound test of the module docstring for tiles (rows) and their candidate sites
    (columns): diff = centre - q, d = site distances (inf = none), r = (G, 1) radii."""
    dist = np.sqrt(np.einsum("gsk,gsk->gs", diff, diff))
    g = dist + d
    best = np.argmin(g, axis=1)
    rows = np.arange(len(g))
    gk = g[rows, best][:, None]
    dk = dist[rows, best][:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        # |u_j - u_k| = sqrt(2 - 2 u_j.u_k)
        dot = np.einsum("gsk,gk->gs", diff, diff[rows, best]) / (dist * dk)
        spread = np.sqrt(np.maximum(0.0, 2.0 - 2.0 * dot))
        curve = np.where(dk > r, r * r / (2 * (dk - r)), np.inf)
        slack = np.minimum(2 * r, np.where(dist > 0, r * spread + curve, np.inf))
    keep = (g - gk <= slack + BOUND_MARGIN) & np.isfinite(g)
    keep[rows, best] = np.isfinite(gk[:, 0])
    width = max(1, int(keep.sum(axis=1).max()))
    idx = np.argsort(~keep, axis=1, kind="stable")[:, :width]  # kept ones first
    return np.where(np.take_along_axis(keep, idx, 1), np.take_along_axis(ci, idx, 1), -1)


def _evaluate(ctx, lev, row, t, sub, cand) -> None:
    """vals = min(vals, min over candidates of |p - q| + d) on the pixels of the sub-tiles."""
    tiles, vals, frames, site_q, site_d = ctx
    n_f, n_t, n_k = vals.shape
    m = n_k // 4**lev
    pts = tiles.points.reshape(tiles.points.shape[0], n_t, -1, m, 3)
    view = vals.reshape(n_f, n_t, -1, m)
    cap = cand.shape[1]
    step = max(1, _CHUNK // (cap * m * 3))
    for a in range(0, len(row), step):
        rr, tt, ss, cc = row[a : a + step], t[a : a + step], sub[a : a + step], cand[a : a + step]
        ok = cc >= 0
        ci = np.maximum(cc, 0)
        q = site_q[rr[:, None], ci]  # (g, cap, 3)
        dd = np.where(ok, site_d[rr[:, None], ci], np.inf)
        p = pts[frames[rr], tt, ss].astype(np.float64)  # (g, m, 3)
        if cap == 1:
            diff = p - q
            val = np.sqrt(np.einsum("gpk,gpk->gp", diff, diff)) + dd
        else:
            diff = p[:, :, None, :] - q[:, None, :, :]
            val = (np.sqrt(np.einsum("gpck,gpck->gpc", diff, diff)) + dd[:, None, :]).min(axis=2)
        # nan (no depth) never wins; fmin keeps the other value.
        view[rr, tt, ss] = np.fmin(view[rr, tt, ss], val)

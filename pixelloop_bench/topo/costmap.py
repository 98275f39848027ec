"""Dense costmaps: every pixel with sensor depth gets min_j (|P(p) - P(j)| + d_j) over the
observations j of its frame (P = camera-frame 3-D point, d_j = the observation's distance to the
goal); observation pixels keep their own d_j; pixels without depth get inf.

Exact and fast because most observations are *dominated*: j is dominated by k when
d_k + |P(j) - P(k)| <= d_j; k is then at least as good as j at every point, so j can be left
out. Graph distances grow along a frame's spanning tree faster than straight lines, so only a
few tens of a frame's thousands of observations are not dominated (the *sites*). The fill

1. seeds each frame with a few observations: the lowest-distance one of every 32 x 32 pixel
   block and the frame's 16 lowest, less those dominated by another seed;
2. computes the envelope of the seeds at every observation: against the three seeds lowest at
   the observation's block centroid (an upper bound), and against all seeds only where that
   bound is below d_j;
3. tracks the observations still below the envelope by more than 1e-6 m (the violators): adds
   the lowest violator of every block as a site (pairwise pruned), lowers the violators'
   envelope with the new sites by brute force, and repeats until there are none (the lowest
   violator of a frame is never dominated, so every round makes progress);
4. computes the lower envelope of the final sites over all pixels (`envelope.envelope`, pruned
   per tile and quarter-tile).

Every left-out observation is then dominated by a site (up to the 1e-6 m tolerance), so the
result is the envelope of all observations; tests compare it with brute force. The same code
fills query costmaps from a live image's matched pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pixelloop_bench.sim.camera import Intrinsics, backproject
from pixelloop_bench.topo.envelope import Tiles, envelope

TILE_FRACTION = 20  # tile side ~ image width / 20 (8 px at 160x120, 16 px at 320x240)
BLOCK = 32  # pixels per block side for seeding and for choosing new sites
SEEDS = 16  # lowest-distance observations per frame added to the block seeds
TOLERANCE = 1e-6  # metres: an observation this little below the envelope counts as dominated
MAX_ROUNDS = 100_000


def default_tile(width: int) -> int:
    """Tile side for the envelope's pruning: a power of 2 near width / 20 (measured best)."""
    return int(2 ** max(1, round(np.log2(max(2.0, width / TILE_FRACTION)))))


def tiles_from_depth(depth: np.ndarray, intr: Intrinsics, tile: int | None = None) -> Tiles:
    """Tiles of (F, H, W) or (H, W) sensor depth (nan or <= 0 = no depth)."""
    tile = tile or default_tile(intr.width)
    depth = np.asarray(depth)
    if depth.ndim == 2:
        depth = depth[None]
    pts = np.stack([backproject(d, intr) for d in depth]).astype(np.float32)
    return Tiles.from_points(pts, tile)


def block_ids(pixels: np.ndarray, width: int, block: int = BLOCK) -> np.ndarray:
    """Block index of pixels (u, v) within their image."""
    return (pixels[:, 1] // block) * (-(-width // block)) + pixels[:, 0] // block


@dataclass
class ObsLayout:
    """Goal-independent layout of the observations of a set of frames for `fill`: where each
    one sits in the tile values, and its 32 x 32 pixel block (blocks seed the fill)."""

    frame: np.ndarray  # (O,) int64
    pixel: np.ndarray  # (O, 2) int64
    point: np.ndarray  # (O, 3) float64
    index: np.ndarray  # (O,) flat index into the (F, T, K) values
    has_depth: np.ndarray  # (O,) bool: the pixel has depth in the tiles
    block: np.ndarray  # (O,) block of each observation (numbered over all frames)
    perm: np.ndarray  # (O,) observations sorted by block
    block_start: np.ndarray  # (B + 1,) into perm
    centroid: np.ndarray  # (B, 3) mean point of each block
    block_frame: np.ndarray  # (B,) frame of each block
    frame_perm: np.ndarray  # (O,) observations sorted by frame
    frame_start: np.ndarray  # (F + 1,) into frame_perm

    @classmethod
    def build(cls, tiles: Tiles, frame, pixel, point) -> ObsLayout:
        frame = np.asarray(frame, np.int64)
        pixel = np.asarray(pixel, np.int64).reshape(-1, 2)
        point = np.asarray(point, np.float64).reshape(-1, 3)
        index = tiles.index(frame, pixel[:, 0], pixel[:, 1])
        has_depth = ~np.isnan(tiles.points.reshape(-1, 3)[index, 2]) if len(index) else index > 0
        nb = -(-tiles.height // BLOCK) * -(-tiles.width // BLOCK)
        key = frame * nb + block_ids(pixel, tiles.width)
        blocks, block = np.unique(key, return_inverse=True)
        perm = np.argsort(block, kind="stable")
        counts = np.bincount(block, minlength=len(blocks))
        start = np.concatenate([[0], np.cumsum(counts)])
        sums = [np.bincount(block, point[:, k], len(blocks)) for k in range(3)]
        centroid = np.stack(sums, 1).astype(np.float64).reshape(-1, 3)
        centroid /= np.maximum(counts, 1)[:, None]
        frame_perm = np.argsort(frame, kind="stable")
        frame_start = np.searchsorted(frame[frame_perm], np.arange(tiles.num_frames + 1))
        return cls(
            frame,
            pixel,
            point,
            index,
            has_depth,
            block,
            perm,
            start,
            centroid,
            blocks // nb,
            frame_perm,
            frame_start,
        )


def fill(
    tiles: Tiles,
    layout: ObsLayout,
    obs_d: np.ndarray,
    extra: tuple[int, tuple[int, int], np.ndarray] | None = None,
) -> np.ndarray:
    """(F, T, K) tile values of the costmaps of all frames of `tiles` from the observations of
    `layout` and their distances, plus optionally one extra site (frame, pixel, point) with
    cost 0 (a goal); pass them to `tiles.to_images`."""
    values = tiles.new_values()
    obs_d = np.asarray(obs_d, np.float64)
    lay = layout
    d = np.where(lay.has_depth & np.isfinite(obs_d), obs_d, np.inf)
    f, q = lay.frame, lay.point
    fixed = np.zeros(0, np.int64)
    if extra is not None:
        f = np.append(f, extra[0])
        q = np.vstack([q, np.asarray(extra[2], np.float64)[None]])
        d = np.append(d, 0.0)
        fixed = np.array([len(d) - 1])
    if np.isfinite(d).any():
        low = np.concatenate([_block_argmin(lay, d), _lowest(lay, d, SEEDS), fixed])
        seeds = _sites(f, q, d, np.unique(low))
        env = _seed_envelope(lay, f, q, d, seeds)
        picks = _missing_sites(f, q, d, np.append(lay.block, -1)[: len(d)], env)
        sites = _sites(f, q, d, np.union1d(seeds, picks))
        frames, sq, sd, _ = _pad(f, q, d, sites)
        values[frames] = envelope(tiles, frames, sq, sd)
    flat = values.reshape(-1)
    flat[lay.index[lay.has_depth]] = obs_d[lay.has_depth]
    if extra is not None:
        u, v = extra[1]
        flat[tiles.index(np.array([extra[0]]), np.array([u]), np.array([v]))] = 0.0
    return values


def _block_argmin(lay: ObsLayout, d: np.ndarray) -> np.ndarray:
    """The observation of lowest finite d of every block (ties: first in block order)."""
    dp = d[: len(lay.perm)][lay.perm]
    nonempty = np.diff(lay.block_start) > 0
    low = np.full(len(nonempty), np.inf)
    low[nonempty] = np.minimum.reduceat(dp, lay.block_start[:-1][nonempty])
    hit = np.flatnonzero((dp == low[lay.block[lay.perm]]) & np.isfinite(dp))
    blk = lay.block[lay.perm[hit]]
    first = np.ones(len(hit), bool)
    first[1:] = blk[1:] != blk[:-1]
    return lay.perm[hit[first]]


def _lowest(lay: ObsLayout, d: np.ndarray, k: int) -> np.ndarray:
    """The k lowest finite d of every frame."""
    counts = np.diff(lay.frame_start)
    width = int(counts.max()) if len(counts) else 0
    if width == 0:
        return np.zeros(0, np.int64)
    rows = np.repeat(np.arange(len(counts)), counts)
    cols = np.arange(len(lay.frame_perm)) - np.repeat(lay.frame_start[:-1], counts)
    mat = np.full((len(counts), width), np.inf)
    mat[rows, cols] = d[: len(lay.frame_perm)][lay.frame_perm]
    kk = min(k, width)
    part = np.argpartition(mat, kk - 1, axis=1)[:, :kk] if kk < width else np.argsort(mat, 1)
    ok = np.isfinite(np.take_along_axis(mat, part, 1))
    return lay.frame_perm[(lay.frame_start[:-1][:, None] + part)[ok]]


def _seed_envelope(lay: ObsLayout, f, q, d: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """The envelope of the seeds at every observation with finite d, wherever it may undercut
    d (elsewhere some value >= it that is <= d + TOLERANCE): observations are first checked
    against the few seeds lowest at their block's centroid, only the rest against all seeds."""
    frames, sq, sd, _ = _pad(f, q, d, seeds)
    env = np.full(len(d), np.inf)
    live = np.flatnonzero(np.isfinite(d[: len(lay.frame)]))
    brow = np.searchsorted(frames, lay.block_frame)
    brow = np.minimum(brow, len(frames) - 1)
    diff = lay.centroid[:, None, :] - sq[brow]
    g = np.sqrt(np.einsum("bsk,bsk->bs", diff, diff)) + sd[brow]
    top = min(3, g.shape[1])
    near = np.argpartition(g, top - 1, axis=1)[:, :top] if top < g.shape[1] else np.argsort(g, 1)
    blk = lay.block[live]
    row = brow[blk]
    diff = q[live, None, :] - sq[row[:, None], near[blk]]
    via = np.sqrt(np.einsum("nsk,nsk->ns", diff, diff)) + sd[row[:, None], near[blk]]
    env[live] = via.min(axis=1)
    check = live[d[live] < env[live] - TOLERANCE]
    step = 1 << 16
    for a in range(0, len(check), step):
        c = check[a : a + step]
        r = brow[lay.block[c]]
        diff = q[c, None, :] - sq[r]
        env[c] = np.minimum(env[c], (np.sqrt(np.einsum("nsk,nsk->ns", diff, diff)) + sd[r]).min(1))
    return env


def _missing_sites(f, q, d, b, env: np.ndarray) -> np.ndarray:
    """Observations to add as sites so that all others are dominated, given the envelope
    `env` of the current sites at every observation. Only the violators (d < env) are
    tracked: the envelope only goes down, so the others never become violators again."""
    env = env.copy()
    viol = np.flatnonzero(d < env - TOLERANCE)
    picked = []
    for _ in range(MAX_ROUNDS):
        if len(viol) == 0:
            break
        pick = _sites(f, q, d, viol[_block_minima(f[viol], b[viol], d[viol])])
        picked.append(pick)
        frames, sq, sd, _ = _pad(f, q, d, pick)
        row = np.searchsorted(frames, f[viol])
        diff = q[viol, None, :] - sq[row]
        via = (np.sqrt(np.einsum("nsk,nsk->ns", diff, diff)) + sd[row]).min(axis=1)
        env[viol] = np.minimum(env[viol], via)
        viol = viol[d[viol] < env[viol] - TOLERANCE]
    else:  # not expected: the lowest violator of a frame is never dominated
        raise RuntimeError("costmap fill did not converge")
    return np.concatenate(picked) if picked else np.zeros(0, np.int64)


def _sites(f: np.ndarray, q: np.ndarray, d: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """The observations of `idx` not dominated by another of `idx` in the same frame."""
    frames, sq, sd, slot = _pad(f, q, d, idx)
    count = (slot >= 0).sum(axis=1)
    keep = []
    lower, cap = 0, 1
    while lower < sd.shape[1]:  # rows in buckets of similar counts: little padding
        rows = np.flatnonzero((count > lower) & (count <= cap))
        if len(rows):
            mask = _undominated(sq[rows, :cap], sd[rows, :cap])
            keep.append(slot[rows, :cap][mask])
        lower, cap = cap, cap * 2
    return np.sort(np.concatenate(keep)) if keep else np.zeros(0, np.int64)


def _block_minima(frame: np.ndarray, block: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Indices of the lowest d of every (frame, block) (ties: lowest index)."""
    order = np.lexsort((d, block, frame))
    key_f, key_b = frame[order], block[order]
    first = np.ones(len(order), bool)
    first[1:] = (key_f[1:] != key_f[:-1]) | (key_b[1:] != key_b[:-1])
    return order[first]


def _pad(f: np.ndarray, q: np.ndarray, d: np.ndarray, idx: np.ndarray):
    """Sites idx grouped by frame: frames present, (F', S, 3) points, (F', S) distances
    (padding: inf) and (F', S) indices (padding: -1), lowest d first in each row."""
    idx = np.asarray(idx, np.int64)
    idx = idx[np.lexsort((d[idx], f[idx]))]
    frames, slot, counts = np.unique(f[idx], return_inverse=True, return_counts=True)
    col = np.arange(len(idx)) - np.repeat(np.cumsum(counts) - counts, counts)
    width = int(counts.max()) if len(counts) else 0
    sq = np.zeros((len(frames), width, 3))
    sd = np.full((len(frames), width), np.inf)
    si = np.full((len(frames), width), -1, np.int64)
    sq[slot, col] = q[idx]
    sd[slot, col] = d[idx]
    si[slot, col] = idx
    return frames, sq, sd, si


def _undominated(sq: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """(F', S) mask of the sites not dominated by another site of their row
    (d_k + |q_j - q_k| < d_j, exact ties to the lower slot); padding is never kept."""
    s = sd.shape[1]
    keep = np.isfinite(sd)
    idx = np.arange(s)
    for j0 in range(0, s, 128):  # bounded memory for many sites
        j = idx[j0 : j0 + 128]
        diff = sq[:, j, None, :] - sq[:, None, :, :]
        via = np.sqrt(np.einsum("fjkc,fjkc->fjk", diff, diff)) + sd[:, None, :]
        dj = sd[:, j, None]
        dom = (via < dj) | ((via == dj) & (idx[None, None, :] < j[None, :, None]))
        dom[:, np.arange(len(j)), j] = False
        keep[:, j] &= ~dom.any(axis=2)
    return keep


def brute_force(
    depth: np.ndarray, intr: Intrinsics, pixels: np.ndarray, d: np.ndarray
) -> np.ndarray:
    """Reference fill of one frame in O(pixels x observations), for tests."""
    pts = backproject(depth, intr)
    pixels = np.asarray(pixels, np.int64)
    d = np.asarray(d, np.float64)
    q = pts[pixels[:, 1], pixels[:, 0]]
    use = np.isfinite(d) & np.isfinite(q[:, 2])
    flat = pts.reshape(-1, 3)
    out = np.full(len(flat), np.inf)
    valid = np.isfinite(flat[:, 2])
    if use.any():
        for s in range(0, len(flat), 2048):
            e = np.linalg.norm(flat[s : s + 2048, None, :] - q[None, use], axis=2)
            out[s : s + 2048] = (e + d[use][None]).min(axis=1)
    out[~valid] = np.inf
    out = out.reshape(depth.shape)
    has = np.isfinite(q[:, 2])
    out[pixels[has, 1], pixels[has, 0]] = d[has]
    return out

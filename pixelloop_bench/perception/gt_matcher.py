"""Ground-truth pixel correspondences from rendered depth and camera poses (matcher "gt").

For a pair (a, b): every pixel of a with rendered depth in [min_depth, max_depth] is
back-projected, moved into b's camera frame and projected. A candidate match is kept when

* it lands inside b, within ``max_reproj`` pixels (Euclidean, strictly) of the centre of the
  pixel it is rounded to, so the claimed pixel of b sees the point to within half a pixel;
* it is visible in b (occlusion test): b's rendered surface at the sub-pixel projection,
  interpolated bilinearly in inverse depth over the four surrounding pixels (exact on planes,
  where 1/z is affine in (u, v)), agrees with the point's depth in b within
  ``depth_atol + depth_rtol * z``; all four pixels need valid depth, so matches straddling a
  depth edge are dropped. The surface is interpolated rather than read at the rounded pixel
  because on a floor seen at a grazing angle half a pixel is tens of centimetres of depth.

Where several pixels of a land on the same pixel of b, the one projecting closest to its centre
is kept (ties: lowest raster index in a), so pixels are unique on both sides. The candidates are
then thinned by farthest-point sampling in a's image plane (Euclidean pixel distance, first
point the candidate nearest the image centre, ties to the lowest raster index) to
``round(density * width * height)`` matches: 1,000 per pair at 320x240, 250 at 160x120, the
density of the paper's matcher. Deterministic; confidences are 1.
"""

from __future__ import annotations

import math

import numpy as np

from pixelloop_bench.perception.types import Matches, View
from pixelloop_bench.sim.camera import Intrinsics, backproject, project

DEFAULT_DENSITY = 1000 / (320 * 240)  # matches per pixel of view a


def viewing_angle(pose_a: np.ndarray, pose_b: np.ndarray) -> float:
    """Angle in degrees between the optical axes (camera z) of two camera-to-world poses."""
    a, b = pose_a[:3, 2], pose_b[:3, 2]
    return math.degrees(math.atan2(float(np.linalg.norm(np.cross(a, b))), float(a @ b)))


class GTMatcher:
    """Exact correspondences from View.pose and View.gt_depth (ground-truth backend)."""

    name = "gt"

    def __init__(
        self,
        density: float = DEFAULT_DENSITY,
        min_depth: float = 0.1,
        max_depth: float = 10.0,
        max_reproj: float = 0.5,
        depth_atol: float = 0.01,
        depth_rtol: float = 0.01,
        max_baseline: float | None = None,
        max_turn: float | None = None,
    ) -> None:
        if not density > 0:
            raise ValueError(f"density must be > 0, got {density!r}")
        if not 0 < min_depth < max_depth:
            raise ValueError(f"need 0 < min_depth < max_depth, got {min_depth}, {max_depth}")
        if not 0 < max_reproj <= 0.5:
            raise ValueError(f"max_reproj must be in (0, 0.5], got {max_reproj!r}")
        self.density = float(density)
        self.min_depth = float(min_depth)
        self.max_depth = float(max_depth)
        self.max_reproj = float(max_reproj)
        self.depth_atol = float(depth_atol)
        self.depth_rtol = float(depth_rtol)
        # a diagnostic: no matches between cameras further apart than this (metres), to
        # measure what the reach of a matcher is worth
        if max_baseline is not None and not max_baseline > 0:
            raise ValueError(f"max_baseline must be > 0 or None, got {max_baseline!r}")
        self.max_baseline = None if max_baseline is None else float(max_baseline)
        # a diagnostic: no matches between cameras whose viewing directions differ by more
        # than this (degrees); exact matches between cameras facing each other are something
        # no image matcher makes
        if max_turn is not None and not 0 < max_turn <= 180:
            raise ValueError(f"max_turn must be in (0, 180] degrees or None, got {max_turn!r}")
        self.max_turn = None if max_turn is None else float(max_turn)

    @property
    def params(self) -> dict:
        """Everything that changes the output (for cache keys)."""
        return {
            "density": self.density,
            "min_depth": self.min_depth,
            "max_depth": self.max_depth,
            "max_reproj": self.max_reproj,
            "depth_atol": self.depth_atol,
            "depth_rtol": self.depth_rtol,
            # only when set: the maps cached before it keep their keys
            **({} if self.max_baseline is None else {"max_baseline": self.max_baseline}),
            **({} if self.max_turn is None else {"max_turn": self.max_turn}),
        }

    def max_matches(self, intr: Intrinsics) -> int:
        return max(1, round(self.density * intr.width * intr.height))

    def match(self, a: View, b: View) -> Matches:
        for name, view in (("a", a), ("b", b)):
            if view.pose is None or view.gt_depth is None:
                raise ValueError(
                    f"the gt matcher needs View.pose and View.gt_depth, but view {name} "
                    f"({view.frame_id or 'no id'}) has none; build views with ground_truth=True"
                )
        if self.max_baseline is not None:
            if np.linalg.norm(a.pose[:3, 3] - b.pose[:3, 3]) > self.max_baseline:
                return Matches.empty()
        if self.max_turn is not None and viewing_angle(a.pose, b.pose) > self.max_turn:
            return Matches.empty()
        ia, ib = a.intrinsics, b.intrinsics
        za = a.gt_depth
        ok_a = np.isfinite(za) & (za >= self.min_depth) & (za <= self.max_depth)
        va, ua = np.nonzero(ok_a)
        pts_a = backproject(za, ia)[va, ua]
        a_to_b = np.linalg.inv(b.pose) @ a.pose
        pts_b = pts_a @ np.ascontiguousarray(a_to_b[:3, :3].T) + a_to_b[:3, 3]
        u, v = project(pts_b, ib)
        with np.errstate(invalid="ignore"):
            inside = (u > -0.5) & (u < ib.width - 0.5) & (v > -0.5) & (v < ib.height - 0.5)
        sel = np.flatnonzero(inside)
        u, v, zb = u[sel], v[sel], pts_b[sel, 2]
        ub, vb = np.rint(u).astype(np.intp), np.rint(v).astype(np.intp)
        err = np.hypot(u - ub, v - vb)
        keep = (err < self.max_reproj) & self._visible(b.gt_depth, u, v, zb)
        sel, ub, vb, err = sel[keep], ub[keep], vb[keep], err[keep]
        # Unique pixels of b: the best-centred candidate wins (stable sort keeps raster order).
        flat_b = vb * ib.width + ub
        order = np.lexsort((err, flat_b))
        first = np.ones(len(order), bool)
        first[1:] = flat_b[order[1:]] != flat_b[order[:-1]]
        chosen = np.sort(order[first])
        sel, ub, vb = sel[chosen], ub[chosen], vb[chosen]
        pix_a = np.column_stack([ua[sel], va[sel]])
        pick = farthest_point_sample(pix_a, self.max_matches(ia), (ia.cx, ia.cy), ia)
        pix_a = pix_a[pick].astype(np.int32)
        pix_b = np.column_stack([ub[pick], vb[pick]]).astype(np.int32)
        return Matches(pix_a, pix_b, np.ones(len(pick), np.float32))

    def _visible(self, depth_b: np.ndarray, u: np.ndarray, v: np.ndarray, z: np.ndarray):
        """Whether b's surface at sub-pixel (u, v), interpolated in 1/z, lies at depth z."""
        h, w = depth_b.shape
        uc = np.clip(u, 0.0, w - 1.0)
        vc = np.clip(v, 0.0, h - 1.0)
        u0 = np.minimum(np.floor(uc).astype(np.intp), w - 2)
        v0 = np.minimum(np.floor(vc).astype(np.intp), h - 2)
        fu, fv = uc - u0, vc - v0
        inv = np.full(len(u), 0.0)
        ok = np.ones(len(u), bool)
        for dv, wv in ((0, 1 - fv), (1, fv)):
            for du, wu in ((0, 1 - fu), (1, fu)):
                zz = depth_b[v0 + dv, u0 + du].astype(np.float64)
                valid = np.isfinite(zz) & (zz >= self.min_depth) & (zz <= self.max_depth)
                ok &= valid
                inv += wv * wu * np.where(valid, 1.0 / np.where(valid, zz, 1.0), 0.0)
        with np.errstate(divide="ignore"):
            surf = np.where(ok, 1.0 / np.where(ok, inv, 1.0), np.nan)
        with np.errstate(invalid="ignore"):
            return ok & (np.abs(surf - z) <= self.depth_atol + self.depth_rtol * z)


def farthest_point_sample(
    pixels: np.ndarray, k: int, start: tuple[float, float], intr: Intrinsics
) -> np.ndarray:
    """Indices of up to k of the distinct integer `pixels` (N, 2) chosen greedily, each the one
    farthest (in the image plane) from those already chosen (ties: lowest raster index); the
    first is the pixel nearest `start`. All pixels when N <= k.

    Works on a dense image of squared distances to the chosen set: a new point can only lower
    the values within the current largest distance of it, so only that window is updated, and
    the maximum is found through per-block maxima (only the blocks the window touches change).
    """
    n = len(pixels)
    if n <= k:
        return np.arange(n)
    bs = _FPS_BLOCK
    nby, nbx = -(-intr.height // bs), -(-intr.width // bs)
    h, w = nby * bs, nbx * bs
    owner = np.full((h, w), -1, np.int64)
    owner[pixels[:, 1], pixels[:, 0]] = np.arange(n)
    dist = np.where(owner >= 0, np.float32(np.inf), np.float32(-1.0))
    blocks = dist.reshape(nby, bs, nbx, bs)
    bmax = blocks.max(axis=(1, 3))
    d0 = (pixels[:, 0] - start[0]) ** 2 + (pixels[:, 1] - start[1]) ** 2
    cands = np.flatnonzero(d0 == d0.min())
    idx = int(cands[np.argmin(pixels[cands, 1] * w + pixels[cands, 0])])
    chosen = np.empty(k, np.int64)
    cols = np.arange(w, dtype=np.float32)
    rows = np.arange(h, dtype=np.float32)
    r = w + h
    for m in range(k):
        chosen[m] = idx
        pu, pv = int(pixels[idx, 0]), int(pixels[idx, 1])
        u0, u1 = max(0, pu - r), min(w, pu + r + 1)
        v0, v1 = max(0, pv - r), min(h, pv + r + 1)
        win = dist[v0:v1, u0:u1]
        d2 = (rows[v0:v1, None] - pv) ** 2 + (cols[None, u0:u1] - pu) ** 2
        np.minimum(win, d2, out=win)
        b0, b1 = v0 // bs, -(-v1 // bs)
        c0, c1 = u0 // bs, -(-u1 // bs)
        bmax[b0:b1, c0:c1] = blocks[b0:b1, :, c0:c1, :].max(axis=(1, 3))
        # First maximum in raster order: the first block row/col holding it, then within it.
        top = bmax.max()
        by = int(np.argmax((bmax == top).any(axis=1)))
        strip = dist[by * bs : (by + 1) * bs, :]
        cand = np.argmax(strip == top)
        best = by * bs * w + int(cand)
        r = int(math.ceil(math.sqrt(top)))
        idx = int(owner.flat[best])
    return chosen


_FPS_BLOCK = 8

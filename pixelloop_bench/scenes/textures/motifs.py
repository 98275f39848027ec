"""Jittered half-drop motif grids (dots, diamonds, flowers...) for wallpaper and printed fabric."""

from __future__ import annotations

import numpy as np

from pixelloop_bench.scenes.textures.context import Ctx
from pixelloop_bench.scenes.textures.noise import axis_cells, lookup


def _motif_mask(kind: str, u: np.ndarray, v: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Boolean mask of a wallpaper motif in motif-local texel coordinates (u, v)."""
    rho = np.sqrt(u * u + v * v)
    phi = np.arctan2(v, u)
    if kind == "dots":
        return rho < radius
    if kind == "diamonds":
        return np.abs(u) * 0.7 + np.abs(v) < radius
    if kind == "flowers":
        return rho < radius * (0.55 + 0.45 * np.cos(5.0 * phi))
    if kind == "stars":
        return rho < radius * (0.4 + 0.6 * np.abs(np.cos(2.5 * phi)) ** 3)
    # "leaves": a pointed vesica shape.
    return (u / radius) ** 2 + (v / (0.45 * radius)) ** 2 * (1.0 + np.abs(u / radius)) < 1.0


def motifs(
    ctx: Ctx,
    rng: np.random.Generator,
    kind: str,
    cell: tuple[float, float],
    yshift: np.ndarray,
    size_frac: float = 0.32,
) -> tuple[np.ndarray, np.ndarray]:
    """Half-drop grid of jittered motifs: returns (motif mask, per-motif tone) per texel.

    `cell` is the motif spacing (y, x) in metres and `size_frac` the motif radius relative to
    it; `yshift` is a (1, w) per-column vertical shift in texels (wallpaper rolls hung slightly
    out of register).
    """
    h, w = ctx.h, ctx.w
    sy, sx = ctx.pitch(cell[0]), ctx.pitch(cell[1])
    col, xloc = axis_cells(w, sx, float(rng.random()) * sx, 1)
    ypos = np.arange(h, dtype=np.float64)[:, None] + yshift + np.where(col % 2, sy / 2, 0.0)
    ypos = ypos + float(rng.random()) * sy
    row = np.floor(ypos / sy).astype(np.int32)
    yloc = (ypos - row * sy).astype(np.float32)
    row -= row.min()
    shape = (int(row.max()) + 1, int(col.max()) + 1)
    jx = lookup((rng.normal(0.0, 0.06, shape) * sx).astype(np.float32), row, col)
    jy = lookup((rng.normal(0.0, 0.06, shape) * sy).astype(np.float32), row, col)
    size = lookup(rng.uniform(0.8, 1.15, shape).astype(np.float32), row, col)
    rot = lookup(rng.normal(0.0, 0.25, shape).astype(np.float32), row, col)
    tone = lookup(rng.normal(0.0, 0.08, shape).astype(np.float32), row, col)
    du = xloc - np.float32(sx / 2) - jx
    dv = yloc - np.float32(sy / 2) - jy
    cr, sr = np.cos(rot), np.sin(rot)
    u, v = du * cr - dv * sr, du * sr + dv * cr
    radius = np.float32(size_frac * min(sx, sy)) * size
    return _motif_mask(kind, u, v, radius), tone

"""Ceiling material: suspended acoustic tiles on a T-bar grid, or a stippled plain ceiling."""

from __future__ import annotations

import numpy as np

from pixelloop_bench.scenes.textures.context import Ctx
from pixelloop_bench.scenes.textures.layers import blobs, mottle, specks, wear
from pixelloop_bench.scenes.textures.marks import draw, strokes
from pixelloop_bench.scenes.textures.noise import axis_cells, fbm, lookup, white
from pixelloop_bench.scenes.textures.palette import Palette, rgb, scale_rgb, shade, solid, tint


def ceiling(ctx: Ctx, palette: Palette) -> np.ndarray:
    """Suspended acoustic tiles on a T-bar grid (with lights and vents) or a stippled ceiling."""
    h, w = ctx.h, ctx.w
    rng = ctx.rng("params")
    suspended = bool(rng.random() < 0.65)
    nrng = ctx.rng("surface")
    lum = 1.0 + 0.025 * fbm(nrng, h, w, 1.0, ctx.tx(1.0), gain=0.6) + 0.03 * white(nrng, (h, w))
    img = shade(solid(h, w, palette.base), lum)
    fis = np.zeros((h, w), np.float32)
    lines = strokes(
        nrng,
        ctx.count(nrng, 120.0 if suspended else 40.0, 12.0),
        h,
        w,
        (ctx.tx(0.006), ctx.tx(0.03)),
        segments=3,
        curl=1.0,
    )
    draw(fis, lines, (0.15, 0.45), thickness=1)
    img = tint(img, scale_rgb(palette.detail, 0.8), fis)
    # Fissure clusters / stipple: dark blobs a few centimetres across.
    img = mottle(ctx, img, nrng, 0.045, 0.09, -26.0, palette.detail, 0.2)
    img = specks(ctx, img, nrng, palette.detail, 1.0 / 60.0, (0.1, 0.4))
    if not suspended:  # popcorn stipple
        img = mottle(ctx, img, nrng, 0.06, 0.1, -24.0)
        return wear(ctx, img, palette, 0.8)
    size = ctx.pitch(0.6)
    tw = size * (2.0 if rng.random() < 0.4 else 1.0)
    bar = np.float32(max(1.0, round(ctx.tx(float(rng.uniform(0.015, 0.025))))))
    lrng = ctx.rng("layout")
    row, yl = axis_cells(h, size, float(lrng.random()) * size, 0)
    col, xl = axis_cells(w, tw, float(lrng.random()) * tw, 1)
    shape = (int(row.max()) + 1, int(col.max()) + 1)
    tone = lookup(lrng.normal(0.0, 0.025, shape).astype(np.float32), row, col)
    kind = lookup(lrng.choice(4, size=shape, p=[0.86, 0.06, 0.04, 0.04]), row, col)
    img = shade(img, 1.0 + tone)
    # Light troffers: bright panel with louvre slats; vents: concentric dark squares.
    inset = np.float32(max(1.0, ctx.tx(0.03)))
    inner = (yl > inset) & (yl < size - inset) & (xl > inset) & (xl < tw - inset)
    slat = np.float32(max(2.0, ctx.tx(0.05)))
    louvre = inner & (((xl - inset) % slat) < 1.0)
    img = np.where((kind == 1) & inner, rgb((250, 250, 245)), img)
    img = tint(img, (175, 178, 180), ((kind == 1) & louvre) * np.float32(0.8))
    ring = np.minimum(np.minimum(yl, size - yl), np.minimum(xl, tw - xl))
    vent = (kind == 2) & inner & ((ring // np.float32(max(2.0, ctx.tx(0.04)))) % 2 == 0)
    img = tint(img, scale_rgb(palette.detail, 0.7), vent * np.float32(0.5))
    stained = (kind == 3) & blobs(ctx, nrng, 0.25, 0.4)
    img = tint(img, (150, 120, 70), stained * np.float32(0.3))
    grid = (yl < bar) | (xl < bar)
    img = np.where(grid, rgb(palette.accent), img).astype(np.float32)
    rim = ~grid & ((yl < bar + 1) | (xl < bar + 1))
    img = shade(img, np.where(rim, np.float32(0.9), np.float32(1.0)))
    return wear(ctx, img, palette, 0.6)

"""Furniture materials: wood, upholstery fabric, sheet metal and laminate."""

from __future__ import annotations

import numpy as np

from pixelloop_bench.scenes.textures.context import Ctx
from pixelloop_bench.scenes.textures.layers import mottle, specks, wear
from pixelloop_bench.scenes.textures.marks import draw, polygons, strokes
from pixelloop_bench.scenes.textures.motifs import motifs
from pixelloop_bench.scenes.textures.noise import axis_cells, fbm, value_noise, white
from pixelloop_bench.scenes.textures.palette import (
    Palette,
    offset,
    rgb,
    scale_rgb,
    shade,
    solid,
    tint,
)
from pixelloop_bench.scenes.textures.wood import wood_surface


def wood(ctx: Ctx, palette: Palette) -> np.ndarray:
    """Furniture wood: wide glued boards with long continuous grain and few knots."""
    rng = ctx.rng("params")
    width = float(rng.uniform(0.12, 0.4))
    img = wood_surface(ctx, palette, width, 4.0, seam=0.0015, contrast=1.2, knots_per_m2=2.0)
    return wear(ctx, img, palette, 1.2)


def _stripe_colours(
    rng: np.random.Generator, n: int, colours: np.ndarray, mean_width: float, min_width: float
) -> np.ndarray:
    """(n, 3) colours of an irregular (non-periodic) stripe sequence along one axis."""
    widths = min_width + rng.exponential(mean_width, int(n / min_width) + 8)
    edges = np.cumsum(widths) - float(rng.random()) * widths[0]
    idx = np.searchsorted(edges, np.arange(n))
    choice = rng.choice(len(colours), size=int(idx.max()) + 1, p=[0.5, 0.25, 0.15, 0.1])
    return colours[choice[idx]]


def fabric(ctx: Ctx, palette: Palette) -> np.ndarray:
    """Upholstery: heathered tweed, plaid or print, slubs, pilling and stitched seams."""
    h, w = ctx.h, ctx.w
    rng = ctx.rng("params")
    style = str(rng.choice(["tweed", "plaid", "print"]))
    nrng = ctx.rng("weave")
    weave = 0.08 * white(nrng, (h, w)) + 0.05 * value_noise(nrng, h, w, 1.5)
    slub = 0.06 * fbm(nrng, h, w, 1.0, 3.0, gain=0.7, aspect=6.0)
    fold = 0.06 * fbm(nrng, h, w, 2.0, ctx.tx(0.6), gain=0.55)
    srng = ctx.rng("style")
    if style == "plaid":
        colours = np.stack(
            [
                rgb(palette.base),
                rgb(palette.accent),
                rgb(palette.detail),
                scale_rgb(palette.base, 0.6),
            ]
        ).reshape(4, 3)
        warp = _stripe_colours(srng, w, colours, ctx.tx(0.02), max(1.0, ctx.tx(0.004)))
        weft = _stripe_colours(srng, h, colours, ctx.tx(0.02), max(1.0, ctx.tx(0.004)))
        img = 0.5 * (warp.T[:, None, :] + weft.T[:, :, None])
    elif style == "print":
        kind = str(srng.choice(["dots", "flowers", "leaves", "diamonds"]))
        cell = (float(srng.uniform(0.1, 0.25)), float(srng.uniform(0.1, 0.25)))
        mask, tone = motifs(ctx, srng, kind, cell, np.zeros((1, w)))
        motif = offset(shade(solid(h, w, palette.accent), 1.0 + tone), np.float32(-15.0))
        img = np.where(mask, motif, solid(h, w, palette.base))
    else:
        img = solid(h, w, palette.base)
        img = specks(ctx, img, srng, palette.accent, 1.0 / 8.0, (0.1, 0.35))
    # Tweed-like flecks of darker and lighter yarn (sparser on patterned fabric).
    fleck = 1.0 if style == "tweed" else 0.5
    img = mottle(ctx, img, srng, 0.045, 0.08 * fleck, -26.0, palette.accent, 0.5)
    img = mottle(ctx, img, srng, 0.04, 0.05 * fleck, 30.0, palette.detail, 0.3)
    img = shade(img.astype(np.float32), (1.0 + weave + slub + fold).astype(np.float32))
    img = specks(ctx, img, srng, scale_rgb(palette.base, 1.4), 1.0 / 200.0, (0.3, 0.7))
    # Stitched seams: dashed lines along both axes every 0.3-0.8 m.
    pitch_y, pitch_x = (
        ctx.pitch(float(rng.uniform(0.3, 0.8))),
        ctx.pitch(float(rng.uniform(0.3, 0.8))),
    )
    _, yloc = axis_cells(h, pitch_y, float(srng.random()) * pitch_y, 0)
    _, xloc = axis_cells(w, pitch_x, float(srng.random()) * pitch_x, 1)
    dash = np.float32(max(2.0, ctx.tx(0.01)))
    xs, ys = np.arange(w, dtype=np.float32)[None, :], np.arange(h, dtype=np.float32)[:, None]
    seam = ((yloc < 1.0) & ((xs // dash) % 2 == 0)) | ((xloc < 1.0) & ((ys // dash) % 2 == 0))
    img = tint(img, scale_rgb(palette.base, 0.45), seam * np.float32(0.7))
    return wear(ctx, img, palette, 1.0)


def metal(ctx: Ctx, palette: Palette) -> np.ndarray:
    """Sheet metal: brushed or painted, with smudges, scratches, chips, seams and screws."""
    h, w = ctx.h, ctx.w
    rng = ctx.rng("params")
    painted = bool(rng.random() < 0.4)
    nrng = ctx.rng("surface")
    if painted:
        lum = 1.0 + 0.02 * white(nrng, (h, w)) + 0.04 * fbm(nrng, h, w, 2.0, ctx.tx(0.8), 0.6)
    else:
        brushed = fbm(nrng, h, w, 1.0, 2.0, gain=0.8, aspect=30.0)
        lum = 1.0 + 0.07 * brushed + 0.05 * fbm(nrng, h, w, 2.0, ctx.tx(0.8), 0.6)
    img = shade(solid(h, w, palette.base), lum.astype(np.float32))
    # Greasy smudges and fingerprints, then small dents.
    img = mottle(ctx, img, nrng, 0.12, 0.12, -12.0)
    img = mottle(ctx, img, nrng, 0.045, 0.06, -24.0, palette.detail, 0.15)
    img = mottle(ctx, img, nrng, 0.04, 0.04, 26.0)
    srng = ctx.rng("scratches")
    fine = np.zeros((h, w), np.float32)
    lines = strokes(
        srng,
        ctx.count(srng, 20.0, 60.0),
        h,
        w,
        (ctx.tx(0.01), ctx.tx(0.12)),
        segments=2,
        curl=0.1,
        angle=None if painted else 0.0,
    )
    draw(fine, lines, (0.12, 0.35), thickness=1)
    bare = (178, 180, 184)  # scratches and chips in paint expose bare steel
    img = tint(img, bare if painted else (235, 236, 238), fine)
    if painted:
        chips = np.zeros((h, w), np.float32)
        polys = polygons(
            srng,
            ctx.count(srng, 25.0, 80.0),
            h,
            w,
            max(1.0, ctx.tx(0.006)),
            max(1.5, ctx.tx(0.035)),
        )
        draw(chips, polys, (0.6, 0.95))
        img = tint(img, bare, chips)
    # Sheet seams with a row of screws just inside them.
    pitch_y = ctx.pitch(float(rng.uniform(0.5, 1.2)))
    pitch_x = ctx.pitch(float(rng.uniform(0.5, 1.2)))
    _, yloc = axis_cells(h, pitch_y, float(srng.random()) * pitch_y, 0)
    _, xloc = axis_cells(w, pitch_x, float(srng.random()) * pitch_x, 1)
    img = tint(img, scale_rgb(palette.detail, 0.5), ((yloc < 1.0) | (xloc < 1.0)) * 0.8)
    step = np.float32(max(3.0, ctx.tx(0.1)))
    off = np.float32(max(2.0, ctx.tx(0.03)))
    xs = np.arange(w, dtype=np.float32)[None, :]
    screw = (np.abs(yloc - off) < 1.0) & ((xs % step) < 2.0)
    img = tint(img, scale_rgb(palette.detail, 0.7), screw * np.float32(0.9))
    return wear(ctx, img, palette, 1.0)


def laminate(ctx: Ctx, palette: Palette) -> np.ndarray:
    """Furniture laminate: speckled solid, printed wood or printed stone, with fine scratches."""
    h, w = ctx.h, ctx.w
    rng = ctx.rng("params")
    style = str(rng.choice(["speckle", "woodprint", "stone"]))
    nrng = ctx.rng("surface")
    if style == "woodprint":
        img = wood_surface(
            ctx, palette, float(rng.uniform(0.15, 0.3)), 2.5, 0.0015, contrast=0.9, knots_per_m2=3.0
        )
        return wear(ctx, img, palette, 1.2)
    lum = 1.0 + 0.03 * fbm(nrng, h, w, 1.0, ctx.tx(0.8), 0.6)
    img = shade(solid(h, w, palette.base), lum.astype(np.float32))
    if style == "stone":
        f = fbm(nrng, h, w, 2.0, ctx.tx(0.4), 0.55)
        img = tint(img, palette.detail, np.clip(1.0 - np.abs(f) / 0.1, 0, 1) * 0.5)
        img = mottle(ctx, img, nrng, 0.1, 0.15, -18.0, palette.accent, 0.3)
    img = mottle(ctx, img, nrng, 0.045, 0.07, -24.0, palette.detail, 0.35)
    img = mottle(ctx, img, nrng, 0.04, 0.03, 24.0)
    img = specks(ctx, img, nrng, palette.accent, 1.0 / 15.0, (0.2, 0.6))
    img = specks(ctx, img, nrng, palette.detail, 1.0 / 45.0, (0.2, 0.6))
    return wear(ctx, img, palette, 1.1)

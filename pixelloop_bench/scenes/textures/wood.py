"""Board-and-grain wood synthesis shared by floor planks, furniture wood, veneer and laminate."""

from __future__ import annotations

import numpy as np

from pixelloop_bench.scenes.textures.context import Ctx
from pixelloop_bench.scenes.textures.layers import blobs, specks
from pixelloop_bench.scenes.textures.marks import draw, polygons
from pixelloop_bench.scenes.textures.noise import axis_cells, fbm, lookup
from pixelloop_bench.scenes.textures.palette import Palette, offset, scale_rgb, shade, solid, tint


def _grain(ctx: Ctx, rng: np.random.Generator, stretch: float) -> np.ndarray:
    """Fine wood grain: noise whose cells are `stretch` times longer along x than along y."""
    return fbm(rng, ctx.h, ctx.w, 1.0, max(1.0, ctx.tx(0.012)), gain=0.7, aspect=stretch)


def wood_surface(
    ctx: Ctx,
    palette: Palette,
    board_w: float,
    board_l: float,
    seam: float,
    stagger: bool = True,
    contrast: float = 1.0,
    knots_per_m2: float = 1.5,
) -> np.ndarray:
    """Boards running along x: per-board tone, grain, ring figure, knots, pores and seams.

    `board_w` / `board_l` are the board width (along y) and length (along x) in metres; `seam`
    is the joint width in metres (0 for none); rows are randomly staggered if `stagger`.
    """
    h, w = ctx.h, ctx.w
    rng = ctx.rng("boards")
    bw, bl = ctx.pitch(board_w), ctx.pitch(board_l)
    row, yloc = axis_cells(h, bw, float(rng.random()) * bw, 0)
    n_rows = int(row.max()) + 1
    row_shift = rng.random((n_rows, 1)) * bl if stagger else np.full((n_rows, 1), rng.random() * bl)
    xpos = np.arange(w, dtype=np.float64)[None, :] + row_shift[row[:, 0]]
    col = np.floor(xpos / bl).astype(np.int32)
    xloc = (xpos - col * bl).astype(np.float32)
    shape = (n_rows, int(col.max()) + 1)
    tone = lookup(rng.normal(0.0, 0.11 * contrast, shape).astype(np.float32), row, col)
    mix = lookup((rng.random(shape) ** 2 * 0.45).astype(np.float32), row, col)
    phase = lookup(rng.random(shape).astype(np.float32), row, col)
    bend = lookup(rng.normal(0.0, 1.0, shape).astype(np.float32), row, col)
    parity = ((row + col) & 1).astype(bool)

    grng = ctx.rng("grain")
    g = np.where(parity, _grain(ctx, grng, 40.0), _grain(ctx, grng, 40.0))
    # Growth-ring figure: warped, bent bands with per-board phase (cathedral arches).
    warp = fbm(grng, h, w, max(1.0, ctx.tx(0.02)), ctx.tx(0.4), gain=0.5)
    u = xloc / np.float32(bl) - np.float32(0.5)
    spacing = np.float32(max(ctx.tx(0.035), 2.5))
    s = yloc + warp * np.float32(ctx.tx(0.012)) + bend * u * u * np.float32(bw * 1.5)
    ring = ((s + phase * spacing) / spacing) % np.float32(1.0)
    band = np.clip((ring - 0.55) * 4.0, 0.0, 1.0) * np.clip((1.0 - ring) * 6.0, 0.0, 1.0)

    img = tint(solid(h, w, palette.base), palette.accent, mix + np.float32(0.3 * contrast) * band)
    img = shade(img, 1.0 + tone + np.float32(0.07 * contrast) * g)

    # Knots: dark elongated cores with a softer halo, drawn as batched polygons.
    krng = ctx.rng("knots")
    n = ctx.count(krng, knots_per_m2, 400.0)
    r0 = max(1.0, ctx.tx(0.012))
    layout = int(krng.integers(2**31))  # same centres and outlines for halo and core
    halo = np.zeros((h, w), np.float32)
    core = np.zeros((h, w), np.float32)
    halo_polys = polygons(
        np.random.Generator(np.random.PCG64(layout)),
        n,
        h,
        w,
        r0 * 2.0,
        r0 * 5.0,
        (10, 14),
        2.2,
        0.0,
    )
    core_polys = polygons(
        np.random.Generator(np.random.PCG64(layout)), n, h, w, r0, r0 * 2.5, (10, 14), 1.8, 0.0
    )
    draw(halo, halo_polys, (0.3, 0.5))
    draw(core, core_polys, (0.6, 0.9))
    img = tint(img, palette.accent, halo)
    img = tint(img, palette.detail, core)
    # Sapwood and mineral streaks: lighter and darker blotches stretched along the grain.
    streak = blobs(ctx, krng, 0.04, 0.04, aspect=4.0)
    img = offset(img, streak * np.float32(24.0 * contrast))
    streak = blobs(ctx, krng, 0.04, 0.03, aspect=4.0)
    img = offset(img, streak * np.float32(-22.0 * contrast))
    # Pores: short dark dashes along the grain.
    img = specks(ctx, img, krng, palette.detail, 1.0 / 90.0, (0.15, 0.45), (1, 2))

    if seam > 0.0:
        st = np.float32(max(1.0, round(ctx.tx(seam))))
        joint = (yloc < st) | (xloc < st)
        img = tint(img, scale_rgb(palette.detail, 0.5), joint * np.float32(0.75))
        edge = (yloc >= st) & (yloc < st + 1.0)  # bevel highlight below the seam
        img = shade(img, np.where(edge, np.float32(1.06), np.float32(1.0)))
    return img

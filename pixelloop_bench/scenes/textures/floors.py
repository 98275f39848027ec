"""Floor materials: wood planks, tiles, carpet and concrete."""

from __future__ import annotations

import numpy as np

from pixelloop_bench.scenes.textures.context import Ctx
from pixelloop_bench.scenes.textures.layers import blobs, mottle, specks, wear
from pixelloop_bench.scenes.textures.marks import draw, polygons, strokes
from pixelloop_bench.scenes.textures.noise import axis_cells, fbm, lookup, value_noise, white
from pixelloop_bench.scenes.textures.palette import Palette, offset, scale_rgb, shade, solid, tint
from pixelloop_bench.scenes.textures.wood import wood_surface


def wood_planks(ctx: Ctx, palette: Palette) -> np.ndarray:
    """Floor boards 9-22 cm wide with staggered end joints."""
    rng = ctx.rng("params")
    width = float(rng.uniform(0.09, 0.22))
    length = float(rng.uniform(0.9, 2.2))
    img = wood_surface(ctx, palette, width, length, seam=0.003, knots_per_m2=4.0)
    return wear(ctx, img, palette, 1.1)


def tiles(ctx: Ctx, palette: Palette) -> np.ndarray:
    """Ceramic / stone tiles with per-tile tone, speckle, veins or chips, grout and cracks."""
    h, w = ctx.h, ctx.w
    rng = ctx.rng("params")
    size = float(rng.choice([0.2, 0.25, 0.3, 0.4, 0.45, 0.6]))
    long = bool(rng.random() < 0.3)  # 1:2 tiles in half-offset rows
    grout = float(rng.uniform(0.003, 0.007))
    style = str(rng.choice(["granite", "marble", "terrazzo", "stone"]))
    th, tw = ctx.pitch(size), ctx.pitch(size * (2.0 if long else 1.0))
    lrng = ctx.rng("layout")
    row, yloc = axis_cells(h, th, float(lrng.random()) * th, 0)
    shift = np.where(row % 2 == 1, tw / 2.0, 0.0) if long else np.zeros(row.shape)
    xpos = np.arange(w, dtype=np.float64)[None, :] + shift + float(lrng.random()) * tw
    col = np.floor(xpos / tw).astype(np.int32)
    xloc = (xpos - col * tw).astype(np.float32)
    shape = (int(row.max()) + 1, int(col.max()) + 1)
    spread = {"granite": 0.05, "marble": 0.06, "terrazzo": 0.05, "stone": 0.11}[style]
    tone = lookup(lrng.normal(0.0, spread, shape).astype(np.float32), row, col)

    nrng = ctx.rng("surface")
    cloud = fbm(nrng, h, w, 1.0, ctx.tx(0.3), gain=0.65)
    img = shade(solid(h, w, palette.base), 1.0 + tone + np.float32(0.04) * cloud)
    dark = scale_rgb(palette.detail, 0.8)
    if style == "granite":  # speckled porcelain: dark and light grains of a few centimetres
        img = mottle(ctx, img, nrng, 0.04, 0.1, -24.0, dark, 0.45)
        img = mottle(ctx, img, nrng, 0.035, 0.05, 26.0)
    elif style == "marble":
        # Veins are contour lines of one noise field at a per-tile level, so they do not run
        # on across tile joints.
        level = lookup(lrng.uniform(-0.8, 0.8, shape).astype(np.float32), row, col)
        veins = fbm(nrng, h, w, 2.0, ctx.tx(0.5), 0.55) - level
        img = tint(img, dark, np.clip(1.0 - np.abs(veins) / 0.07, 0.0, 1.0) * np.float32(0.5))
        img = mottle(ctx, img, nrng, 0.12, 0.12, -24.0, palette.detail, 0.2)
    elif style == "terrazzo":
        for colour, values in (
            (dark, (0.55, 0.9)),
            (palette.accent, (0.4, 0.8)),
            ((240, 238, 230), (0.5, 0.9)),
        ):
            chips = np.zeros((h, w), np.float32)
            polys = polygons(
                nrng,
                ctx.count(nrng, 60.0, 20.0),
                h,
                w,
                max(0.7, ctx.tx(0.008)),
                max(1.5, ctx.tx(0.035)),
            )
            draw(chips, polys, values)
            img = tint(img, colour, chips)
    else:  # natural stone: strong tone, veins and pits
        veins = fbm(nrng, h, w, 2.0, ctx.tx(0.4), 0.55)
        img = tint(img, dark, np.clip(1.0 - np.abs(veins) / 0.15, 0.0, 1.0) * np.float32(0.4))
        img = mottle(ctx, img, nrng, 0.045, 0.06, -30.0)
    img = specks(ctx, img, nrng, scale_rgb(palette.base, 0.7), 1.0 / 250.0, (0.2, 0.5))

    # Grout joints with dirt, plus a darker rim where the tile edge meets the grout.
    gt = np.float32(max(1.0, round(ctx.tx(grout))))
    is_grout = (yloc < gt) | (xloc < gt)
    rim = ~is_grout & ((yloc < gt + 1.0) | (xloc < gt + 1.0))
    dirt = fbm(nrng, h, w, 1.0, ctx.tx(0.5), gain=0.7)
    grout_img = shade(solid(h, w, palette.accent), 1.0 + np.float32(0.12) * dirt)
    img = np.where(is_grout, grout_img, shade(img, np.where(rim, 0.92, 1.0)))
    img = img.astype(np.float32)

    # Chipped edges and the odd cracked tile.
    crng = ctx.rng("chips")
    chip = np.zeros((h, w), np.float32)
    corners = polygons(
        crng,
        ctx.count(crng, 2.0, 400.0),
        h,
        w,
        max(1.0, ctx.tx(0.008)),
        max(1.5, ctx.tx(0.025)),
        (3, 5),
    )
    draw(chip, corners, (0.6, 0.9))
    img = tint(img, palette.accent, chip)
    cracks = np.zeros((h, w), np.float32)
    lines = strokes(
        crng, ctx.count(crng, 0.15, 2000.0), h, w, (ctx.tx(0.05), ctx.tx(0.3)), segments=6, curl=0.6
    )
    draw(cracks, lines, (0.3, 0.6), thickness=1)
    img = tint(img, scale_rgb(palette.accent, 0.5), cracks)
    return wear(ctx, img, palette, 0.9)


def carpet(ctx: Ctx, palette: Palette) -> np.ndarray:
    """Carpet: fibre noise, pile streaks, yarn flecks; either carpet tiles or patterned."""
    h, w = ctx.h, ctx.w
    rng = ctx.rng("params")
    tiled = bool(rng.random() < 0.5)
    nrng = ctx.rng("fibre")
    fibre = 0.05 * white(nrng, (h, w)) + 0.05 * value_noise(nrng, h, w, 2.0)
    cloud = 0.05 * fbm(nrng, h, w, 3.0, ctx.tx(1.0), gain=0.6)
    streak_x = fbm(nrng, h, w, 1.0, 3.0, gain=0.7, aspect=4.0)
    lum = 1.0 + fibre + cloud
    img = solid(h, w, palette.base)
    if tiled:
        # 50 cm carpet tiles laid quarter-turned: pile direction and tone alternate.
        size = ctx.pitch(0.5)
        lrng = ctx.rng("layout")
        row, _ = axis_cells(h, size, float(lrng.random()) * size, 0)
        col, _ = axis_cells(w, size, float(lrng.random()) * size, 1)
        shape = (int(row.max()) + 1, int(col.max()) + 1)
        tone = lookup(lrng.normal(0.0, 0.04, shape).astype(np.float32), row, col)
        parity = ((row + col) & 1).astype(bool)
        streak_y = fbm(nrng, w, h, 1.0, 3.0, gain=0.7, aspect=4.0).T
        lum = lum + tone + np.float32(0.06) * np.where(parity, streak_x, streak_y)
        lum = lum + np.where(parity, np.float32(0.04), np.float32(-0.04))
    else:
        # Patterned broadloom: sharp-edged blobs in the accent colour.
        blob = blobs(ctx, nrng, 0.35, 0.3)
        img = offset(tint(img, palette.accent, blob * np.float32(0.6)), blob * np.float32(-12))
        lum = lum + np.float32(0.06) * streak_x
    img = shade(img, lum.astype(np.float32))
    frng = ctx.rng("flecks")
    img = mottle(ctx, img, frng, 0.05, 0.07, -24.0, palette.accent, 0.5)
    img = mottle(ctx, img, frng, 0.04, 0.04, 28.0, (225, 220, 210), 0.25)
    img = specks(ctx, img, frng, palette.accent, 1.0 / 80.0, (0.2, 0.5))
    img = specks(ctx, img, frng, palette.detail, 1.0 / 300.0, (0.3, 0.7))
    return wear(ctx, img, palette, 1.0)


def concrete(ctx: Ctx, palette: Palette) -> np.ndarray:
    """Concrete: cloudy multi-scale tone, aggregate, pores, trowel patches, cracks, saw cuts."""
    h, w = ctx.h, ctx.w
    rng = ctx.rng("surface")
    cloud = fbm(rng, h, w, 1.0, ctx.tx(1.2), gain=0.62)
    img = shade(solid(h, w, palette.base), 1.0 + np.float32(0.08) * cloud)
    img = mottle(ctx, img, rng, 0.4, 0.2, -10.0, palette.accent, 0.35)
    img = mottle(ctx, img, rng, 0.06, 0.06, -24.0, palette.accent, 0.3)
    img = mottle(ctx, img, rng, 0.05, 0.04, 22.0)
    agg = np.zeros((h, w), np.float32)
    polys = polygons(
        rng, ctx.count(rng, 40.0, 40.0), h, w, max(0.7, ctx.tx(0.006)), max(1.5, ctx.tx(0.025))
    )
    draw(agg, polys, (0.35, 0.7))
    img = tint(img, palette.detail, agg)
    img = specks(ctx, img, rng, scale_rgb(palette.detail, 0.5), 1.0 / 70.0, (0.2, 0.6))
    img = specks(ctx, img, rng, (225, 225, 222), 1.0 / 200.0, (0.15, 0.4))
    crng = ctx.rng("cracks")
    cracks = np.zeros((h, w), np.float32)
    lines = strokes(
        crng, ctx.count(crng, 0.4, 2000.0), h, w, (ctx.tx(0.3), ctx.tx(1.5)), segments=10, curl=0.45
    )
    draw(cracks, lines, (0.35, 0.65), thickness=1)
    img = tint(img, scale_rgb(palette.detail, 0.4), cracks)
    if crng.random() < 0.6:  # saw-cut control joints every few metres
        pitch = ctx.pitch(float(crng.uniform(2.5, 4.5)))
        _, yloc = axis_cells(h, pitch, float(crng.random()) * pitch, 0)
        _, xloc = axis_cells(w, pitch, float(crng.random()) * pitch, 1)
        cut = (yloc < 1.0) | (xloc < 1.0)
        img = tint(img, scale_rgb(palette.detail, 0.4), cut * np.float32(0.7))
    return wear(ctx, img, palette, 1.2)

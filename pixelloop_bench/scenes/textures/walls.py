"""Wall materials: plaster, wallpaper, brick and panelling."""

from __future__ import annotations

import numpy as np

from pixelloop_bench.scenes.textures.context import Ctx
from pixelloop_bench.scenes.textures.layers import mottle, specks, wear
from pixelloop_bench.scenes.textures.marks import draw, polygons, strokes
from pixelloop_bench.scenes.textures.motifs import motifs
from pixelloop_bench.scenes.textures.noise import axis_cells, fbm, lookup, white
from pixelloop_bench.scenes.textures.palette import Palette, offset, scale_rgb, shade, solid, tint
from pixelloop_bench.scenes.textures.wood import wood_surface


def plaster(ctx: Ctx, palette: Palette) -> np.ndarray:
    """Painted plaster: cloudy trowel patches, knockdown spatter, pits, repairs, fine cracks."""
    h, w = ctx.h, ctx.w
    rng = ctx.rng("surface")
    cloud = fbm(rng, h, w, 1.0, ctx.tx(1.0), gain=0.6)
    img = shade(solid(h, w, palette.base), 1.0 + np.float32(0.03) * cloud)
    for scale, coverage, delta in ((0.7, 0.25, -8.0), (0.25, 0.2, -8.0), (0.1, 0.15, 7.0)):
        img = mottle(ctx, img, rng, scale, coverage, delta)
    # Knockdown spatter: flattened blobs a few centimetres across, lighter or darker.
    img = mottle(ctx, img, rng, 0.05, 0.07, -24.0, palette.accent, 0.5)
    img = mottle(ctx, img, rng, 0.04, 0.04, 14.0)
    img = specks(ctx, img, rng, scale_rgb(palette.accent, 0.6), 1.0 / 150.0, (0.15, 0.45))
    patches = np.zeros((h, w), np.float32)
    polys = polygons(
        rng,
        ctx.count(rng, 3.0, 200.0),
        h,
        w,
        max(1.0, ctx.tx(0.03)),
        max(2.0, ctx.tx(0.15)),
        (4, 8),
    )
    draw(patches, polys, (0.3, 0.6))
    img = tint(img, palette.accent, patches)
    crng = ctx.rng("cracks")
    cracks = np.zeros((h, w), np.float32)
    lines = strokes(
        crng, ctx.count(crng, 0.3, 2000.0), h, w, (ctx.tx(0.1), ctx.tx(0.6)), segments=8, curl=0.5
    )
    draw(cracks, lines, (0.2, 0.45), thickness=1)
    img = tint(img, scale_rgb(palette.detail, 0.5), cracks)
    return wear(ctx, img, palette, 1.0)


def wallpaper(ctx: Ctx, palette: Palette) -> np.ndarray:
    """Wallpaper rolls: jittered motifs or irregular stripes, paper grain, seams between rolls."""
    h, w = ctx.h, ctx.w
    rng = ctx.rng("params")
    kind = str(rng.choice(["dots", "diamonds", "flowers", "stars", "leaves", "stripes"]))
    roll = ctx.pitch(float(rng.uniform(0.5, 0.7)))
    cell = (float(rng.uniform(0.15, 0.3)), float(rng.uniform(0.15, 0.3)))
    lrng = ctx.rng("rolls")
    roll_idx, roll_x = axis_cells(w, roll, float(lrng.random()) * roll, 1)
    n_rolls = int(roll_idx.max()) + 1
    yshift = lrng.normal(0.0, ctx.tx(0.006), n_rolls)[roll_idx]
    roll_tone = lrng.normal(0.0, 0.02, n_rolls).astype(np.float32)[roll_idx]

    nrng = ctx.rng("paper")
    paper = 0.025 * white(nrng, (h, w)) + 0.03 * fbm(nrng, h, w, 2.0, ctx.tx(0.6), gain=0.6)
    img = shade(solid(h, w, palette.base), 1.0 + paper + roll_tone)
    mrng = ctx.rng("motifs")
    if kind == "stripes":
        # Irregular (never periodic) stripes in the three colours, with a dotted overprint.
        widths = ctx.pitch(0.006) + mrng.exponential(ctx.tx(0.025), w + 8)
        edges = np.cumsum(widths) - float(mrng.random()) * widths[0]
        idx = np.searchsorted(edges, np.arange(w))
        kinds = mrng.integers(0, 3, int(idx.max()) + 1)[idx][None, :]
        img = tint(img, palette.accent, np.where(kinds == 1, 0.85, 0.0).astype(np.float32))
        img = tint(img, palette.detail, np.where(kinds == 2, 0.35, 0.0).astype(np.float32))
        mask, _ = motifs(ctx, mrng, "dots", (cell[0], cell[1] * 2.0), yshift)
        img = offset(tint(img, palette.detail, mask * np.float32(0.5)), mask * np.float32(-20))
    else:
        mask, tone = motifs(ctx, mrng, kind, cell, yshift)
        motif = offset(shade(solid(h, w, palette.accent), 1.0 + tone), np.float32(-10.0))
        img = np.where(mask, motif, img)
        small, _ = motifs(ctx, mrng, "dots", cell, yshift, 0.1)
        img = offset(img, (small & ~mask) * np.float32(-30.0))
        img = tint(img, palette.detail, (small & ~mask) * np.float32(0.5))
    img = shade(img.astype(np.float32), np.where(roll_x < 1.0, np.float32(0.88), np.float32(1)))
    return wear(ctx, img, palette, 0.8)


def brick(ctx: Ctx, palette: Palette) -> np.ndarray:
    """Running-bond brickwork: per-brick colour, rough faces, chipped edges, recessed mortar."""
    h, w = ctx.h, ctx.w
    rng = ctx.rng("params")
    bl, bh = float(rng.uniform(0.19, 0.25)), float(rng.uniform(0.055, 0.085))
    mortar = float(rng.uniform(0.008, 0.014))
    px, py = ctx.pitch(bl + mortar), ctx.pitch(bh + mortar)
    mt = np.float32(max(1.0, ctx.tx(mortar)))
    lrng = ctx.rng("layout")
    row, yloc = axis_cells(h, py, float(lrng.random()) * py, 0)
    xpos = np.arange(w, dtype=np.float64)[None, :] + np.where(row % 2, px / 2, 0.0)
    xpos = xpos + float(lrng.random()) * px
    col = np.floor(xpos / px).astype(np.int32)
    xloc = (xpos - col * px).astype(np.float32)
    shape = (int(row.max()) + 1, int(col.max()) + 1)
    tone = lookup(lrng.normal(0.0, 0.1, shape).astype(np.float32), row, col)
    burnt = lookup((lrng.random(shape) < 0.18) * lrng.uniform(0.25, 0.6, shape), row, col)
    pale = lookup((lrng.random(shape) < 0.12) * lrng.uniform(0.15, 0.35, shape), row, col)

    nrng = ctx.rng("surface")
    face = fbm(nrng, h, w, 1.0, ctx.tx(0.12), gain=0.7)
    img = tint(solid(h, w, palette.base), palette.detail, burnt.astype(np.float32))
    img = tint(img, palette.accent, pale.astype(np.float32))
    img = shade(img, 1.0 + tone + np.float32(0.08) * face)
    img = specks(ctx, img, nrng, scale_rgb(palette.detail, 0.6), 1.0 / 35.0, (0.2, 0.6))
    img = specks(ctx, img, nrng, scale_rgb(palette.accent, 1.1), 1.0 / 150.0, (0.2, 0.5))
    # Edges: mortar where the distance to the brick edge is below a ragged chip depth.
    chip = np.maximum(fbm(nrng, h, w, 1.0, ctx.tx(0.03), gain=0.6), 0.0)
    chip *= np.float32(max(0.8, ctx.tx(0.008)))
    dy = np.minimum(yloc - mt, np.float32(py) - yloc)
    dx = np.minimum(xloc - mt, np.float32(px) - xloc)
    is_mortar = (dy < chip) | (dx < chip)
    rough = fbm(nrng, h, w, 1.0, ctx.tx(0.2), 0.7)
    mortar_img = shade(solid(h, w, palette.accent), 1.0 + np.float32(0.1) * rough)
    shadow = (yloc < mt * 0.4) & (mt >= 2.0)  # the brick above shades a wide joint
    mortar_img = shade(mortar_img, np.where(shadow, np.float32(0.8), np.float32(1.0)))
    img = np.where(is_mortar, mortar_img, img).astype(np.float32)
    return wear(ctx, img, palette, 0.8)


def panels(ctx: Ctx, palette: Palette) -> np.ndarray:
    """Wall panelling: framed panels with an inner moulding, veneered wood or painted."""
    h, w = ctx.h, ctx.w
    rng = ctx.rng("params")
    pw, ph = float(rng.uniform(0.6, 1.2)), float(rng.uniform(0.4, 0.9))
    groove = float(rng.uniform(0.008, 0.02))
    inset = float(rng.uniform(0.05, 0.1))
    veneer = bool(rng.random() < 0.5)
    if veneer:
        img = wood_surface(ctx, palette, ph, pw, 0.0, stagger=False, contrast=0.9, knots_per_m2=3.0)
    else:
        nrng = ctx.rng("paint")
        peel = 0.02 * white(nrng, (h, w)) + 0.025 * fbm(nrng, h, w, 1.5, ctx.tx(0.5), 0.6)
        brush = 0.03 * fbm(nrng, h, w, 1.0, 4.0, gain=0.7, aspect=12.0)
        img = shade(solid(h, w, palette.base), 1.0 + peel + brush)
        img = mottle(ctx, img, nrng, 0.3, 0.2, -8.0)  # touched-up patches
        img = mottle(ctx, img, nrng, 0.045, 0.05, -24.0, palette.accent, 0.4)
    lrng = ctx.rng("layout")
    tph, tpw = ctx.pitch(ph), ctx.pitch(pw)
    row, yl = axis_cells(h, tph, float(lrng.random()) * tph, 0)
    col, xl = axis_cells(w, tpw, float(lrng.random()) * tpw, 1)
    tone = lookup(lrng.normal(0.0, 0.035, (int(row.max()) + 1, int(col.max()) + 1)), row, col)
    img = shade(img, (1.0 + tone).astype(np.float32))
    # Bevelled groove and inner moulding: dark joint, lit upper/left bevel, dim lower/right.
    g = np.float32(max(1.0, round(ctx.tx(groove))))
    b = np.float32(max(1.0, round(ctx.tx(groove * 0.8))))
    far_y, far_x = np.float32(tph) - yl, np.float32(tpw) - xl
    joint = (yl < g) | (xl < g)
    lit = ~joint & ((yl < g + b) | (xl < g + b))
    dim = ~joint & ((far_y < b) | (far_x < b))
    ins = np.float32(max(2.0, ctx.tx(inset)))
    edge = np.minimum(np.minimum(yl, far_y), np.minimum(xl, far_x))
    mould = (edge >= ins) & (edge < ins + b)
    factor = np.where(joint, 0.55, np.where(lit, 1.12, np.where(dim | mould, 0.85, 1.0)))
    img = shade(img, factor.astype(np.float32))
    img = tint(img, palette.accent, joint * np.float32(0.3))
    return wear(ctx, img, palette, 1.3)

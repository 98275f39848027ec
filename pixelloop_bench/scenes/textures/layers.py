"""Detail layers shared by all materials: blobs, mottling, specks and general wear."""

from __future__ import annotations

from statistics import NormalDist

import numpy as np

from pixelloop_bench.scenes.textures.context import Ctx
from pixelloop_bench.scenes.textures.marks import dots, draw, polygons, strokes
from pixelloop_bench.scenes.textures.noise import fbm
from pixelloop_bench.scenes.textures.palette import RGB, Palette, offset, scale_rgb, tint


def blobs(
    ctx: Ctx, rng: np.random.Generator, cell_m: float, coverage: float, aspect: float = 1.0
) -> np.ndarray:
    """Boolean mask of sharp-edged irregular blobs about `cell_m` metres across.

    Thresholding multi-octave noise gives ragged outlines with corners at every scale, which is
    what SIFT and ORB latch on to; `coverage` is the approximate fraction of texels covered.
    """
    field = fbm(rng, ctx.h, ctx.w, 1.0, ctx.tx(cell_m), gain=0.55, aspect=aspect)
    return field > np.float32(NormalDist().inv_cdf(1.0 - coverage))


def wear(ctx: Ctx, img: np.ndarray, palette: Palette, strength: float = 1.0) -> np.ndarray:
    """Stains, scuffs, dirt, scratches and sharp-cornered marks that every surface collects.

    They give each surface non-repeating detail from a few texels up to about a metre, with
    enough contrast (about 20-45 grey levels) to produce stable feature points.
    """
    rng = ctx.rng("wear")
    h, w = ctx.h, ctx.w
    s = np.float32(strength)
    # Large stains with ragged edges.
    stain = fbm(rng, h, w, 1.5, ctx.tx(0.9), gain=0.6)
    delta = np.where(stain > 1.2, -12.0 * s, 0.0) + np.where(stain > 1.9, -12.0 * s, 0.0)
    img = tint(img, palette.detail, ((stain > 1.2) * 0.08 * s).astype(np.float32))
    # Small and medium marks with corners: darker smudges and chips, lighter scuffs.
    marks = np.zeros((h, w), np.float32)
    polys = polygons(
        rng,
        ctx.count(rng, 10.0 * strength, 60.0),
        h,
        w,
        max(1.0, ctx.tx(0.022)),
        max(2.0, ctx.tx(0.08)),
    )
    cut = (2 * len(polys)) // 3
    draw(marks, polys[:cut], (-45.0 * s, -22.0 * s))
    draw(marks, polys[cut:], (20.0 * s, 35.0 * s))
    delta = delta + marks
    # Dirt specks a few centimetres across.
    delta = delta - blobs(ctx, rng, 0.03, 0.012 * strength) * np.float32(28.0 * s)
    img = offset(img, delta.astype(np.float32))
    # Scratches, both lighter and darker than the surface.
    light = np.zeros((h, w), np.float32)
    dark = np.zeros((h, w), np.float32)
    lines = strokes(
        rng,
        ctx.count(rng, 4.0 * strength, 150.0),
        h,
        w,
        (ctx.tx(0.03), ctx.tx(0.3)),
        segments=3,
        curl=0.25,
    )
    half = len(lines) // 2
    draw(light, lines[:half], (0.08 * s, 0.25 * s), thickness=1)
    draw(dark, lines[half:], (0.08 * s, 0.25 * s), thickness=1)
    img = tint(img, (245, 245, 240), light)
    return tint(img, scale_rgb(palette.detail, 0.6), dark)


def specks(
    ctx: Ctx,
    img: np.ndarray,
    rng: np.random.Generator,
    colour: RGB | np.ndarray,
    per_texel: float,
    alpha: tuple[float, float],
    size: tuple[int, int] = (1, 1),
) -> np.ndarray:
    """Sprinkle tiny dots of a colour (pores, flecks, pits) at `per_texel` density."""
    layer = np.zeros((ctx.h, ctx.w), np.float32)
    dots(layer, rng, int(rng.poisson(per_texel * ctx.h * ctx.w)), alpha, size)
    return tint(img, colour, layer)


def mottle(
    ctx: Ctx,
    img: np.ndarray,
    rng: np.random.Generator,
    cell_m: float,
    coverage: float,
    delta: float,
    colour: RGB | np.ndarray | None = None,
    alpha: float = 0.0,
) -> np.ndarray:
    """Sharp-edged blobs that shift brightness by `delta` grey levels (and tint to `colour`)."""
    mask = blobs(ctx, rng, cell_m, coverage)
    if colour is not None and alpha > 0.0:
        img = tint(img, colour, mask * np.float32(alpha))
    return offset(img, mask * np.float32(delta))

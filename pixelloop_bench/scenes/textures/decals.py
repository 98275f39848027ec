"""Optional wall decals drawn over any material: pictures, notes, switches and stains."""

from __future__ import annotations

import colorsys

import cv2
import numpy as np

from pixelloop_bench.scenes.textures.context import Ctx
from pixelloop_bench.scenes.textures.marks import draw, polygons
from pixelloop_bench.scenes.textures.palette import Palette, scale_rgb, tint


def _random_colour(rng: np.random.Generator) -> tuple[float, float, float]:
    """A random saturated-ish colour for picture content."""
    r, g, b = colorsys.hsv_to_rgb(rng.random(), rng.uniform(0.2, 0.85), rng.uniform(0.25, 0.95))
    return (255.0 * r, 255.0 * g, 255.0 * b)


def _picture(rng: np.random.Generator, ph: int, pw: int, frame: int, mat: int) -> np.ndarray:
    """A framed picture/poster made of random rectangles, discs, triangles and stripes."""
    img = np.empty((ph, pw, 3), np.float32)
    img[:] = _random_colour(rng)
    if rng.random() < 0.5:  # sky-like vertical gradient
        top = np.asarray(_random_colour(rng), np.float32)
        ramp = np.linspace(1.0, 0.0, ph, dtype=np.float32)[:, None, None]
        img = img + ramp * (top - img) * np.float32(0.7)
    for _ in range(int(rng.integers(5, 16))):
        colour = _random_colour(rng)
        kind = int(rng.integers(0, 4))
        x0, y0 = int(rng.integers(0, pw)), int(rng.integers(0, ph))
        sx, sy = int(rng.integers(1, max(2, pw // 2))), int(rng.integers(1, max(2, ph // 2)))
        if kind == 0:
            cv2.rectangle(img, (x0, y0), (x0 + sx, y0 + sy), colour, -1)
        elif kind == 1:
            cv2.circle(img, (x0, y0), max(1, min(sx, sy) // 2), colour, -1)
        elif kind == 2:
            tri = rng.integers(0, (pw, ph), size=(3, 2)).astype(np.int32)
            cv2.fillPoly(img, [tri], colour)
        else:
            period = int(rng.integers(2, 6))
            band = (np.arange(ph) // period) % 2 == 0
            sl = slice(y0, min(ph, y0 + sy))
            img[sl][band[sl]] = colour
    if mat > 0:
        img[:mat], img[-mat:], img[:, :mat], img[:, -mat:] = 240.0, 240.0, 240.0, 240.0
    fr = np.asarray(
        [(30, 28, 26), (110, 75, 45), (235, 235, 230), (160, 162, 165)][int(rng.integers(0, 4))],
        np.float32,
    )
    img[:frame], img[-frame:], img[:, :frame], img[:, -frame:] = fr, fr, fr, fr
    return img


def _note(rng: np.random.Generator, ph: int, pw: int) -> np.ndarray:
    """A pinned paper sheet with lines of dark 'text' dashes."""
    img = np.empty((ph, pw, 3), np.float32)
    img[:] = (242.0, 240.0, 232.0) if rng.random() < 0.7 else _random_colour(rng)
    for y in range(1, ph - 1, 2):
        if rng.random() < 0.25:
            continue
        x = 1
        while x < pw - 2:
            word = int(rng.integers(1, 4))
            img[y, x : min(pw - 1, x + word)] = (40.0, 40.0, 45.0)
            x += word + 1
    img[0, pw // 2] = (200.0, 30.0, 30.0)  # pin
    return img


def _switch(rng: np.random.Generator, ph: int, pw: int) -> np.ndarray:
    """A light switch or socket plate with a shadowed outline."""
    plate = np.asarray(
        [(238, 236, 228), (250, 250, 250), (60, 60, 62)][int(rng.integers(0, 3))], np.float32
    )
    img = np.empty((ph, pw, 3), np.float32)
    img[:] = plate
    img[-1, :], img[:, -1] = plate * 0.6, plate * 0.6
    dark = plate * 0.55 if plate[0] > 128 else plate + 90.0
    if rng.random() < 0.5 and pw >= 3 and ph >= 3:
        img[ph // 4 : max(ph // 4 + 1, 3 * ph // 4), pw // 3 : max(pw // 3 + 1, 2 * pw // 3)] = (
            plate * 0.85
        )
        img[ph // 2, pw // 3 : max(pw // 3 + 1, 2 * pw // 3)] = dark
    else:
        img[ph // 2, max(0, pw // 2 - 1)] = dark
        img[ph // 2, min(pw - 1, pw // 2 + 1)] = dark
    return img


def add_decals(ctx: Ctx, img: np.ndarray, palette: Palette) -> np.ndarray:
    """Occasional wall decals: framed pictures, posters, notes, switches/sockets and stains."""
    rng = ctx.rng("decals")
    h, w = ctx.h, ctx.w
    taken = np.zeros((h, w), bool)

    def place(ph: int, pw: int, tries: int = 12) -> tuple[int, int] | None:
        """Top-left corner of a free spot for a (ph, pw) decal (then marked taken), or None."""
        if ph >= h or pw >= w:
            return None
        for _ in range(tries):
            y, x = int(rng.integers(0, h - ph)), int(rng.integers(0, w - pw))
            if not taken[y : y + ph, x : x + pw].any():
                taken[y : y + ph, x : x + pw] = True
                return y, x
        return None

    def paste(spot: tuple[int, int], patch: np.ndarray) -> None:
        """Copy an (ph, pw, 3) decal into the channel-first image."""
        y, x = spot
        img[:, y : y + patch.shape[0], x : x + patch.shape[1]] = patch.transpose(2, 0, 1)

    for _ in range(ctx.count(rng, 1.0 / 9.0, 2000.0)):
        ph = max(4, round(ctx.tx(float(rng.uniform(0.3, 1.0)))))
        pw = max(4, round(ctx.tx(float(rng.uniform(0.3, 1.2)))))
        frame = max(1, round(ctx.tx(float(rng.uniform(0.015, 0.05)))))
        mat = max(1, round(ctx.tx(float(rng.uniform(0.02, 0.07))))) if rng.random() < 0.5 else 0
        if 2 * (frame + mat) + 2 < min(ph, pw) and (spot := place(ph, pw)) is not None:
            paste(spot, _picture(rng, ph, pw, frame, mat))
    for _ in range(ctx.count(rng, 1.0 / 14.0, 2000.0)):
        ph, pw = max(3, round(ctx.tx(0.297))), max(3, round(ctx.tx(0.21)))
        if (spot := place(ph, pw)) is not None:
            paste(spot, _note(rng, ph, pw))
    for _ in range(ctx.count(rng, 1.0 / 10.0, 2000.0)):
        ph = max(3, round(ctx.tx(float(rng.choice([0.08, 0.12])))))
        pw = max(3, round(ctx.tx(0.08)))
        if (spot := place(ph, pw)) is not None:
            paste(spot, _switch(rng, ph, pw))
    # Stains and scuff patches: irregular sharp-edged blobs.
    stains = np.zeros((h, w), np.float32)
    polys = polygons(
        rng,
        ctx.count(rng, 1.0 / 6.0, 2000.0),
        h,
        w,
        max(2.0, ctx.tx(0.05)),
        max(3.0, ctx.tx(0.3)),
        (5, 9),
    )
    draw(stains, polys, (0.12, 0.3))
    return tint(img, scale_rgb(palette.detail, 0.5), stains)

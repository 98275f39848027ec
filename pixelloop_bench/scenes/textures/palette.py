"""Surface colours: the `Palette` type, plausible random palettes per material, colour maths.

Images are channel-first float32 ``(3, h, w)`` arrays while being generated; the helpers here
build, shade and tint them.
"""

from __future__ import annotations

import colorsys
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from pixelloop_bench.scenes.textures.materials import check_material

RGB = tuple[int, int, int]


@dataclass(frozen=True)
class Palette:
    """Colours of one surface: main colour, secondary (grout, pattern, knots) and marks/decals."""

    base: RGB
    accent: RGB
    detail: RGB

    def __post_init__(self) -> None:
        for name in ("base", "accent", "detail"):
            value = getattr(self, name)
            ok = (
                isinstance(value, tuple)
                and len(value) == 3
                and all(isinstance(c, (int, np.integer)) and 0 <= c <= 255 for c in value)
            )
            if not ok:
                raise ValueError(
                    f"Palette.{name} must be a tuple of three ints in 0..255, got {value!r}"
                )


# --------------------------------------------------------------------------- colour operations


def rgb(colour: RGB | np.ndarray) -> np.ndarray:
    """Colour as a float32 (3, 1, 1) array that broadcasts over a (3, h, w) image."""
    return np.asarray(colour, dtype=np.float32).reshape(3, 1, 1)


def solid(h: int, w: int, colour: RGB | np.ndarray) -> np.ndarray:
    """(3, h, w) float32 image of one colour (images are channel-first internally)."""
    return np.broadcast_to(rgb(colour), (3, h, w)).copy()


def shade(img: np.ndarray, factor: np.ndarray) -> np.ndarray:
    """Multiply brightness by a per-texel factor (1 = unchanged)."""
    return img * np.asarray(factor, dtype=np.float32)


def tint(img: np.ndarray, colour: RGB | np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Blend towards a colour (or a (3, h, w) colour image) with per-texel opacity `alpha`."""
    target = colour if isinstance(colour, np.ndarray) and colour.ndim == 3 else rgb(colour)
    out = np.subtract(target, img, dtype=np.float32)
    out *= np.asarray(alpha, dtype=np.float32)
    out += img
    return out


def offset(img: np.ndarray, delta: np.ndarray | np.float32) -> np.ndarray:
    """Shift brightness by `delta` grey levels per texel (absolute, so dark surfaces keep
    visible detail too)."""
    return img + np.asarray(delta, dtype=np.float32)


def scale_rgb(colour: RGB, factor: float) -> np.ndarray:
    """A colour brightened (> 1) or darkened (< 1)."""
    return np.clip(rgb(colour) * np.float32(factor), 0.0, 255.0)


# --------------------------------------------------------------------------- random palettes


def _hsv(hue_deg: float, sat: float, val: float) -> RGB:
    """RGB ints from hue in degrees and saturation/value in 0..1 (clipped)."""
    r, g, b = colorsys.hsv_to_rgb(
        (hue_deg % 360.0) / 360.0, min(max(sat, 0.0), 1.0), min(max(val, 0.0), 1.0)
    )
    return (round(255 * r), round(255 * g), round(255 * b))


_BASE_STYLES: Mapping[str, tuple[tuple[tuple[float, float], ...], ...]] = MappingProxyType(
    {
        "wood": (((18, 38), (0.35, 0.7), (0.42, 0.8)), ((25, 45), (0.1, 0.25), (0.5, 0.8))),
        "tiles": (
            ((30, 50), (0.0, 0.1), (0.78, 0.94)),
            ((0, 360), (0.0, 0.05), (0.4, 0.75)),
            ((10, 25), (0.5, 0.7), (0.45, 0.7)),
            ((160, 220), (0.2, 0.45), (0.5, 0.8)),
            ((30, 45), (0.15, 0.3), (0.6, 0.85)),
        ),
        "carpet": (((0, 360), (0.1, 0.45), (0.35, 0.65)),),
        "concrete": (((20, 220), (0.0, 0.06), (0.45, 0.72)),),
        "plaster": (((20, 60), (0.03, 0.15), (0.82, 0.95)), ((0, 360), (0.03, 0.12), (0.8, 0.93))),
        "wallpaper": (((0, 360), (0.05, 0.35), (0.7, 0.95)),),
        "brick": (((5, 28), (0.45, 0.75), (0.35, 0.65)), ((35, 45), (0.3, 0.45), (0.6, 0.8))),
        "painted": (((0, 360), (0.05, 0.4), (0.42, 0.92)),),
        "ceiling": (((30, 60), (0.0, 0.06), (0.85, 0.97)),),
        "fabric": (((0, 360), (0.2, 0.7), (0.35, 0.8)),),
        "metal": (
            ((200, 220), (0.0, 0.06), (0.5, 0.78)),  # bare steel / aluminium
            ((200, 225), (0.3, 0.6), (0.35, 0.65)),  # painted: office blue
            ((90, 150), (0.25, 0.5), (0.35, 0.55)),  # green
            ((0, 10), (0.55, 0.75), (0.45, 0.7)),  # red
            ((40, 55), (0.08, 0.22), (0.78, 0.92)),  # cream
            ((0, 360), (0.0, 0.05), (0.3, 0.45)),  # graphite
        ),
        "laminate": (
            ((20, 40), (0.2, 0.5), (0.45, 0.8)),
            ((0, 360), (0.0, 0.05), (0.6, 0.95)),
            ((0, 360), (0.2, 0.4), (0.6, 0.85)),
        ),
    }
)


def random_palette(rng: np.random.Generator, material: str) -> Palette:
    """A plausible palette for the material (wood: browns, plaster: light tints, brick: reds...).

    The accent is the grout/knot/pattern colour and the detail a darker colour for marks.
    """
    check_material(material)
    group = {"wood_planks": "wood", "panels": "wood" if rng.random() < 0.5 else "painted"}.get(
        material, material
    )
    styles = _BASE_STYLES[group]
    (h0, h1), (s0, s1), (v0, v1) = styles[int(rng.integers(len(styles)))]
    hue, sat, val = rng.uniform(h0, h1), rng.uniform(s0, s1), rng.uniform(v0, v1)
    base = _hsv(hue, sat, val)
    if group == "wood":
        accent = _hsv(hue + rng.uniform(-6, 4), sat * 1.1, val * rng.uniform(0.5, 0.7))
        detail = _hsv(hue, sat * 0.9, val * rng.uniform(0.25, 0.4))
    elif group == "tiles":
        # Grout visibly darker than light tiles and lighter than dark ones.
        step = rng.uniform(0.15, 0.35)
        grout = val - step if val > 0.6 else min(0.92, val + step)
        accent = _hsv(rng.uniform(30, 50), rng.uniform(0.0, 0.06), grout)
        detail = _hsv(hue + rng.uniform(-30, 30), sat + 0.1, val * rng.uniform(0.45, 0.7))
    elif group == "brick":  # mortar clearly lighter or darker than the bricks
        mortar = val + rng.uniform(0.15, 0.3) if val < 0.55 else rng.uniform(0.3, 0.42)
        accent = _hsv(rng.uniform(30, 50), rng.uniform(0.0, 0.1), mortar)
        detail = _hsv(hue - 5, sat * 0.8, val * rng.uniform(0.35, 0.5))
    elif group in ("wallpaper", "fabric", "carpet"):
        accent = _hsv(
            hue + rng.choice([-1, 1]) * rng.uniform(30, 180),
            rng.uniform(0.2, 0.6),
            val * rng.uniform(0.55, 0.9),
        )
        detail = _hsv(rng.uniform(0, 360), rng.uniform(0.3, 0.7), rng.uniform(0.2, 0.6))
    elif group == "ceiling":
        accent = _hsv(rng.uniform(30, 60), rng.uniform(0.0, 0.05), rng.uniform(0.8, 0.95))
        detail = _hsv(rng.uniform(30, 60), rng.uniform(0.0, 0.1), rng.uniform(0.35, 0.55))
    elif group == "plaster":
        accent = _hsv(hue, sat * 1.3 + 0.02, val * rng.uniform(0.88, 0.94))
        detail = _hsv(rng.uniform(20, 50), rng.uniform(0.1, 0.3), rng.uniform(0.4, 0.6))
    else:  # concrete, metal, painted panels, laminate
        accent = _hsv(hue + rng.uniform(-10, 10), sat * 0.8, val * rng.uniform(0.7, 0.85))
        detail = _hsv(hue, sat * 0.6, val * rng.uniform(0.35, 0.5))
    return Palette(base, accent, detail)

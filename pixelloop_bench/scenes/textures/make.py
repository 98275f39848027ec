"""`make_texture`: argument checks, dispatch to the material's generator, optional decals."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType

import cv2
import numpy as np

from pixelloop_bench.scenes.textures.ceiling import ceiling
from pixelloop_bench.scenes.textures.context import Ctx
from pixelloop_bench.scenes.textures.decals import add_decals
from pixelloop_bench.scenes.textures.floors import carpet, concrete, tiles, wood_planks
from pixelloop_bench.scenes.textures.furnishing import fabric, laminate, metal, wood
from pixelloop_bench.scenes.textures.materials import MATERIALS, check_material
from pixelloop_bench.scenes.textures.palette import Palette
from pixelloop_bench.scenes.textures.walls import brick, panels, plaster, wallpaper

_GENERATORS: Mapping[str, Callable[[Ctx, Palette], np.ndarray]] = MappingProxyType(
    {
        "wood_planks": wood_planks,
        "tiles": tiles,
        "carpet": carpet,
        "concrete": concrete,
        "plaster": plaster,
        "wallpaper": wallpaper,
        "brick": brick,
        "panels": panels,
        "ceiling": ceiling,
        "wood": wood,
        "fabric": fabric,
        "metal": metal,
        "laminate": laminate,
    }
)
if tuple(_GENERATORS) != MATERIALS:  # one generator per name in materials.py, in that order
    raise RuntimeError("textures: generator registry and MATERIALS disagree")


def make_texture(
    material: str,
    width: int,
    height: int,
    palette: Palette,
    seed: int,
    texel_size: float,
    decals: bool = False,
) -> np.ndarray:
    """(height, width, 3) uint8 RGB texture of `material`; row 0 is the top of the image.

    `texel_size` is metres per texel, so pattern sizes are physical. `decals` adds occasional
    wall decals (pictures, notes, switches, stains) on top of any material. The same arguments
    always give a byte-identical image; different seeds give unrelated images.
    """
    check_material(material)
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value <= 0:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    if not isinstance(palette, Palette):
        raise ValueError(f"palette must be a Palette, got {type(palette).__name__}")
    try:
        ts = float(texel_size)
    except (TypeError, ValueError):
        ts = float("nan")
    if not np.isfinite(ts) or ts <= 0.0:
        raise ValueError(
            f"texel_size must be a positive finite number of metres, got {texel_size!r}"
        )
    ctx = Ctx(int(height), int(width), ts, int(seed), material)
    img = _GENERATORS[material](ctx, palette)
    if decals:
        img = add_decals(ctx, np.ascontiguousarray(img, dtype=np.float32), palette)
    channels = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    return cv2.merge(list(channels))  # (3, h, w) -> contiguous (h, w, 3)

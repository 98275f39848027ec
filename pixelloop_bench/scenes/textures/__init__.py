"""Deterministic procedural textures for indoor scene surfaces.

Every texture is generated at a fixed physical scale of ``texel_size`` metres per texel, so plank
widths, tile sizes and brick sizes are chosen in metres and look the same size on every surface.
Surfaces carry non-repeating detail at many scales (a couple of texels up to about a metre):
multi-octave noise, grain, stains, scratches and sharp-cornered marks, so that SIFT/ORB features
and VLAD place descriptors have something to work with on rendered views. The same arguments
always give a byte-identical image. Image row 0 is the top of the texture; oriented patterns
(planks, bricks, grain) run along x.

This package exposes the public API only. Layout: ``make`` (entry point and dispatch),
``materials`` (names), ``palette`` (colours), ``floors`` / ``walls`` / ``ceiling`` /
``furnishing`` / ``decals`` (the materials), built on ``context``, ``noise``, ``marks``,
``layers``, ``wood`` and ``motifs``.
"""

from pixelloop_bench.scenes.textures.make import make_texture
from pixelloop_bench.scenes.textures.materials import (
    CEILING_MATERIALS,
    FLOOR_MATERIALS,
    FURNITURE_MATERIALS,
    MATERIALS,
    WALL_MATERIALS,
)
from pixelloop_bench.scenes.textures.palette import RGB, Palette, random_palette

__all__ = [
    "CEILING_MATERIALS",
    "FLOOR_MATERIALS",
    "FURNITURE_MATERIALS",
    "MATERIALS",
    "RGB",
    "WALL_MATERIALS",
    "Palette",
    "make_texture",
    "random_palette",
]

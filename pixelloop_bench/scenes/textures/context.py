"""The `Ctx` every generator receives, and how its per-component random streams are seeded.

Every component of a texture draws from its own ``numpy.random.PCG64`` stream derived from the
seed, the material and a component key, so the same arguments give a byte-identical image and
adding draws to one component never shifts another.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Ctx:
    """Generation context of one texture: size, physical scale and seeded random streams."""

    h: int
    w: int
    ts: float
    seed: int
    material: str

    def rng(self, key: str) -> np.random.Generator:
        """Independent random stream for one component, so components do not shift each other."""
        entropy = [self.seed % 2**64, zlib.crc32(self.material.encode()), zlib.crc32(key.encode())]
        return np.random.Generator(np.random.PCG64(np.random.SeedSequence(entropy)))

    def tx(self, metres: float) -> float:
        """Length in texels of a physical length in metres."""
        return metres / self.ts

    def pitch(self, metres: float) -> float:
        """Repeat distance in texels of a pattern (planks, tiles...), at least one texel."""
        return max(1.0, metres / self.ts)

    def count(self, rng: np.random.Generator, per_m2: float, min_texels: float = 16.0) -> int:
        """Poisson number of items for the texture area, capped at one per `min_texels` texels."""
        area = self.h * self.w * self.ts**2
        cap = int(self.h * self.w / min_texels)
        return int(min(rng.poisson(min(per_m2 * area, 1e9)), cap))

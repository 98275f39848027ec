"""Small map runs of textured images for the localizer's tests."""

from __future__ import annotations

import cv2
import numpy as np

from pixelloop_bench.sim.camera import Intrinsics


def textured(seed: int) -> np.ndarray:
    """A 160 x 120 RGB image of smooth random texture (keypoints everywhere)."""
    rng = np.random.default_rng(seed)
    noise = rng.uniform(0, 255, size=(30, 40, 3)).astype(np.uint8)
    return cv2.resize(noise, (160, 120), interpolation=cv2.INTER_CUBIC)


class ImageRun:
    """A map run of a few images."""

    key = "run"
    intrinsics = Intrinsics.from_hfov(160, 120, 90.0)

    def __init__(self, rgbs: list[np.ndarray]) -> None:
        self._rgbs = rgbs

    def __len__(self) -> int:
        return len(self._rgbs)

    def rgb(self, i: int) -> np.ndarray:
        return self._rgbs[i]

"""Local features of one image: dense RootSIFT for the place descriptor (a regular grid is
stable under the small viewpoint changes of a revisit) and detected SIFT keypoints with
RootSIFT descriptors for geometric verification. Sizes are set at 160 pixels of width and
scaled with the image, so the vocabulary transfers across resolutions."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pixelloop_bench.perception import descriptor_matching

BASE_WIDTH = 160


@dataclass(frozen=True)
class DenseParams:
    """The dense grid of the place descriptor (part of the vocabulary: words are learned on
    these descriptors)."""

    step: int = 6  # grid spacing in pixels at 160 px width
    size: float = 12.0  # SIFT support (keypoint diameter) at 160 px width

    def __post_init__(self) -> None:
        if self.step < 1 or self.size <= 0:
            raise ValueError(f"dense grid sizes must be positive: {self}")


def to_gray(rgb: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY)


def root_sift(desc: np.ndarray | None) -> np.ndarray:
    """RootSIFT of OpenCV's SIFT output, which is None when no keypoint was found."""
    if desc is None or len(desc) == 0:
        return np.zeros((0, 128), np.float32)
    return descriptor_matching.root_sift(desc)


class DenseSift:
    """RootSIFT on a regular grid."""

    def __init__(self, params: DenseParams | None = None, max_width: int = BASE_WIDTH) -> None:
        """`max_width`: wider images are shrunk to it first (the grid keeps its cells)."""
        self.params = params or DenseParams()
        self.max_width = int(max_width)
        self._sift = cv2.SIFT_create()
        self._grids: dict[tuple[int, int], list[cv2.KeyPoint]] = {}

    def _grid(self, height: int, width: int) -> list[cv2.KeyPoint]:
        if (height, width) not in self._grids:
            s = width / BASE_WIDTH
            step, size = self.params.step * s, self.params.size * s
            half = size / 2
            ys = np.arange(half, height - half + 1e-6, step)
            xs = np.arange(half, width - half + 1e-6, step)
            self._grids[(height, width)] = [
                cv2.KeyPoint(float(x), float(y), float(size)) for y in ys for x in xs
            ]
        return self._grids[(height, width)]

    def __call__(self, gray: np.ndarray) -> np.ndarray:
        """(M, 128) RootSIFT; patches without any gradient are dropped. Images wider than
        `max_width` (160 px: the words were learned there) are first shrunk to it, so the cost
        stays put."""
        h, w = gray.shape
        if w > self.max_width:
            size = (self.max_width, max(1, round(h * self.max_width / w)))
            gray = cv2.resize(gray, size, interpolation=cv2.INTER_AREA)
        _, desc = self._sift.compute(gray, self._grid(*gray.shape))
        raw = np.zeros((0, 128), np.float32) if desc is None else desc
        return root_sift(raw[raw.sum(axis=1) > 1.0])


class SiftKeypoints:
    """Detected SIFT keypoints with RootSIFT descriptors."""

    def __init__(self, max_keypoints: int = 800, contrast_threshold: float = 0.01) -> None:
        # a lower contrast threshold than OpenCV's 0.04: the images are small
        self._sift = cv2.SIFT_create(nfeatures=max_keypoints, contrastThreshold=contrast_threshold)

    def __call__(self, gray: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, 2) float32 keypoint positions (u, v) and (K, 128) RootSIFT descriptors."""
        kps, desc = self._sift.detectAndCompute(gray, None)
        if not kps:
            return np.zeros((0, 2), np.float32), np.zeros((0, 128), np.float32)
        return np.array([kp.pt for kp in kps], dtype=np.float32), root_sift(desc)

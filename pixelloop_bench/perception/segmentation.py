"""Image regions for the object graph: a classical stand-in for an object segmenter.

ObjectReact segments images into objects with a pretrained network (SAM); none can be loaded
here, so the regions are Felzenszwalb's graph segmentation (scikit-image) of the colour image
with the sensor depth as a fourth channel, so that a region does not run across a depth edge.
Regions larger than `max_share` of the image are cut by a coarse grid (a floor or a wall seen
whole would otherwise be one node spanning metres), and pixels without depth belong to no
region (-1): a region is a node only where it has 3D points.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import cv2
import numpy as np
from skimage.segmentation import felzenszwalb


@dataclass(frozen=True)
class RegionSegmenter:
    scale: float = 800.0  # Felzenszwalb's k: larger gives fewer, larger regions
    sigma: float = 0.5  # of the smoothing before, in pixels of the segmented image
    min_size: int = 120  # pixels of the full image; smaller regions join a neighbour
    depth_weight: float = 60.0  # colour units per unit of log depth (a depth edge's weight)
    max_share: float = 0.08  # larger regions are cut by a grid into parts of about this share
    downscale: int = 2  # segment an image this many times smaller (4x faster at 2)

    def __post_init__(self) -> None:
        for name in ("scale", "min_size", "depth_weight", "max_share", "downscale"):
            if not getattr(self, name) > 0:
                raise ValueError(f"segmenter {name} must be > 0, got {getattr(self, name)!r}")
        if self.max_share > 1:
            raise ValueError(f"segmenter max_share must be <= 1, got {self.max_share!r}")

    def segment(self, rgb: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """(H, W) int32 region labels 0..R-1, -1 where there is no depth."""
        h, w = depth.shape
        if rgb.shape[:2] != (h, w):
            raise ValueError(f"rgb {rgb.shape[:2]} and depth {(h, w)} differ in size")
        valid = np.isfinite(depth) & (depth > 0)
        logz = np.log(np.where(valid, depth, 1.0).astype(np.float64))
        logz[~valid] = logz[valid].max() + 1.0 if valid.any() else 0.0
        image = np.concatenate([rgb.astype(np.float32), self.depth_weight * logz[..., None]], 2)
        k = int(self.downscale)
        if k > 1:
            image = cv2.resize(image, (w // k, h // k), interpolation=cv2.INTER_AREA)
        with warnings.catch_warnings():  # four channels are meant: colour and depth
            warnings.filterwarnings("ignore", "Got image with third dimension", RuntimeWarning)
            labels = felzenszwalb(
                image,
                scale=self.scale,
                sigma=self.sigma,
                min_size=max(1, self.min_size // (k * k)),
                channel_axis=-1,
            ).astype(np.int64)
        if k > 1:
            labels = np.repeat(np.repeat(labels, k, 0), k, 1)
            labels = np.pad(labels, ((0, h - labels.shape[0]), (0, w - labels.shape[1])), "edge")
        labels = split_large(labels, self.max_share)
        labels[~valid] = -1
        return relabel(labels)


def split_large(labels: np.ndarray, max_share: float) -> np.ndarray:
    """Cut each region larger than `max_share` of the image by a square grid whose cells
    hold about that share: a region becomes its parts in the grid's cells."""
    h, w = labels.shape
    cell = max(1, int(round(np.sqrt(max_share * h * w))))
    sizes = np.bincount(labels.ravel())
    large = sizes[labels] > max_share * h * w
    if not large.any():
        return labels
    vv, uu = np.mgrid[0:h, 0:w]
    cells = (vv // cell) * ((w + cell - 1) // cell) + uu // cell
    out = labels.copy()
    n_cells = int(cells.max()) + 1
    out[large] = labels.max() + 1 + labels[large] * n_cells + cells[large]
    return out


def relabel(labels: np.ndarray) -> np.ndarray:
    """Consecutive labels 0..R-1 in order of first appearance in raster order; -1 stays."""
    flat = labels.ravel()
    keep = flat >= 0
    _, first, inverse = np.unique(flat[keep], return_index=True, return_inverse=True)
    rank = np.empty(len(first), np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    out = np.full(flat.shape, -1, np.int32)
    out[keep] = rank[inverse]
    return out.reshape(labels.shape)

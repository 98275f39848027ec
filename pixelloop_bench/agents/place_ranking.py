"""Place descriptors that rank map frames for the visual localizer.

- "dense-vlad": single-frame VLAD of dense RootSIFT on the loop detector's vocabulary, as the
  loop detector describes frames; the map's descriptors are cached on disk.
  Describing a live image costs a dense SIFT pass of its own (~50 ms at 160 x 120: each 12-px
  grid cell is described from a 129 x 129 window at OpenCV's descriptor scale).
- "coarse-dense-vlad": the same on the image shrunk to 80 px width first (the same grid cells
  at half the resolution, ~4x cheaper); the map's coarse descriptors are cached too.

They give unit vectors: a dot product is the cosine similarity. (A VLAD of the RootSIFT
descriptors the matcher already has at the live keypoints would cost ~1 ms, but it ranks the
map frames unlike the dense one, Spearman 0.15 against 0.70 for the coarse grid on val_0, and
took 31 of the 48 tuning episodes against 34 when relocalizing.)
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from pixelloop_bench.cache_integrity import intact_file
from pixelloop_bench.io import atomic_write_bytes
from pixelloop_bench.loops.sequence_vlad import frame_residuals, normalise_vlad

COARSE_WIDTH = 80  # coarse-dense-vlad: images shrunk to this width
# name: the width images are shrunk to first (None: the dense grid's own 160 px)
PLACE_DESCRIPTORS = {"dense-vlad": None, "coarse-dense-vlad": COARSE_WIDTH}


class DenseVlad:
    """Dense-RootSIFT VLAD of every map frame (computed once per scene, cached on disk)."""

    def __init__(self, rgbs, cache_file: Path | None = None, width: int | None = None) -> None:
        """`rgbs`: a sequence of the map frames' RGB images; `cache_file`: where the map's
        descriptors are kept (the vocabulary digest is part of the name); `width`: shrink
        images to this width first (the grid scales with it)."""
        from pixelloop_bench.loops.features import BASE_WIDTH, DenseSift, to_gray
        from pixelloop_bench.loops.vocabulary import load_vocabulary

        self.vocabulary = load_vocabulary()
        self._dense = DenseSift(self.vocabulary.dense, width or BASE_WIDTH)
        self._gray = to_gray
        self.width = width
        path = None
        if cache_file is not None:
            stem = cache_file.stem + ("" if width is None else f"-w{width}")
            path = cache_file.with_name(f"{stem}-{self.vocabulary.digest}.npy")
        if path is not None and intact_file(path):
            self.map = np.load(path)
        else:
            self.map = np.stack([self.describe(rgb) for rgb in rgbs])
            if path is not None:
                buf = io.BytesIO()
                np.save(buf, self.map)
                atomic_write_bytes(path, buf.getvalue(), seal=True)

    def describe(self, rgb: np.ndarray) -> np.ndarray:
        res = frame_residuals(self._dense(self._gray(rgb)), self.vocabulary.words)
        return normalise_vlad(res[None])[0]

    def similarity(self, rgb: np.ndarray, frames: np.ndarray) -> np.ndarray:
        """Cosine similarity of the live image to each of `frames`."""
        return self.map[frames] @ self.describe(rgb)


def place_descriptor(name: str, run, cache_dir=None) -> DenseVlad:
    """The place descriptor `name` (a key of `PLACE_DESCRIPTORS`) of a map run's frames."""
    from pixelloop_bench.paths import cache_root

    rgbs = (run.rgb(i) for i in range(len(run)))
    cache_file = cache_root(cache_dir) / "localization" / f"{run.key}-vlad.npy"
    return DenseVlad(rgbs, cache_file, PLACE_DESCRIPTORS[name])

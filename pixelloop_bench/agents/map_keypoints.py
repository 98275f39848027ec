"""Keypoints and descriptors of every map frame for a live matcher, described once per map
run and kept on disk: `eval` builds them while it prepares the maps, in parallel over scenes,
so that the workers of each sweep load them instead of describing the map frames again
(~34 ms a frame with the classical matcher, most of a scene's frames in every worker).

Only a matcher with `keypoints(rgb) -> (points, descriptors)` and `features(view, keypoints)`
is stored (the classical one); for any other the localizer describes map frames as it needs
them. The file is named by the map run and the matcher's settings; SIFT descriptors, whole
numbers from 0 to 255, are kept (on disk and once loaded) as bytes, a quarter of their float
size, and the features built from them equal the computed ones exactly.
"""

from __future__ import annotations

import hashlib
import inspect
import io
from pathlib import Path

import numpy as np

from pixelloop_bench.cache_integrity import intact_file
from pixelloop_bench.io import atomic_write_bytes


def stores_keypoints(matcher) -> bool:
    """Whether `matcher` has `keypoints(rgb)` and `features(view, keypoints)`."""
    features = getattr(matcher, "features", None)
    if not callable(getattr(matcher, "keypoints", None)) or features is None:
        return False
    return "keypoints" in inspect.signature(features).parameters


def keypoints_file(run, matcher, cache_dir=None) -> Path:
    from pixelloop_bench.paths import cache_root

    digest = hashlib.sha1(repr(matcher).encode()).hexdigest()[:10]
    return cache_root(cache_dir) / "localization" / f"{run.key}-keypoints-{digest}.npz"


def _compact(desc: np.ndarray) -> np.ndarray:
    """The descriptors as bytes when that loses nothing."""
    if desc.dtype != np.uint8 and np.array_equal(desc, desc.astype(np.uint8)):
        return desc.astype(np.uint8)
    return desc


def build_map_keypoints(run, matcher, cache_dir=None) -> Path | None:
    """Describe every frame of `run` with `matcher` and write them to its keypoints file
    (kept when it exists); None for a matcher that does not store keypoints."""
    if not stores_keypoints(matcher):
        return None
    path = keypoints_file(run, matcher, cache_dir)
    if intact_file(path):
        return path
    described = [matcher.keypoints(run.rgb(i)) for i in range(len(run))]
    points, descriptors = zip(*described, strict=True)
    counts = np.array([len(p) for p in points], np.int64)
    desc = np.concatenate(descriptors)
    buf = io.BytesIO()
    np.savez(
        buf,
        points=np.concatenate(points).astype(np.float64),
        descriptors=_compact(desc),
        counts=counts,
    )
    atomic_write_bytes(path, buf.getvalue(), seal=True)
    return path


def load_map_keypoints(run, matcher, cache_dir=None) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """Per map frame, (points, descriptors) with the values `matcher.keypoints` gives (SIFT's
    descriptors as bytes), from the keypoints file; None when there is none (or the matcher
    does not store keypoints)."""
    if not stores_keypoints(matcher):
        return None
    path = keypoints_file(run, matcher, cache_dir)
    if not intact_file(path):
        return None
    with np.load(path) as data:
        counts = data["counts"]
        if len(counts) != len(run):
            raise ValueError(f"{path}: counts: {len(counts)} frames, the map run has {len(run)}")
        desc = data["descriptors"]
        points = data["points"]
    splits = np.cumsum(counts)[:-1]
    return list(zip(np.split(points, splits), np.split(desc, splits), strict=True))

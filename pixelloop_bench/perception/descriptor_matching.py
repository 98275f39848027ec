"""Descriptor nearest neighbours for the classical matcher: RootSIFT (or ORB bits as 0/1),
a similarity matrix, Lowe's ratio test, the mutual check and, optionally, second neighbours.
"""

from __future__ import annotations

import numpy as np


def root_sift(desc: np.ndarray) -> np.ndarray:
    """RootSIFT: L1-normalise and take the square root; the result has unit L2 norm."""
    d = desc.astype(np.float32)
    d /= np.maximum(d.sum(axis=1, keepdims=True), 1e-12)
    return np.sqrt(d)


def unpack_bits(desc: np.ndarray) -> np.ndarray:
    """ORB bits as 0/1 floats, so that a dot product counts agreeing ones."""
    return np.unpackbits(desc, axis=1).astype(np.float32)


def similarities(da: np.ndarray, db: np.ndarray) -> tuple[np.ndarray, bool]:
    """(Na, Nb) similarities that fall as the descriptor distance grows, and whether the
    descriptors are unit RootSIFT vectors (squared distance = 2 - 2 sim) rather than 0/1 bits
    (sim = minus the Hamming distance)."""
    sim = da @ db.T
    unit = da.shape[1] == 128
    if not unit:
        sim = 2.0 * sim - da.sum(1)[:, None] - db.sum(1)[None]
    return sim, unit


def descriptor_distances(sim: np.ndarray, unit: bool) -> np.ndarray:
    """Descriptor distances from `similarities`: unit vectors' L2 distance, or for 0/1 bits
    the Hamming distance."""
    if unit:
        return np.sqrt(np.maximum(2.0 - 2.0 * sim, 0.0))
    return -sim


def nearest_matches(
    da: np.ndarray,
    db: np.ndarray,
    ratio: float,
    mutual: bool,
    second: bool = False,
    sim: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest neighbours a -> b that pass the ratio test (and the mutual check): indices into
    a and b, and the ratio-test margin 1 - d1/d2; with `second`, then every keypoint's
    second-nearest neighbour, at confidence 0. `sim`: `similarities(da, db)` if computed
    already (it is overwritten)."""
    if len(da) < 2 or len(db) < 2:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0, np.float32)
    unit = da.shape[1] == 128
    if sim is None:
        sim = similarities(da, db)[0]
    rows = np.arange(len(da))
    nn = np.argmax(sim, axis=1)
    s1 = sim[rows, nn]
    best_in_column = sim.max(axis=0) if mutual else None  # (reducing over rows is fast)
    sim[rows, nn] = -np.inf
    nn2 = np.argmax(sim, axis=1) if second else None
    s2 = sim[rows, nn2] if second else sim.max(axis=1)
    d1, d2 = descriptor_distances(s1, unit), descriptor_distances(s2, unit)
    r = d1 / np.maximum(d2, 1e-12)
    keep = r < ratio
    if best_in_column is not None:
        keep &= s1 >= best_in_column[nn]  # a is b's nearest neighbour too
    ia, ib, conf = rows[keep], nn[keep], (1.0 - r[keep]).astype(np.float32)
    if second:
        ia, ib = np.concatenate([ia, rows]), np.concatenate([ib, nn2])
        conf = np.concatenate([conf, np.zeros(len(rows), np.float32)])
    return ia, ib, conf

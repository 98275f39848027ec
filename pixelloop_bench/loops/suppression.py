"""Greedy selection of loop pairs: best score first, at most `max_per_image` loops touching any
frame, and no two kept loops within +-`radius` frames of each other on both sides. Both the
oracle and the detector select this way, so their pairs are comparable."""

from __future__ import annotations

import numpy as np


def select_loops(
    pairs: np.ndarray, scores: np.ndarray, radius: int = 3, max_per_image: int = 3
) -> np.ndarray:
    """Indices into `pairs` (N, 2) of the kept loops, in descending score order.

    A pair (i', j') is rejected when a kept (i, j) has |i - i'| <= radius and
    |j - j'| <= radius (pairs are compared with i < j), or when i' or j' already has
    `max_per_image` kept loops. Ties keep the earlier pair (stable sort)."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    scores = np.asarray(scores, dtype=np.float64).reshape(-1)
    if len(pairs) != len(scores):
        raise ValueError(f"{len(pairs)} pairs but {len(scores)} scores")
    if radius < 0 or max_per_image < 1:
        raise ValueError(f"need radius >= 0 and max_per_image >= 1, got {radius}, {max_per_image}")
    lo, hi = np.sort(pairs, axis=1).T
    order = np.argsort(-scores, kind="stable")
    kept: list[int] = []
    kept_lo = np.zeros(0, np.int64)
    kept_hi = np.zeros(0, np.int64)
    per_image: dict[int, int] = {}
    for k in order:
        i, j = int(lo[k]), int(hi[k])
        if per_image.get(i, 0) >= max_per_image or per_image.get(j, 0) >= max_per_image:
            continue
        near = (np.abs(kept_lo - i) <= radius) & (np.abs(kept_hi - j) <= radius)
        if near.any():
            continue
        kept.append(int(k))
        kept_lo = np.append(kept_lo, i)
        kept_hi = np.append(kept_hi, j)
        per_image[i] = per_image.get(i, 0) + 1
        per_image[j] = per_image.get(j, 0) + 1
    return np.asarray(kept, dtype=np.int64)

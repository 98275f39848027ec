"""Sequence VLAD: one place descriptor per frame from the local features of the frames in a
centred window (a classical stand-in for SeqVLAD / SeqNet-style sequence descriptors).

Each frame's dense RootSIFT is assigned to its nearest vocabulary word and the residuals summed
per word; a window's VLAD is the sum over its frames (the VLAD of all their descriptors
pooled), then power-normalised (signed square root), intra-normalised (per word) and
L2-normalised, so that a dot product is the cosine similarity.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def frame_residuals(desc: np.ndarray, words: np.ndarray) -> np.ndarray:
    """(K, D) sum of residuals to the nearest word of each descriptor (zeros if none)."""
    out = np.zeros(words.shape, np.float32)
    if len(desc) == 0:
        return out
    _, nearest = cKDTree(words).query(desc, k=1)
    np.add.at(out, nearest, desc - words[nearest])
    return out


def window_sums(residuals: np.ndarray, window: int) -> np.ndarray:
    """(N, K, D) sums of the residuals of frames i - window//2 .. i + window//2 (clamped to
    the run)."""
    if window < 1 or window % 2 == 0:
        raise ValueError(f"window must be an odd number >= 1, got {window}")
    n = len(residuals)
    half = window // 2
    csum = np.concatenate([np.zeros_like(residuals[:1]), np.cumsum(residuals, axis=0)])
    idx = np.arange(n)
    lo = np.clip(idx - half, 0, n)
    hi = np.clip(idx + half + 1, 0, n)
    return csum[hi] - csum[lo]


def normalise_vlad(sums: np.ndarray) -> np.ndarray:
    """(N, K*D) power-, intra- and L2-normalised VLAD vectors."""
    v = np.sign(sums) * np.sqrt(np.abs(sums))
    v = v / (np.linalg.norm(v, axis=-1, keepdims=True) + 1e-12)
    v = v.reshape(len(v), -1)
    return v / (np.linalg.norm(v, axis=1, keepdims=True) + 1e-12)


def sequence_descriptors(residuals: np.ndarray, window: int) -> np.ndarray:
    """(N, K*D) sequence VLAD per frame from per-frame residual sums (N, K, D)."""
    return normalise_vlad(window_sums(residuals, window))


def similarity_candidates(
    desc: np.ndarray, threshold: float, exclusion_radius: int
) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i < j, j - i > exclusion_radius) with cosine similarity >= threshold, and their
    similarities, best first."""
    sim = desc @ desc.T
    i, j = np.triu_indices(len(desc), k=exclusion_radius + 1)
    s = sim[i, j]
    keep = s >= threshold
    order = np.argsort(-s[keep], kind="stable")
    pairs = np.stack([i[keep], j[keep]], axis=1)[order].astype(np.int64)
    return pairs, s[keep][order].astype(np.float64)

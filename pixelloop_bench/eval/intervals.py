"""How far a navigation table's numbers can be trusted: 73 episodes leave wide margins.

Both intervals are over the protocol's episodes (episode sampling), not over sensor noise
or RANSAC draws, which only reruns with other seeds would measure:
- `success_interval`: the 95 % Wilson score interval of a success rate;
- `paired_difference`: the mean difference of a per-episode metric between two
  configurations run on the same episodes, with a percentile bootstrap interval that
  resamples episodes (pairing keeps episode difficulty out of the difference).
"""

from __future__ import annotations

import numpy as np
from scipy.stats import binomtest, bootstrap


def success_interval(successes: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a success rate, as fractions in [0, 1]."""
    if n <= 0:
        raise ValueError(f"need at least one episode, got n = {n}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, {n}], got {successes}")
    ci = binomtest(successes, n).proportion_ci(level, method="wilson")
    return float(ci.low), float(ci.high)


def paired_difference(
    a: np.ndarray, b: np.ndarray, level: float = 0.95, draws: int = 10_000, seed: int = 0
) -> tuple[float, float, float]:
    """Mean of a - b over paired episodes, and its percentile bootstrap interval."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1 or a.size == 0:
        raise ValueError(f"need two equal-length, non-empty 1-D arrays, got {a.shape}, {b.shape}")
    diff = a - b
    mean = float(diff.mean())
    if np.all(diff == diff[0]):  # every resample has the same mean
        return mean, mean, mean
    ci = bootstrap(
        (diff,),
        np.mean,
        confidence_level=level,
        n_resamples=draws,
        method="percentile",
        rng=np.random.default_rng(seed),
    ).confidence_interval
    return mean, float(ci.low), float(ci.high)

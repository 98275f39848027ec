"""Navigation metrics, one small function each (per episode), and their aggregation.

d0: geodesic start-to-goal at reset; p: summed displacement of the agent; dT: geodesic
distance to the goal at the end. Episodes with d0 = 0 or inf never reach these functions
(the protocol generator rejects them).
"""

from __future__ import annotations

import math
from collections.abc import Iterable


def _check(d0: float, p: float) -> None:
    if not (0.0 < d0 < math.inf):
        raise ValueError(f"d0 must be positive and finite, got {d0}")
    if not p >= 0.0:
        raise ValueError(f"path length p must be >= 0, got {p}")


def spl(success: bool, d0: float, p: float) -> float:
    """Success weighted by path length: S * d0 / max(d0, p)."""
    _check(d0, p)
    return float(success) * d0 / max(d0, p)


def progress(d0: float, d_t: float) -> float:
    """max(0, 1 - dT / d0): how much of the way to the goal was covered."""
    _check(d0, 0.0)
    return max(0.0, 1.0 - d_t / d0) if math.isfinite(d_t) else 0.0


def soft_spl(d0: float, p: float, d_t: float) -> float:
    """Habitat's SoftSPL: progress weighted by path length, success or not."""
    _check(d0, p)
    return progress(d0, d_t) * d0 / max(d0, p)


def sspl(success: bool, d0: float, p: float, d_t: float) -> float:
    """The paper's SSPL: 1 on success, else SoftSPL."""
    return 1.0 if success else soft_spl(d0, p, d_t)


def aggregate(records: Iterable[dict]) -> dict:
    """Table metrics (x 100): SR, SPL-A (mean SPL over all), SPL-S (mean SPL over successes),
    SSPL and SoftSPL; NaN for SPL-S when nothing succeeded."""
    rows = list(records)
    if not rows:
        raise ValueError("no episodes to aggregate")
    n = len(rows)
    succ = [r for r in rows if r["success"]]
    return {
        "episodes": n,
        "SR": 100.0 * len(succ) / n,
        "SPL-S": 100.0 * sum(r["spl"] for r in succ) / len(succ) if succ else math.nan,
        "SPL-A": 100.0 * sum(r["spl"] for r in rows) / n,
        "SSPL": 100.0 * sum(r["sspl"] for r in rows) / n,
        "SoftSPL": 100.0 * sum(r["soft_spl"] for r in rows) / n,
    }

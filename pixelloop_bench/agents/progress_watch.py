"""Noticing that the robot is going the wrong way while it follows the costmap.

The map's costs are path lengths to the goal, so the reference score (the low-cost median of
the matched map pixels) should fall about a metre for every metre driven towards the goal.
When it rises instead, over a stretch of driving, the robot follows the route away from the
goal: its view showed no rise with range when it was checked (a corridor seen end on), or a
drive back ended at a frame that faces away. The watch reports that once the score, after
`distance` metres of driving, stands `rise` metres above where it stood, so that the agent
can drive back along the route as it does at a first localization.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class ProgressWatch:
    distance: float = 2.0  # metres driven over which the score is compared
    rise: float = 1.0  # metres of score rise over that stretch that make it the wrong way
    samples: int = 3  # scores whose median is compared at either end of the stretch
    limit: int = 2  # wrong-way reports per episode
    _driven: float = field(default=0.0, init=False)
    _seen: list = field(default_factory=list, init=False)  # (metres driven, score)
    reports: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        if self.distance <= 0 or self.rise <= 0:
            raise ValueError(f"distance and rise must be > 0, got {self.distance}, {self.rise}")
        if self.samples < 1 or self.limit < 0:
            raise ValueError(f"need samples >= 1 and limit >= 0, got {self.samples}, {self.limit}")

    def reset(self) -> None:
        self._driven = 0.0
        self._seen = []
        self.reports = 0

    def move(self, odometry: np.ndarray) -> None:
        self._driven += float(math.hypot(odometry[0], odometry[1]))

    def clear(self) -> None:
        """Forget the scores seen (the robot drives by something else for a while)."""
        self._seen = []

    def observe(self, score: float) -> bool:
        """Record a localized perception's score; whether the robot is going the wrong way
        (at most `limit` times per episode; the scores are forgotten when it is)."""
        if not math.isfinite(score) or self.reports >= self.limit:
            return False
        self._seen.append((self._driven, float(score)))
        start = [s for d, s in self._seen if d <= self._driven - self.distance + 1e-9]
        if len(start) < self.samples or len(self._seen) - len(start) < self.samples:
            return False
        self._seen = self._seen[len(start) - self.samples :]  # the stretch's first samples
        then = float(np.median(start[-self.samples :]))
        now = float(np.median([s for _, s in self._seen[-self.samples :]]))
        if now - then < self.rise:
            return False
        self.reports += 1
        self._seen = []
        return True

"""Looking around before setting off, when the goal may be behind the robot.

An episode starts on the mapped route facing the way the map run drove; when the goal lies
back along the route, everything in view costs more than where the robot stands, and a
controller that drives to the cheapest visible floor drives away from the goal (on the
tuning protocol, the previous agent succeeded in 30 % of such episodes against 57 % of the
others). So at its first localization the agent checks how the matched map costs change with
range: costs that rise away from the robot mean it faces away from the goal. Then (or
always, with `rise: null`) it turns a full circle in place, scoring each localized view by
its reference score, and turns back to the best-scoring heading before handing over to the
controller. Turning in place adds no path length, only steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pixelloop_bench.sim.camera import Intrinsics


def cost_rise(
    depth: np.ndarray, intr: Intrinsics, pixels: np.ndarray, costs: np.ndarray, min_points: int = 8
) -> float | None:
    """Slope (cost per metre) of the matched costs against the horizontal range of their live
    3D points, by least squares; None when too few points or ranges too alike to tell."""
    pixels = np.asarray(pixels, np.int64).reshape(-1, 2)
    z = depth[pixels[:, 1], pixels[:, 0]].astype(np.float64)
    x = (pixels[:, 0] - intr.cx) / intr.fx * z
    rng = np.hypot(x, z)
    ok = np.isfinite(rng) & (z > 0) & np.isfinite(costs)
    if ok.sum() < min_points or np.std(rng[ok]) < 0.2:
        return None
    return float(np.polyfit(rng[ok], np.asarray(costs, np.float64)[ok], 1)[0])


@dataclass
class LookAround:
    rise: float | None = 0.3  # look around when costs rise by more than this per metre of
    # range (None: always); an unknown rise also looks around
    turn: float = 0.1  # rad per step (the motion limit)
    tolerance: float = 0.15  # rad from the best heading at which the turn back ends
    _yaw: float = field(default=0.0, init=False)
    _turned: float = field(default=0.0, init=False)
    _state: str = field(default="undecided", init=False)
    _best: tuple[float, float | None] = field(default=(math.inf, None), init=False)
    looked: int = field(default=0, init=False)  # episodes' scans (0 or 1)

    def reset(self) -> None:
        self._yaw, self._turned, self._state = 0.0, 0.0, "undecided"
        self._best = (math.inf, None)
        self.looked = 0

    @property
    def undecided(self) -> bool:
        return self._state == "undecided"

    @property
    def active(self) -> bool:
        return self._state in ("scanning", "facing")

    @property
    def circled(self) -> bool:
        """The full circle is turned and the turn back to the best heading not begun."""
        return self._state == "scanning" and self._turned >= 2 * math.pi - 1e-6

    @property
    def best_score(self) -> float:
        return self._best[0]

    def cancel(self) -> None:
        """Skip the turn back (the agent drives elsewhere)."""
        self._state = "done"

    def move(self, odometry: np.ndarray) -> None:
        """Integrate the last step's turn (wheel odometry)."""
        turn = float(odometry[2])
        self._yaw += turn
        if self._state == "scanning":
            self._turned += abs(turn)

    def decide(self, rise: float | None) -> None:
        """At the first localization: look around if the costs rise with range (or always)."""
        if self._state != "undecided":
            return
        if self.rise is None or rise is None or rise > self.rise:
            self._state = "scanning"
            self.looked = 1
        else:
            self._state = "done"

    def observe(self, score: float) -> None:
        """A localized view's reference score at the current heading (lower is better)."""
        if self._state == "scanning" and score < self._best[0]:
            self._best = (float(score), self._yaw)

    def action(self) -> np.ndarray | None:
        """(forward, turn) while looking around, None once done."""
        if self._state == "scanning":
            if not self.circled:
                return np.array([0.0, self.turn], np.float32)
            self._state = "facing"
        if self._state == "facing":
            best = self._best[1]
            err = 0.0 if best is None else (best - self._yaw + math.pi) % (2 * math.pi) - math.pi
            if abs(err) > self.tolerance:
                return np.array([0.0, float(np.clip(err, -self.turn, self.turn))], np.float32)
            self._state = "done"
        return None

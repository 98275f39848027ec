"""A short memory of what the robot saw on the floor, carried along by wheel odometry.

The camera sees the floor only from about 1.2 m ahead (0.9 m high, 74 degree vertical field
of view), so the floor right around the robot - often where the goal is at the end - is never
in view. The memory keeps the costs of recently seen floor points (and the obstacles), moved
into the current robot frame with each step's odometry, for `horizon` steps.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np


def _cell_min(points: np.ndarray, values: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """One point per `cell` (the lowest value), to keep the memory small."""
    if len(points) == 0:
        return points, values
    keys = np.floor(points / cell).astype(np.int64)
    order = np.lexsort((values, keys[:, 1], keys[:, 0]))
    k = keys[order]
    first = np.ones(len(k), bool)
    first[1:] = (k[1:] != k[:-1]).any(axis=1)
    pick = order[first]
    return points[pick], values[pick]


@dataclass
class FloorMemory:
    horizon: int = 40  # steps a point is remembered
    cell: float = 0.1
    _frames: deque = field(default_factory=deque, init=False)

    def reset(self) -> None:
        self._frames.clear()

    def move(self, odometry: np.ndarray) -> None:
        """Re-express every remembered point in the robot frame after the step `odometry`
        (forward, left, turn) of the previous frame."""
        fwd, left, turn = (float(v) for v in odometry)
        if fwd == left == turn == 0.0:
            return
        c, s = math.cos(turn), math.sin(turn)
        rot = np.array([[c, s], [-s, c]])  # rotation by -turn
        shift = np.array([fwd, left])
        for frame in self._frames:
            for key in ("floor", "obstacles"):
                if len(frame[key]):
                    frame[key] = (frame[key] - shift) @ rot.T

    def add(self, floor: np.ndarray, costs: np.ndarray, obstacles: np.ndarray) -> None:
        ok = np.isfinite(costs)
        f, c = _cell_min(floor[ok], costs[ok], self.cell)
        o, _ = _cell_min(obstacles, np.zeros(len(obstacles)), self.cell / 2)
        self._frames.append({"floor": f, "costs": c, "obstacles": o})
        while len(self._frames) > self.horizon:
            self._frames.popleft()

    def block(self, points: np.ndarray) -> None:
        """Remember robot-frame points as obstacles the camera did not show (a heading the
        robot could not drive), for as long as the latest view is remembered."""
        if not self._frames:
            self.add(np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)))
        last = self._frames[-1]
        last["obstacles"] = np.concatenate([last["obstacles"], np.asarray(points, np.float64)])

    def floor(self) -> tuple[np.ndarray, np.ndarray]:
        if not self._frames:
            return np.zeros((0, 2)), np.zeros(0)
        return (
            np.concatenate([f["floor"] for f in self._frames]),
            np.concatenate([f["costs"] for f in self._frames]),
        )

    def obstacles(self) -> np.ndarray:
        if not self._frames:
            return np.zeros((0, 2))
        return np.concatenate([f["obstacles"] for f in self._frames])

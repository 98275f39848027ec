"""The stuck rule: when the summed displacement over the last `window` steps is below
`min_displacement`, turn in place about 45 degrees towards the side with fewer obstacles.

Only steps in which the agent asked to move forward count: a deliberate turn in place (to
face a target behind the robot) is not being stuck, and the paper's rule would otherwise
interrupt every turn longer than 15 steps."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np


@dataclass
class StuckRecovery:
    window: int = 15
    min_displacement: float = 0.1
    angle: float = math.radians(45)
    max_turn: float = 0.1
    _moves: deque = field(default_factory=deque, init=False)
    _turns_left: int = field(default=0, init=False)
    _direction: float = field(default=1.0, init=False)
    triggered: int = field(default=0, init=False)

    def reset(self) -> None:
        self._moves.clear()
        self._turns_left = 0
        self.triggered = 0

    def observe(self, odometry: np.ndarray, commanded_forward: float) -> None:
        """Record the last step's displacement (wheel odometry) if it was meant to move."""
        if commanded_forward <= 1e-3:
            return
        self._moves.append(float(math.hypot(odometry[0], odometry[1])))
        while len(self._moves) > self.window:
            self._moves.popleft()

    def stuck(self) -> bool:
        return len(self._moves) == self.window and sum(self._moves) < self.min_displacement

    def active(self) -> bool:
        return self._turns_left > 0

    def start(self, obstacles: np.ndarray) -> None:
        """Begin a recovery turn towards the freer side of the robot (robot-frame points)."""
        near = obstacles[np.linalg.norm(obstacles, axis=1) < 1.5] if len(obstacles) else obstacles
        left = int((near[:, 1] > 0).sum()) if len(near) else 0
        right = len(near) - left
        self._direction = 1.0 if left <= right else -1.0
        self._turns_left = int(math.ceil(self.angle / self.max_turn))
        self._moves.clear()
        self.triggered += 1

    def action(self) -> np.ndarray:
        self._turns_left -= 1
        return np.array([0.0, self._direction * self.max_turn], np.float32)

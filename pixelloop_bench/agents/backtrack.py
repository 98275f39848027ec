"""Going back to where the robot was last localized, when searching in place does not help.

An agent that has lost the map turns in place and retrieves map frames; if it drifted off
the mapped route before it noticed, no heading from where it stands may show a map frame it
can match, and it would turn there until the episode ends. This keeps the path the robot
drove (wheel odometry integrated in the episode's own frame, one point per `spacing` metres)
and marks the points at which it was localized. After `search_steps` steps of in-place search
(a full turn at the default limits) it retraces the path, the way it came and so free of
obstacles, to the last marked point; if the search fails there too, to the marked point before.

With `mark_matches` > 0 only a localization verified by at least that many matches marks the
path and ends a search or a retrace: an agent off the route that now and then verifies a
weak, often wrong, reference would otherwise mark the spot where it turns and never leave it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pixelloop_bench.agents.odometry_frame import integrate, to_robot


@dataclass
class Backtracker:
    spacing: float = 0.2  # metres between recorded path points
    search_steps: int = 63  # in-place search steps before retracing (2 pi / 0.1 rad)
    reach: float = 0.15  # a path point within this distance is reached
    max_points: int = 2000
    mark_matches: int = 0  # weaker localizations are ignored (0: none is)
    _pose: np.ndarray = field(default_factory=lambda: np.zeros(3), init=False)
    _path: list = field(default_factory=list, init=False)  # [x, y, localized]
    _searching: int = field(default=0, init=False)
    _goal: int | None = field(default=None, init=False)  # index of the marked point sought
    retraces: int = field(default=0, init=False)

    def reset(self) -> None:
        self._pose = np.zeros(3)
        self._path = [[0.0, 0.0, False]]
        self._searching = 0
        self._goal = None
        self.retraces = 0

    @property
    def active(self) -> bool:
        return self._goal is not None

    def move(self, odometry: np.ndarray) -> None:
        """Integrate the last step's wheel odometry (forward, left, turn in the robot frame
        before the step) and record a path point every `spacing` metres."""
        self._pose = integrate(self._pose, odometry)
        if self.active:
            return  # retracing: the path behind is consumed, not extended
        last = self._path[-1]
        if math.hypot(self._pose[0] - last[0], self._pose[1] - last[1]) >= self.spacing:
            self._path.append([self._pose[0], self._pose[1], False])
            if len(self._path) > self.max_points:
                del self._path[0]

    def localized(self, matches: int | None = None) -> None:
        """The agent verified a reference here (with `matches` matches): mark the spot and
        stop retracing, unless the reference is weaker than `mark_matches`."""
        if matches is not None and matches < self.mark_matches:
            return
        self._goal = None
        self._searching = 0
        self._path.append([self._pose[0], self._pose[1], True])
        if len(self._path) > self.max_points:
            del self._path[0]

    def searched(self, mode: str) -> None:
        """Count consecutive in-place search steps of the controller; after a full turn start
        retracing towards the last marked point (the one before it if already there)."""
        self._searching = self._searching + 1 if mode == "search" else 0
        if self.active or self._searching < self.search_steps:
            return
        self._searching = 0
        marked = [i for i, p in enumerate(self._path) if p[2]]
        here = self._pose[:2]
        far = [i for i in marked if math.dist(self._path[i][:2], here) > self.reach]
        if far:
            self._goal = far[-1]
            self.retraces += 1

    def target(self) -> np.ndarray | None:
        """The next path point to drive to, in the robot frame (x forward, y left), or None
        when not retracing. Reached points are dropped; at the marked one retracing ends."""
        while self.active:
            rel = to_robot(self._path[-1], self._pose)
            if math.hypot(*rel) > self.reach:
                return rel
            if len(self._path) - 1 <= self._goal:
                self._goal = None  # arrived: search again from here
                self._path[-1][:2] = self._pose[:2]
                return None
            self._path.pop()
        return None

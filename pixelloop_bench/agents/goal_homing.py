"""Homing on the goal point once the goal image is in sight.

The costmap leads to the goal's neighbourhood, but near it the camera no longer sees the
floor it should drive to (nothing within ~1.2 m) and the map's costs there are coarse: a robot
can pass the goal half a metre to the side and drive on along the route. The goal is a pixel
of a map frame with the map's sensor depth, so its 3D point is known in that frame's camera.
When the reference is cheap (the map says the goal is near), the live view is fitted to the
goal frame (a planar rigid fit of matched keypoints' 3D points, as the map run's visual
odometry does), directly or through the reference and the map run's odometry between it and
the goal frame, and the goal point is placed in the robot's odometry frame. The robot then
drives to it; an estimate reached without the episode ending is dropped for a while.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pixelloop_bench.agents.odometry_frame import from_robot, integrate, to_robot
from pixelloop_bench.loops.odometry import chained_pose
from pixelloop_bench.perception.types import View


def goal_point(
    depth: np.ndarray, pixel: tuple[int, int], intr, patch: int = 2
) -> np.ndarray | None:
    """Camera-frame 3D point of a pixel from the median valid depth of the (2 patch + 1)^2
    pixels around it (sensor depth has holes and speckles); None without depth there."""
    u, v = pixel
    h, w = depth.shape
    win = depth[
        max(0, v - patch) : min(h, v + patch + 1), max(0, u - patch) : min(w, u + patch + 1)
    ]
    win = win[np.isfinite(win) & (win > 0)]
    if not len(win):
        return None
    z = float(np.median(win))
    return np.array([(u - intr.cx) / intr.fx * z, (v - intr.cy) / intr.fy * z, z])


def camera_to_robot(point: np.ndarray) -> np.ndarray:
    """Camera (right, down, forward) -> robot-frame floor point (x forward, y left)."""
    return np.array([point[2], -point[0]])


def goal_in_live(
    odometry,
    live: View,
    reference: int,
    goal_frame: int,
    point: np.ndarray,
    chain: int,
    min_inliers: int = 15,
) -> np.ndarray | None:
    """Robot-frame position of the goal frame's camera-frame `point` seen from the live view:
    fitted to the goal frame directly, else through `reference` when it is within `chain`
    frames of the goal frame (the map run's odometry between them); None without a fit."""
    # no PnP fallback: a wrong goal point leads the robot astray, a missing one only leaves
    # it to the costmap
    live_features = odometry.features(live)
    t = odometry.pose(live_features, odometry.frame(goal_frame), min_inliers, fallback=False)
    if t is None and reference != goal_frame and abs(reference - goal_frame) <= chain:
        t_live_ref = odometry.pose(
            live_features, odometry.frame(reference), min_inliers, fallback=False
        )
        lo, hi = sorted((reference, goal_frame))
        steps = [None] * lo + [odometry.step(k) for k in range(lo, hi)]
        t_lo_hi = chained_pose(steps, lo, hi)
        if t_live_ref is not None and t_lo_hi is not None:
            t_ref_goal = t_lo_hi if reference == lo else np.linalg.inv(t_lo_hi)
            t = t_ref_goal @ t_live_ref  # live camera -> goal frame's
    if t is None:
        return None
    in_live = np.linalg.solve(t, np.append(point, 1.0))[:3]
    return camera_to_robot(in_live)


@dataclass
class GoalHoming:
    near: float = 3.0  # look for the goal when the reference score is below this (metres)
    chain: int = 8  # reference frames this near the goal frame may chain to it by odometry
    min_inliers: int = 15  # matched 3D points a fit of the live view must agree on
    max_range: float = 4.0  # estimates farther than this from the robot are not believed
    reach: float = 0.2  # an estimate this near that did not end the episode is dropped
    patience: int = 100  # so is one homed on for this many steps (blocked, or wrong)
    pause: int = 60  # steps without homing after an estimate was dropped
    _pose: np.ndarray = field(default_factory=lambda: np.zeros(3), init=False)
    _goal: np.ndarray | None = field(default=None, init=False)  # odometry frame
    _paused: int = field(default=0, init=False)
    _homed: int = field(default=0, init=False)  # steps homed since the last drop
    measured: int = field(default=0, init=False)
    dropped: int = field(default=0, init=False)

    def reset(self) -> None:
        self._pose = np.zeros(3)
        self._goal, self._paused, self._homed = None, 0, 0
        self.measured = self.dropped = 0

    def move(self, odometry: np.ndarray) -> None:
        self._pose = integrate(self._pose, odometry)
        self._paused = max(0, self._paused - 1)

    def wants(self, score: float) -> bool:
        """Whether a perception with this reference score should look for the goal."""
        return self._paused == 0 and score < self.near

    def measure(self, robot_xy: np.ndarray | None) -> None:
        """A new estimate of the goal (robot frame), kept if within `max_range`."""
        if robot_xy is None or float(np.hypot(*robot_xy)) > self.max_range:
            return
        self._goal = from_robot(np.asarray(robot_xy, np.float64), self._pose)
        self.measured += 1

    def target(self) -> np.ndarray | None:
        """The goal estimate in the robot frame, or None (no estimate, or it was reached
        without success or homed on for `patience` steps: dropped, homing paused)."""
        if self._goal is None or self._paused:
            return None
        rel = to_robot(self._goal, self._pose)
        self._homed += 1
        if float(np.hypot(*rel)) <= self.reach or self._homed > self.patience:
            self._goal, self._paused, self._homed = None, self.pause, 0
            self.dropped += 1
            return None
        return rel

"""The robot's own planar frame, carried by wheel odometry: integrating a step and
expressing an odometry-frame point in the robot frame (x forward, y left), and back."""

from __future__ import annotations

import math

import numpy as np


def integrate(pose: np.ndarray, odometry: np.ndarray) -> np.ndarray:
    """(x, y, yaw) after a step of wheel odometry (forward, left, turn in the robot frame
    before the step)."""
    fwd, left, turn = (float(v) for v in odometry)
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([x + c * fwd - s * left, y + s * fwd + c * left, yaw + turn])


def to_robot(point: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """An odometry-frame point in the robot frame at `pose` (x forward, y left)."""
    dx, dy = point[0] - pose[0], point[1] - pose[1]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([c * dx + s * dy, -s * dx + c * dy])


def from_robot(point: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """A robot-frame point at `pose` in the odometry frame (the inverse of `to_robot`)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([pose[0] + c * point[0] - s * point[1], pose[1] + s * point[0] + c * point[1]])

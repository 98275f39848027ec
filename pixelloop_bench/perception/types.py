"""What perception works on and returns.

A `View` is one camera image with what a robot's sensors give: RGB, sensor depth (metres, nan
where the sensor has no return) and intrinsics. Ground-truth fields (`pose`, `gt_depth`) are
filled only for backends whose name says they use ground truth (the `gt` matcher); a
learned or classical matcher must work with them set to None.

A matcher implements `match(a, b) -> Matches`: pixel correspondences between two views, each
pair (pixels_a[k], pixels_b[k]) claiming that both pixels see the same 3D point, with a
confidence in [0, 1]. Pixels are integer (u, v) = (column, row). To plug in a learned matcher,
write a class with a `name` attribute and this `match` method and register it (see
`pixelloop_bench.perception.registry`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pixelloop_bench.sim.camera import Intrinsics


@dataclass(frozen=True)
class View:
    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32 sensor depth in metres, nan = no return
    intrinsics: Intrinsics
    frame_id: str = ""  # stable id (e.g. "<run key>/<index>"), seeds noise models
    pose: np.ndarray | None = None  # (4, 4) camera-to-world; ground truth, gt backends only
    gt_depth: np.ndarray | None = None  # (H, W) rendered depth; ground truth, gt backends only


@dataclass(frozen=True)
class Matches:
    pixels_a: np.ndarray  # (N, 2) int32 (u, v) in view a
    pixels_b: np.ndarray  # (N, 2) int32 (u, v) in view b
    confidence: np.ndarray  # (N,) float32 in [0, 1]

    def __post_init__(self) -> None:
        n = len(self.pixels_a)
        if self.pixels_a.shape != (n, 2) or self.pixels_b.shape != (n, 2):
            raise ValueError(
                f"pixels must be (N, 2), got {self.pixels_a.shape}, {self.pixels_b.shape}"
            )
        if self.confidence.shape != (n,):
            raise ValueError(f"confidence must be (N,), got {self.confidence.shape}")

    def __len__(self) -> int:
        return len(self.pixels_a)

    @classmethod
    def empty(cls) -> Matches:
        return cls(np.zeros((0, 2), np.int32), np.zeros((0, 2), np.int32), np.zeros(0, np.float32))

    def swapped(self) -> Matches:
        return Matches(self.pixels_b, self.pixels_a, self.confidence)


class Matcher(Protocol):
    """Pixel correspondences between two views."""

    name: str

    def match(self, a: View, b: View) -> Matches: ...


class DepthModel(Protocol):
    """Sensor depth from rendered depth (e.g. a RealSense-like noise model)."""

    name: str

    def __call__(self, gt_depth: np.ndarray, frame_id: str) -> np.ndarray: ...


def uses_ground_truth(matcher: Matcher) -> bool:
    """Whether the matcher gets poses and rendered depth (the `gt` backend, or one that says
    so with a `uses_ground_truth` attribute)."""
    return bool(getattr(matcher, "uses_ground_truth", matcher.name == "gt"))

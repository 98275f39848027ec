"""A recorded mapping run, loaded lazily: metadata up front, images one frame at a time."""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import cv2
import numpy as np

from pixelloop_bench.mapping.recorder import RUN_FILE, ensure_run
from pixelloop_bench.mapping.route import RouteConfig
from pixelloop_bench.paths import cache_root
from pixelloop_bench.scenes.scene import Scene
from pixelloop_bench.sim.camera import Intrinsics, SensorSettings


@dataclass(frozen=True)
class MapFrame:
    index: int
    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32 metres, nan where there is no return
    instance: np.ndarray  # (H, W) int32, -1 where nothing is hit
    pose: np.ndarray  # (4, 4) camera-to-world


class MapRun:
    """Frames of one mapping run; nothing but metadata is held in memory."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        try:
            self.meta = json.loads((self.root / RUN_FILE).read_text())
        except FileNotFoundError as exc:
            raise FileNotFoundError(f"{self.root} is not a recorded mapping run") from exc

    @property
    def key(self) -> str:
        return self.root.name

    @property
    def scene_name(self) -> str:
        return self.meta["scene"]

    @cached_property
    def sensor(self) -> SensorSettings:
        return SensorSettings(**self.meta["sensor"])

    @cached_property
    def intrinsics(self) -> Intrinsics:
        return Intrinsics(**self.meta["intrinsics"])

    def __len__(self) -> int:
        return len(self.meta["frames"])

    @cached_property
    def poses(self) -> np.ndarray:
        """(N, 4, 4) camera-to-world poses."""
        return np.array([f["pose"] for f in self.meta["frames"]]).reshape(-1, 4, 4)

    @cached_property
    def states(self) -> np.ndarray:
        """(N, 3) robot x, y, yaw per frame."""
        return np.array([f["state"] for f in self.meta["frames"]])

    @cached_property
    def arclength(self) -> np.ndarray:
        """(N,) metres driven from the start of the run to each frame."""
        return np.array([f["arclength"] for f in self.meta["frames"]])

    @cached_property
    def subtrajectory(self) -> np.ndarray:
        return np.array([f["subtrajectory"] for f in self.meta["frames"]])

    @cached_property
    def steps(self) -> np.ndarray:
        """(S, 3) every step of the drive (x, y, yaw)."""
        return np.array(self.meta["steps"])

    @property
    def stats(self) -> dict:
        return self.meta["stats"]

    def route_distance(self, i: int, j: int) -> float:
        """Metres along the run between frames i and j (the way a map without loops leads)."""
        return float(abs(self.arclength[j] - self.arclength[i]))

    def _check(self, i: int) -> int:
        if not 0 <= i < len(self):
            raise IndexError(f"frame {i} out of range for a run of {len(self)} frames")
        return int(i)

    def _read(self, kind: str, i: int) -> np.ndarray:
        path = self.root / kind / f"{self._check(i):05d}.png"
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise OSError(f"cannot read {path}")
        return img

    def rgb(self, i: int) -> np.ndarray:
        return np.ascontiguousarray(self._read("rgb", i)[:, :, ::-1])

    def depth(self, i: int) -> np.ndarray:
        """Rendered (ground-truth) depth in metres, nan where there is no return."""
        d = self._read("depth", i).astype(np.float32) / float(self.meta["depth_scale"])
        d[d <= 0] = np.nan
        return d

    def instance(self, i: int) -> np.ndarray:
        return self._read("instance", i).astype(np.int32) - 1

    def frame(self, i: int) -> MapFrame:
        return MapFrame(int(i), self.rgb(i), self.depth(i), self.instance(i), self.poses[i])


def load_map_run(
    scene: Scene,
    sensor: SensorSettings | None = None,
    config: RouteConfig | None = None,
    cache_dir: str | Path | None = None,
) -> MapRun:
    """The scene's mapping run for these sensor settings, recorded into the cache if needed."""
    sensor = sensor or SensorSettings()
    config = config or RouteConfig.for_scene(scene)
    return MapRun(ensure_run(scene, config, sensor, cache_root(cache_dir)))

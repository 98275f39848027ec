"""The Gymnasium environment: a camera on a kinematic unicycle in a built scene.

Observation: rgb (H, W, 3) uint8, depth (H, W) float32 z-depth in metres (0 where nothing is
hit), instance (H, W) int32 instance ids (-1 where nothing is hit). Action: (forward metres,
turn radians) per step within `action_space`; actions outside it are clipped to it (the
Gymnasium convention) and counted in `info["clipped_steps"]`. The episode terminates when the
geodesic distance to the goal is at most the success radius, and is truncated after max_steps.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from pixelloop_bench.scenes.scene import Scene, load_scene
from pixelloop_bench.sim.camera import Intrinsics, camera_pose, pose_yaw
from pixelloop_bench.sim.kinematics import MotionLimits, unicycle_step
from pixelloop_bench.sim.renderer import Frame, Renderer

GOAL_SNAP_DISTANCE = 0.5  # metres a goal may lie off the navigable grid


class PixelLoopNavEnv(gymnasium.Env):
    """Point-goal navigation in a PixelLoop-Bench scene (see module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scene: str | Path | Scene = "bench_0",
        width: int = 160,
        height: int = 120,
        hfov: float = 90.0,
        camera_height: float = 0.9,
        max_steps: int = 750,
        success_radius: float = 0.5,
        limits: MotionLimits | None = None,
        cache_dir: str | Path | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if max_steps < 1 or success_radius <= 0:
            raise ValueError(
                f"need max_steps >= 1 and success_radius > 0, got {max_steps}, {success_radius}"
            )
        self.scene = scene if isinstance(scene, Scene) else load_scene(scene, cache_dir)
        self.intrinsics = Intrinsics.from_hfov(width, height, hfov)
        self.camera_height = camera_height
        self.max_steps = max_steps
        self.success_radius = success_radius
        self.limits = limits = limits or MotionLimits()
        self.render_mode = render_mode
        self.grid = self.scene.navgrid
        self.oracle = self.scene.oracle
        self.renderer = Renderer(self.scene.render_bodies(), self.intrinsics)
        n_instances = len(self.scene.bodies)
        self.observation_space = spaces.Dict(
            {
                "rgb": spaces.Box(0, 255, (height, width, 3), np.uint8),
                "depth": spaces.Box(0.0, self.renderer.far, (height, width), np.float32),
                "instance": spaces.Box(-1, max(n_instances - 1, 0), (height, width), np.int32),
                # wheel odometry of the last step, in the robot frame before it: forward and
                # left metres, turn radians (zeros after reset)
                "odometry": spaces.Box(-1.0, 1.0, (3,), np.float32),
            }
        )
        self.action_space = spaces.Box(
            np.array([0.0, -limits.max_turn], np.float32),
            np.array([limits.max_forward, limits.max_turn], np.float32),
        )
        self._state: tuple[float, float, float] | None = None
        self._goal: np.ndarray | None = None
        self._steps = 0
        self._clipped = 0
        self._closed = False
        self._frame: Frame | None = None

    # --- episode control ------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict, dict]:
        self._check_open()
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"start", "goal"}
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; allowed: start, goal")
        start = self._parse_start(options["start"]) if "start" in options else None
        goal = self._parse_goal(options["goal"]) if "goal" in options else None
        if start is None:
            start = self._sample_start(goal)
        if goal is None:
            goal = self._sample_goal(start)
        sx, sy, _ = start
        if self.oracle.island(goal) != self.oracle.island((sx, sy)):
            raise ValueError(
                f"goal {goal[:2].round(3).tolist()} is on island {self.oracle.island(goal)}, start "
                f"({sx:.3f}, {sy:.3f}) on island {self.oracle.island((sx, sy))}: unreachable"
            )
        self._state, self._goal, self._steps, self._clipped = start, goal, 0, 0
        return self._observe(np.zeros(3, np.float32)), self._info(collided=False)

    def step(self, action) -> tuple[dict, float, bool, bool, dict]:
        """One action, (forward metres, turn radians). An action outside the action space is
        clipped to it (the Gymnasium convention for a Box); `info["clipped_steps"]` counts
        the episode's clipped steps."""
        self._check_open()
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        act = np.asarray(action, dtype=np.float64).reshape(-1)
        if act.shape != (2,) or not np.all(np.isfinite(act)):
            raise ValueError(f"action must be 2 finite numbers (forward, turn), got {action!r}")
        forward = float(np.clip(act[0], 0.0, self.limits.max_forward))
        turn = float(np.clip(act[1], -self.limits.max_turn, self.limits.max_turn))
        self._clipped += (forward, turn) != (float(act[0]), float(act[1]))
        x, y, yaw = self._state
        res = unicycle_step(self.grid, x, y, yaw, forward, turn)
        self._state = (res.x, res.y, res.yaw)
        self._steps += 1
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = res.x - x, res.y - y
        odometry = np.array([c * dx + s * dy, -s * dx + c * dy, res.yaw - yaw], np.float32)
        odometry[2] = (odometry[2] + math.pi) % (2 * math.pi) - math.pi
        obs = self._observe(odometry)
        info = self._info(collided=res.collided)
        info["displacement"] = math.hypot(res.x - x, res.y - y)
        terminated = info["geodesic_distance"] <= self.success_radius
        truncated = (not terminated) and self._steps >= self.max_steps
        return obs, 0.0, bool(terminated), bool(truncated), info

    def render(self) -> np.ndarray | None:
        if self.render_mode == "rgb_array" and self._frame is not None:
            return self._frame.rgb.copy()
        return None

    def close(self) -> None:
        if not self._closed:
            self.renderer.close()
        self._closed = True

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("the environment is closed: make a new one to go on")

    # --- helpers ----------------------------------------------------------------------------

    @property
    def pose(self) -> tuple[float, float, float]:
        """The robot's ground-truth (x, y, yaw): for metrics and privileged agents only."""
        return self._state

    @property
    def rendered_depth(self) -> np.ndarray:
        """Rendered depth of the last observation: ground truth, for privileged use only."""
        return self._frame.depth

    @property
    def camera_pose(self) -> np.ndarray:
        x, y, yaw = self._state
        return camera_pose(x, y, yaw, self.grid.ground_z + self.camera_height)

    def _observe(self, odometry: np.ndarray) -> dict:
        self._frame = self.renderer.render(self.camera_pose)
        f = self._frame
        return {"rgb": f.rgb, "depth": f.depth, "instance": f.instance, "odometry": odometry}

    def _info(self, collided: bool) -> dict:
        x, y, yaw = self._state
        return {
            "pose": (x, y, yaw),
            "camera_pose": self.camera_pose,
            "goal": self._goal.copy(),
            "geodesic_distance": self.oracle.geodesic_distance((x, y), self._goal),
            "collided": bool(collided),
            "steps": self._steps,
            "clipped_steps": self._clipped,
        }

    def _parse_start(self, start) -> tuple[float, float, float]:
        arr = np.asarray(start, dtype=np.float64)
        if arr.shape == (4, 4):
            x, y, yaw = arr[0, 3], arr[1, 3], pose_yaw(arr)
        elif arr.shape == (3,):
            x, y, yaw = arr
        else:
            raise ValueError(f"start must be (x, y, yaw) or a 4x4 camera pose, got {start!r}")
        if not np.all(np.isfinite([x, y, yaw])):
            raise ValueError(f"start must be finite, got {start!r}")
        if not self.oracle.is_navigable((x, y)):
            near = self.oracle.snap_point((x, y), max_dist=2.0)
            hint = (
                f"the nearest navigable point is {np.linalg.norm(near[:2] - (x, y)):.2f} m away"
                if near is not None
                else "nothing navigable within 2 m"
            )
            raise ValueError(f"start ({x:.3f}, {y:.3f}) is not navigable: {hint}")
        return (float(x), float(y), float(yaw))

    def _parse_goal(self, goal) -> np.ndarray:
        arr = np.asarray(goal, dtype=np.float64).reshape(-1)
        if arr.shape not in ((2,), (3,)) or not np.all(np.isfinite(arr)):
            raise ValueError(f"goal must be a finite point (x, y) or (x, y, z), got {goal!r}")
        snapped = self.oracle.snap_point(arr[:2], max_dist=GOAL_SNAP_DISTANCE)
        if snapped is None:
            raise ValueError(
                f"goal {arr[:2].round(3).tolist()} is more than "
                f"{GOAL_SNAP_DISTANCE} m from any navigable cell"
            )
        return (
            np.array([arr[0], arr[1], self.grid.ground_z])
            if self.oracle.is_navigable(arr[:2])
            else np.asarray(snapped, dtype=np.float64)
        )

    def _sample_start(self, goal: np.ndarray | None) -> tuple[float, float, float]:
        island = None if goal is None else self.oracle.island(goal)
        p = self.oracle.sample_navigable(self.np_random, island=island)
        return (float(p[0]), float(p[1]), float(self.np_random.uniform(-math.pi, math.pi)))

    def _sample_goal(self, start: tuple[float, float, float], min_distance: float = 1.0):
        island = self.oracle.island(start[:2])
        for _ in range(100):
            g = self.oracle.sample_navigable(self.np_random, island=island)
            if self.oracle.geodesic_distance(start[:2], g) >= min_distance:
                return np.asarray(g, dtype=np.float64)
        raise ValueError(f"no goal at least {min_distance} m from the start on its island")

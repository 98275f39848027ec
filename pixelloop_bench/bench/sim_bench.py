"""Simulator benchmarks: env.step against raw rendering of the same view, scene build time,
distance-field time. Timings are medians over repeats, ratios measured side by side."""

from __future__ import annotations

import math
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from pixelloop_bench.scenes.build import ensure_built
from pixelloop_bench.scenes.scene import Scene, load_scene, resolve_spec
from pixelloop_bench.sim.env import PixelLoopNavEnv
from pixelloop_bench.sim.geodesic import GeodesicOracle
from pixelloop_bench.sim.quiet_pybullet import pybullet


def _policy(step: int, depth: np.ndarray) -> np.ndarray:
    """A fixed wander that mostly avoids walls: forward with a slowly changing turn, turning
    in place when the centre of the view is closer than 0.6 m."""
    h, w = depth.shape
    centre = depth[h // 3 : 2 * h // 3, w // 3 : 2 * w // 3]
    if (centre[centre > 0] < 0.6).any():
        return np.array([0.0, 0.1], np.float32)
    return np.array([0.05, 0.08 * math.sin(step / 25.0)], np.float32)


def step_vs_render(scene: Scene, width: int, height: int, steps: int = 300) -> dict:
    """Median env.step time and median raw getCameraImage time at the same poses."""
    env = PixelLoopNavEnv(scene, width=width, height=height, max_steps=10**9)
    obs, _ = env.reset(seed=0)
    step_t, raw_t = [], []
    collisions = 0
    for k in range(steps):
        action = _policy(k, obs["depth"])
        t0 = time.perf_counter()
        obs, _, _, _, info = env.step(action)
        t1 = time.perf_counter()
        collisions += info["collided"]
        env.renderer.render_raw(env.camera_pose)
        t2 = time.perf_counter()
        step_t.append(t1 - t0)
        raw_t.append(t2 - t1)
    env.close()
    return {
        "step_ms": 1e3 * float(np.median(step_t)),
        "raw_ms": 1e3 * float(np.median(raw_t)),
        "ratio": float(np.sum(step_t) / np.sum(raw_t)),
        "collided": collisions / steps,
    }


def build_time(name: str) -> float:
    """Seconds to build a scene and its nav grid into an empty cache."""
    spec = resolve_spec(name)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        ensure_built(spec, Path(tmp))
        return time.perf_counter() - t0


def distance_field_time(scene: Scene, goals: int = 20) -> float:
    """Median seconds per uncached distance field."""
    oracle = GeodesicOracle(scene.navgrid, cache_size=0)
    rng = np.random.default_rng(0)
    times = []
    for _ in range(goals):
        g = oracle.sample_navigable(rng)
        t0 = time.perf_counter()
        oracle.distance_field(g)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def run_sim_bench(name: str, cache_dir=None, repeats: int = 5) -> str:
    scene = load_scene(name, cache_dir)
    lines = [
        f"# Simulator benchmark ({name})",
        "",
        f"Machine: {platform.processor() or platform.machine()}, Python "
        f"{platform.python_version()}, pybullet API {pybullet.getAPIVersion()}. "
        f"Medians over {repeats} repeats; the ratio is env.step time over raw "
        "getCameraImage time for the same poses in the same run.",
        "",
        "| resolution | env.step ms | raw render ms | ratio | steps/s | steps collided |",
        "|---|---|---|---|---|---|",
    ]
    for w, h in ((160, 120), (320, 240)):
        runs = [step_vs_render(scene, w, h) for _ in range(repeats)]
        med = {k: float(np.median([r[k] for r in runs])) for k in runs[0]}
        lines.append(
            f"| {w}x{h} | {med['step_ms']:.2f} | {med['raw_ms']:.2f} | {med['ratio']:.3f} | "
            f"{1e3 / med['step_ms']:.0f} | {100 * med['collided']:.0f}% |"
        )
    builds = [build_time(name) for _ in range(max(1, repeats // 2))]
    fields = [distance_field_time(scene) for _ in range(repeats)]
    grid = scene.navgrid
    lines += [
        "",
        f"Scene build from scratch (generate, texture, write, nav grid): "
        f"{np.median(builds):.2f} s (median of {len(builds)}).",
        f"Nav grid {grid.shape[1]}x{grid.shape[0]} cells of {grid.cell_size} m, "
        f"{grid.area():.0f} m^2 navigable.",
        f"distance_field (fast marching, uncached): {1e3 * np.median(fields):.1f} ms median.",
        "",
    ]
    return "\n".join(lines)

"""Mapping-run benchmark: time to plan and to record one benchmark run, and its size."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from pixelloop_bench.mapping.recorder import record_run
from pixelloop_bench.mapping.route import RouteConfig, plan_route
from pixelloop_bench.scenes.scene import load_scene
from pixelloop_bench.sim.camera import SensorSettings


def _size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def run_mapping_bench(name: str, cache_dir=None, repeats: int = 3) -> str:
    scene = load_scene(name, cache_dir)
    config = RouteConfig.for_scene(scene)
    plan_t, route = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        route = plan_route(scene, config)
        plan_t.append(time.perf_counter() - t0)
    lines = [
        f"## Mapping run ({name})",
        "",
        f"Route: {route.stats['length_m']:.1f} m, {len(route.frames)} frames, planned in "
        f"{np.median(plan_t):.2f} s (median of {repeats}; attempt {route.stats['attempt']}).",
        "",
        "| resolution | record s | per frame ms | size on disk MB |",
        "|---|---|---|---|",
    ]
    for w, h in ((160, 120), (320, 240)):
        times, size = [], 0
        for _ in range(repeats):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                record_run(scene, route, SensorSettings(w, h), Path(tmp))
                times.append(time.perf_counter() - t0)
                size = _size(Path(tmp))
        med = float(np.median(times))
        lines.append(
            f"| {w}x{h} | {med:.2f} | {1e3 * med / len(route.frames):.1f} | {size / 1e6:.1f} |"
        )
    return "\n".join(lines + [""])

"""Loop-source timings: seconds per scene for each source at each resolution, measured afresh
(never from the loop cache; the mapping runs themselves come from the run cache)."""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Sequence
from pathlib import Path

from pixelloop_bench.loops.registry import get_loop_source
from pixelloop_bench.mapping.maprun import load_map_run
from pixelloop_bench.scenes.scene import load_scene
from pixelloop_bench.sim.camera import SensorSettings

RESOLUTIONS = ((160, 120), (320, 240))


def time_sources(
    scene_name: str,
    sensor: SensorSettings,
    depth_name: str = "noisy",
    cache_dir: str | Path | None = None,
) -> list[dict]:
    """A row per source: frames, pairs, seconds (and the detector's stage times)."""
    run = load_map_run(load_scene(scene_name, cache_dir), sensor, cache_dir=cache_dir)
    sources = {
        "none": get_loop_source("none"),
        "gt-covisibility": get_loop_source("gt-covisibility"),
        "detected": get_loop_source("detected", depth=depth_name),
    }
    rows = []
    for name, source in sources.items():
        t0, c0 = time.perf_counter(), time.process_time()
        loops = source.detect(run)
        cpu = time.process_time() - c0
        rows.append(
            {
                "scene": scene_name,
                "resolution": f"{sensor.width}x{sensor.height}",
                "source": name,
                "frames": len(run),
                "pairs": len(loops),
                "seconds": round(time.perf_counter() - t0, 2),
                "cpu_s": round(cpu, 2),
                "features_s": loops.stats.get("feature_seconds"),
                "verify_s": loops.stats.get("verify_seconds"),
                "candidates": loops.stats.get("candidates", loops.stats.get("pose_candidates")),
            }
        )
    return rows


def run_loops_bench(
    scenes: Sequence[str] = ("bench_0",),
    resolutions: Sequence[tuple[int, int]] = RESOLUTIONS,
    depth_name: str = "noisy",
    cache_dir: str | Path | None = None,
) -> str:
    """Markdown table of loop-source times per scene and resolution."""
    rows = [
        row
        for w, h in resolutions
        for name in scenes
        for row in time_sources(name, SensorSettings(w, h), depth_name, cache_dir)
    ]
    cols = list(rows[0]) if rows else []
    lines = [
        "# Loop-source timings",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs "
        f"(shared with other work while measured); depth model for `detected`: {depth_name}. "
        "`seconds` is wall-clock per scene, measured afresh (not from the loop cache); `cpu_s` "
        "is this process's CPU time (all its threads), less sensitive to a busy machine.",
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "---|" * len(cols),
    ]
    for r in rows:
        lines.append("| " + " | ".join("-" if r[c] is None else str(r[c]) for c in cols) + " |")
    return "\n".join(lines) + "\n"

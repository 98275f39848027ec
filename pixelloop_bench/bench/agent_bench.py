"""Agent speed on one core: the PixelLoop agent (or any agent file) driven through the same
episodes several times in one process, one OpenCV/torch thread, after a warm-up run that fills
the per-scene caches (map-frame features, global descriptors, goal plans).

Episodes are deterministic in one process (RANSAC is reseeded per episode), so every repeat is
the same workload; figures are medians over repeats, and several agent files are timed
interleaved episode by episode so that their ratio is measured side by side.

The machines are shared, and their speed drifts from one day to the next: the section also
times the live matcher's feature extraction on a fixed image before and after the repeats
(`calibration_ms`), so that steps/s from different days can be compared through it.
"""

from __future__ import annotations

import os
import platform
import time

import cv2
import numpy as np

from pixelloop_bench.agents.pixelloop import STAGES
from pixelloop_bench.eval.pipeline import EvalOptions, agent_specs
from pixelloop_bench.eval.runner import EpisodeRunner
from pixelloop_bench.eval.workers import single_threaded
from pixelloop_bench.protocol.schema import load_protocol

SIM_STAGES = ("render", "sensor")
PERCEPTION_STAGES = ("features", "localize", "match", "costmap")


def calibration_image(width: int = 160, height: int = 120) -> np.ndarray:
    """A fixed RGB image with texture at several scales (seeded noise, blurred), so that the
    detector does the work of a textured indoor view."""
    rng = np.random.default_rng(0)
    grey = np.zeros((height, width), np.float32)
    for sigma in (1.0, 3.0, 8.0):
        noise = rng.standard_normal((height, width)).astype(np.float32)
        grey += cv2.GaussianBlur(noise, (0, 0), sigma) * sigma
    grey = (grey - grey.min()) / (grey.max() - grey.min())
    return np.repeat((255 * grey).astype(np.uint8)[..., None], 3, axis=2)


CALIBRATION_KEYPOINTS = 700  # the PixelLoop agent's live matcher (baselines/pixelloop.yaml)


def calibration_view():
    """`calibration_image` as a View and the live matcher that describes it (classical SIFT,
    `CALIBRATION_KEYPOINTS`, the matcher's default upscaling)."""
    from pixelloop_bench.perception.classical import ClassicalMatcher
    from pixelloop_bench.perception.types import View
    from pixelloop_bench.sim.camera import Intrinsics

    image = calibration_image()
    intr = Intrinsics.from_hfov(image.shape[1], image.shape[0], 90.0)
    view = View(image, np.ones(image.shape[:2], np.float32), intr, "calibration")
    return view, ClassicalMatcher(max_features=CALIBRATION_KEYPOINTS)


def calibration_ms(repeats: int = 20) -> float:
    """Median milliseconds of the live feature extraction of `calibration_view`, one thread."""
    view, matcher = calibration_view()
    matcher.features(view)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        matcher.features(view)
        times.append(time.perf_counter() - t)
    return 1e3 * float(np.median(times))


def repeat_figures(records: list[dict]) -> dict[str, float]:
    """Steps, successes and per-step milliseconds of each stage over one repeat's episodes;
    `agent_steps_per_s` counts the agent's stages only, `loop_steps_per_s` adds the
    simulator (rendering and the depth sensor model). An agent that perceives every k-th
    step (`agent_stats["perceived"]`) also gets perceptions per step and the milliseconds of
    one perception (its perception stages over the perceptions)."""
    steps = sum(r["steps"] for r in records)
    perceived = sum(r.get("agent_stats", {}).get("perceived", 0) for r in records)
    seconds = {k: sum(r["timings"].get(k, 0.0) for r in records) for k in SIM_STAGES + STAGES}
    agent = sum(seconds[k] for k in STAGES)
    out = {"steps": float(steps), "successes": float(sum(r["success"] for r in records))}
    out.update({f"{k}_ms": 1e3 * v / max(1, steps) for k, v in seconds.items()})
    out["agent_steps_per_s"] = steps / agent if agent else float("nan")
    out["loop_steps_per_s"] = steps / (agent + sum(seconds[k] for k in SIM_STAGES))
    out["perceptions_per_step"] = perceived / max(1, steps)
    perception = sum(seconds[k] for k in PERCEPTION_STAGES)
    out["perception_ms"] = 1e3 * perception / perceived if perceived else float("nan")
    return out


def agent_speed(
    agent_files: tuple[str, ...],
    protocol_path: str,
    episodes: int,
    loop_source: str,
    repeats: int,
    cache_dir=None,
) -> dict[str, list[dict[str, float]]]:
    """Per agent file, one `repeat_figures` dict per repeat (after one warm-up run)."""
    single_threaded()
    protocol = load_protocol(protocol_path)
    chosen = protocol.episodes[:episodes]
    opts = EvalOptions(protocol=protocol_path, agents=agent_files, loop_sources=(loop_source,))
    runners = {
        path: EpisodeRunner(spec, protocol, cache_dir)
        for path, spec in zip(agent_files, agent_specs(opts), strict=True)
    }
    for runner in runners.values():
        for ep in chosen:
            runner(ep)
    figures: dict[str, list[dict[str, float]]] = {path: [] for path in agent_files}
    for _ in range(repeats):
        records: dict[str, list[dict]] = {path: [] for path in agent_files}
        for ep in chosen:  # agents take turns episode by episode: they share the same load
            for path, runner in runners.items():
                records[path].append(runner(ep))
        for path in agent_files:
            figures[path].append(repeat_figures(records[path]))
    for runner in runners.values():
        runner.close()
    return figures


def run_agent_bench(
    agent_files: tuple[str, ...] = ("baselines/pixelloop.yaml",),
    protocol_path: str = "episodes/validation.json",
    episodes: int = 3,
    loop_source: str = "detected",
    repeats: int = 3,
    cache_dir=None,
) -> str:
    """The agent speed section of results/bench.md."""
    load = os.getloadavg()[0]
    single_threaded()
    before = calibration_ms()
    figures = agent_speed(agent_files, protocol_path, episodes, loop_source, repeats, cache_dir)
    after = calibration_ms()
    base = figures[agent_files[0]]
    upscale = calibration_view()[1].params.upscale
    cols = [f"{k}_ms" for k in SIM_STAGES + STAGES]
    lines = [
        f"## Agent speed, one core ({protocol_path}, first {episodes} episodes, "
        f"loops {loop_source})",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, load "
        f"average {load:.1f} at start. One process, one thread; medians over {repeats} "
        "repeats of the same episodes after a warm-up run (caches filled), the agent files "
        "taking turns episode by episode. agent steps/s "
        "counts the agent's stages only, loop steps/s adds rendering and the depth sensor. "
        "ratio: agent steps/s over the first row's, per repeat, median. perceptions/step: "
        "the share of steps the agent perceives on (the others drive on its floor memory); "
        "perception ms: features, localize, match and costmap of one perception; the stage "
        "columns are per step.",
        "",
        f"Machine speed: the live feature extraction (SIFT, {CALIBRATION_KEYPOINTS} keypoints, "
        f"{upscale}x upscaled) of a fixed 160 x 120 image took "
        f"{before:.1f} ms before the repeats and {after:.1f} ms after (median of 20): compare "
        "steps/s from different days through it.",
        "",
        "| agent file | steps | successes | agent steps/s | loop steps/s | ratio | "
        "perceptions/step | perception ms | "
        + " | ".join(c.replace("_ms", " ms") for c in cols)
        + " |",
        "|" + "---|" * (8 + len(cols)),
    ]
    for path, runs in figures.items():
        med = {k: float(np.median([r[k] for r in runs])) for k in runs[0]}
        ratio = np.median(
            [
                r["agent_steps_per_s"] / b["agent_steps_per_s"]
                for r, b in zip(runs, base, strict=True)
            ]
        )
        lines.append(
            f"| {path} | {med['steps']:.0f} | {med['successes']:.0f}/{episodes} | "
            f"{med['agent_steps_per_s']:.1f} | {med['loop_steps_per_s']:.1f} | {ratio:.2f} | "
            f"{med['perceptions_per_step']:.2f} | {med['perception_ms']:.1f} | "
            + " | ".join(f"{med[c]:.1f}" for c in cols)
            + " |"
        )
    return "\n".join(lines + [""])

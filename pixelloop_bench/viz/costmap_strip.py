"""What a costmap agent saw along an episode: a strip of sampled perception steps (rows), each
with the live RGB image, the live (query) costmap over it, and the map frame the agent chose as
reference with that frame's costmap for the goal. One colour scale for the whole strip (blue =
near the goal, red = far; grey = no depth or no estimate).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from pixelloop_bench.topo.pictures import overlay


@dataclass
class StripRecorder:
    """An `observe` hook for `run_episode`: keeps every perception of an agent whose `debug`
    holds `costmap`, `perceived` and `reference` (the PixelLoop agent's)."""

    rows: list[dict] = field(default_factory=list)

    def __call__(self, step: int, observation: dict, agent) -> None:
        debug = getattr(agent, "debug", {})
        if not debug.get("perceived"):
            return
        ref = debug.get("reference")
        plan = getattr(agent, "plan", None)
        self.rows.append(
            {
                "step": step,
                "rgb": np.asarray(observation["rgb"]).copy(),
                "costmap": np.asarray(debug["costmap"], np.float32).copy(),
                "reference": ref,
                "reference_costmap": None if ref is None or plan is None else plan.costmap(ref),
            }
        )


def costmap_strip(rows: list[dict], run, title: str = "", count: int = 8) -> np.ndarray:
    """(H', W', 3) uint8 RGB strip of `count` recorded rows spread evenly over the episode;
    `run`: the map run (reference images)."""
    if not rows:
        raise ValueError("no perception steps were recorded")
    pick = np.unique(np.linspace(0, len(rows) - 1, min(count, len(rows))).round().astype(int))
    rows = [rows[i] for i in pick]
    h, w = rows[0]["rgb"].shape[:2]
    finite = [r["costmap"][np.isfinite(r["costmap"])] for r in rows]
    finite += [c[np.isfinite(c)] for c in (r["reference_costmap"] for r in rows) if c is not None]
    values = np.concatenate(finite) if finite else np.zeros(0)
    vmax = float(np.percentile(values, 99)) if len(values) else 1.0
    pad = 34
    labels = ["live rgb", "live costmap", "reference frame", "its costmap"]
    canvas = np.full((pad + len(rows) * (h + 2), len(labels) * (w + 2), 3), 255, np.uint8)
    _text(canvas, title, (2, 13))
    for c, label in enumerate(labels):
        _text(canvas, label, (c * (w + 2) + 2, 29))
    blank = np.full((h, w, 3), 200, np.uint8)
    for r, row in enumerate(rows):
        ref = row["reference"]
        ref_rgb = run.rgb(ref) if ref is not None else blank
        tiles = [
            row["rgb"],
            overlay(row["rgb"], row["costmap"], vmax),
            ref_rgb,
            overlay(ref_rgb, row["reference_costmap"], vmax) if ref is not None else blank,
        ]
        y = pad + r * (h + 2)
        for c, img in enumerate(tiles):
            img = np.ascontiguousarray(img)
            if c == 0:
                _text(img, f"step {row['step']}", (2, h - 4), (255, 255, 255))
            if c == 2:
                _text(img, "lost" if ref is None else f"#{ref}", (2, h - 4), (255, 255, 255))
            canvas[y : y + h, c * (w + 2) : c * (w + 2) + w] = img
    return canvas


def _text(img: np.ndarray, text: str, org: tuple[int, int], colour=(0, 0, 0)) -> None:
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.35, colour, 1, cv2.LINE_AA)

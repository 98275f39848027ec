"""Pictures of costmaps for one goal: a grid of map frames (rows) showing the RGB image and the
costmaps as colour overlays (columns: geodesic reference, then each predicted map, e.g. without
and with loops), on one colour scale per picture (blue = near the goal, red = far; grey = no
depth or unreachable). The goal pixel is ringed in its frame."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import cv2
import numpy as np

from pixelloop_bench.mapping.maprun import MapRun

_GREY = np.array([90, 90, 90], np.uint8)


def overlay(rgb: np.ndarray, cost: np.ndarray, vmax: float, alpha: float = 0.65) -> np.ndarray:
    """RGB image blended with a colour map of `cost` in [0, vmax]; non-finite costs grey."""
    ok = np.isfinite(cost)
    norm = np.zeros(cost.shape, np.uint8)
    norm[ok] = np.clip(cost[ok] / max(vmax, 1e-9) * 255, 0, 255).astype(np.uint8)
    colour = cv2.applyColorMap(norm, cv2.COLORMAP_JET)[..., ::-1]
    out = (alpha * colour + (1 - alpha) * rgb).astype(np.uint8)
    out[~ok] = (0.5 * rgb[~ok] + 0.5 * _GREY).astype(np.uint8)
    return out


def goal_picture(
    run: MapRun,
    goal,
    costmaps: Mapping[str, np.ndarray],
    frames: Sequence[int] | None = None,
    rows: int = 6,
    per_frame: bool = False,
) -> np.ndarray:
    """(H', W', 3) uint8 grid: one row per frame (default: `rows` frames spread over the run,
    plus the goal frame), columns RGB then each entry of `costmaps` ((F, H, W) each, in order;
    put the reference first). One colour scale for the whole picture, or with `per_frame`
    each map's own range per frame (min to max: shows where its lowest costs are)."""
    n = len(run)
    if frames is None:
        frames = sorted({*np.linspace(0, n - 1, rows).round().astype(int).tolist(), goal.frame})
    first = next(iter(costmaps.values()))
    finite = np.concatenate([c[frames][np.isfinite(c[frames])] for c in costmaps.values()])
    vmax = float(np.percentile(finite, 99)) if len(finite) else 1.0
    h, w = first.shape[1:]
    pad = 18
    labels = ["rgb", *costmaps]
    canvas = np.full((pad + len(frames) * (h + 2), len(labels) * (w + 2), 3), 255, np.uint8)
    for c, label in enumerate(labels):
        cv2.putText(
            canvas,
            label[:24],
            (c * (w + 2) + 2, 13),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.4,
            (0, 0, 0),
            1,
            cv2.LINE_AA,
        )
    for r, f in enumerate(frames):
        rgb = run.rgb(f)
        tiles = [rgb]
        for cm in costmaps.values():
            cost = cm[f]
            if per_frame and np.isfinite(cost).any():
                low, high = np.min(cost[np.isfinite(cost)]), np.max(cost[np.isfinite(cost)])
                tiles.append(overlay(rgb, cost - low, high - low))
            else:
                tiles.append(overlay(rgb, cost, vmax))
        y = pad + r * (h + 2)
        for c, img in enumerate(tiles):
            img = np.ascontiguousarray(img)
            if f == goal.frame:
                cv2.circle(
                    img, tuple(int(x) for x in goal.pixel), max(3, w // 40), (255, 255, 255), 2
                )
            if c == 0:
                cv2.putText(
                    img,
                    f"#{f}",
                    (2, h - 4),
                    cv2.FONT_HERSHEY_SIMPLEX,
                    0.35,
                    (255, 255, 255),
                    1,
                    cv2.LINE_AA,
                )
            canvas[y : y + h, c * (w + 2) : c * (w + 2) + w] = img
    return canvas

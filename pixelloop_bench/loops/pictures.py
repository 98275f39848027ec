"""Loop pictures: the route seen from above with loop pairs as segments between the two
frames' positions (green correct, red wrong; magenta: oracle loops the detector missed), like
the loop edges of the paper's Figure 1. Doors are drawn light orange here (not the scene map's
green) so that green means only a correct loop."""

from __future__ import annotations

import cv2
import numpy as np

from pixelloop_bench.mapping.maprun import MapRun
from pixelloop_bench.scenes.scene import Scene
from pixelloop_bench.viz.topdown import TopDown, scene_map

_ROUTE = (200, 120, 40)  # BGR
_CORRECT = (0, 200, 0)
_WRONG = (30, 30, 230)
_MISSED = (200, 40, 200)
_DOOR = (60, 170, 60)  # the scene map's door colour: green, which here means a correct loop
_DOOR_HERE = (120, 190, 230)


def loop_picture(
    scene: Scene,
    run: MapRun,
    pairs: np.ndarray,
    correct: np.ndarray,
    missed: np.ndarray | None = None,
    title: str = "",
) -> TopDown:
    """Top-down canvas of the run's route with `pairs` (N, 2) drawn green where `correct`,
    red elsewhere, and `missed` (M, 2) oracle pairs in magenta."""
    canvas = scene_map(scene)
    canvas.image[(canvas.image == _DOOR).all(axis=-1)] = _DOOR_HERE
    xy = run.states[:, :2]
    canvas.polyline(run.steps[:, :2], _ROUTE, thickness=1)
    for (i, j), ok in zip(np.asarray(pairs).reshape(-1, 2), np.asarray(correct), strict=True):
        _edge(canvas, xy[i], xy[j], _CORRECT if ok else _WRONG)
    for i, j in np.asarray(missed if missed is not None else []).reshape(-1, 2):
        _edge(canvas, xy[i], xy[j], _MISSED, thickness=1)
    canvas.point(xy[0], (0, 0, 0), radius=5)
    n_ok = int(np.count_nonzero(correct))
    legend = f"{title}: {n_ok} correct (green), {len(correct) - n_ok} wrong (red)"
    if missed is not None:
        legend += f", {len(missed)} oracle missed (magenta)"
    scale = 0.45
    while scale > 0.25 and _text_width(legend, scale) > canvas.width - 8:  # narrow scenes
        scale -= 0.05
    top = canvas.y0 + (canvas.height - 16) / canvas.ppm  # a line below the top edge
    canvas.text((canvas.x0 + 0.1, top), legend, (255, 255, 255), scale=scale)
    return canvas


def _text_width(text: str, scale: float) -> int:
    return cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)[0][0]


def _edge(canvas: TopDown, a: np.ndarray, b: np.ndarray, color, thickness: int = 2) -> None:
    canvas.polyline(np.stack([a, b]), color, thickness=thickness)
    canvas.point(a, color, radius=3)
    canvas.point(b, color, radius=3)

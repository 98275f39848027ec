"""Randomly placed sharp-cornered marks: polygons, polylines and dots drawn into float layers.

Corners at many sizes are what SIFT and ORB detect, so most surface detail is drawn with these.
"""

from __future__ import annotations

import cv2
import numpy as np

_TAU = 2.0 * np.pi


def polygons(
    rng: np.random.Generator,
    n: int,
    h: int,
    w: int,
    r_min: float,
    r_max: float,
    n_vert: tuple[int, int] = (3, 7),
    aspect: float = 1.0,
    angle: float | None = None,
) -> list[np.ndarray]:
    """Random star-shaped polygons with sharp corners (int32 vertices for cv2.fillPoly).

    Radii are skewed towards `r_min` so small marks dominate; `aspect` > 1 elongates them along
    the direction `angle` (random if None).
    """
    polys: list[np.ndarray] = []
    if n <= 0:
        return polys
    counts = rng.integers(n_vert[0], n_vert[1] + 1, size=n)
    for v in np.unique(counts):
        m = int(np.count_nonzero(counts == v))
        centre = rng.random((m, 1, 2)) * (w, h)
        radius = r_min + (r_max - r_min) * rng.random((m, 1)) ** 2
        theta = np.sort(rng.random((m, int(v))), axis=1) * _TAU
        r = radius * (0.4 + 0.6 * rng.random((m, int(v))))
        px, py = r * np.cos(theta) * aspect, r * np.sin(theta)
        jitter = 0.2 * rng.standard_normal((m, 1))
        rot = rng.random((m, 1)) * _TAU if angle is None else angle + jitter
        x = px * np.cos(rot) - py * np.sin(rot)
        y = px * np.sin(rot) + py * np.cos(rot)
        pts = centre + np.stack([x, y], axis=-1)
        polys.extend(np.rint(pts).astype(np.int32))
    return [polys[i] for i in rng.permutation(len(polys))]


def strokes(
    rng: np.random.Generator,
    n: int,
    h: int,
    w: int,
    length: tuple[float, float],
    segments: int = 4,
    curl: float = 0.4,
    angle: float | None = None,
) -> list[np.ndarray]:
    """Random polylines (scratches, cracks, fibres) as int32 points for cv2.polylines."""
    if n <= 0:
        return []
    start = rng.random((n, 1, 2)) * (w, h)
    theta0 = (
        rng.random((n, 1)) * _TAU if angle is None else angle + 0.15 * rng.standard_normal((n, 1))
    )
    theta = theta0 + np.cumsum(rng.normal(0.0, curl, (n, segments)), axis=1)
    seg = (length[0] + (length[1] - length[0]) * rng.random((n, 1))) / segments
    steps = np.stack([np.cos(theta), np.sin(theta)], axis=-1) * seg[..., None]
    pts = np.concatenate([start, start + np.cumsum(steps, axis=1)], axis=1)
    return list(np.rint(pts).astype(np.int32))


def draw(
    layer: np.ndarray,
    shapes: list[np.ndarray],
    values: tuple[float, float],
    thickness: int = -1,
    levels: int = 6,
) -> None:
    """Draw shapes into a float layer (filled if thickness < 0) with values spread over a range.

    Shapes are batched into a few value levels so drawing costs one OpenCV call per level; the
    shapes are in random order, so every `levels`-th shape forms a random group.
    """
    for i in range(levels):
        group = shapes[i::levels]
        if not group:
            continue
        value = float(values[0] + (values[1] - values[0]) * (i + 0.5) / levels)
        if thickness < 0:
            cv2.fillPoly(layer, group, value)
        else:
            cv2.polylines(layer, group, False, value, thickness)


def dots(
    layer: np.ndarray,
    rng: np.random.Generator,
    n: int,
    values: tuple[float, float],
    size: tuple[int, int] = (1, 1),
) -> None:
    """Set `n` random (size_y x size_x)-texel dots of the layer to random values in `values`."""
    h, w = layer.shape
    if n <= 0:
        return
    ys, xs = rng.integers(0, h, n), rng.integers(0, w, n)
    val = (values[0] + (values[1] - values[0]) * rng.random(n)).astype(np.float32)
    for dy in range(size[0]):
        for dx in range(size[1]):
            layer[np.minimum(ys + dy, h - 1), np.minimum(xs + dx, w - 1)] = val

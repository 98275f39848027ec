"""Seeded noise fields and regular cell grids, the raw material of every texture.

Value noise and multi-octave fBm give non-repeating detail at chosen texel scales; the cell
helpers split an axis into planks, tiles or bricks and look up per-cell values.
"""

from __future__ import annotations

import cv2
import numpy as np

_CUBIC_STD = 0.86  # std of bicubically upsampled unit-variance grid noise (measured)
_UNIFORM_SCALE = np.float32(np.sqrt(12.0))  # makes U(-0.5, 0.5) unit-variance


def white(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Unit-variance uniform white noise (float32); faster than Gaussian sampling."""
    return (rng.random(shape, dtype=np.float32) - np.float32(0.5)) * _UNIFORM_SCALE


def value_noise(
    rng: np.random.Generator, h: int, w: int, cell_y: float, cell_x: float | None = None
) -> np.ndarray:
    """Smooth value noise (about zero mean, unit std) with features of `cell` texels.

    A random grid is upsampled bicubically; very large cells are first made at a reduced
    resolution so that memory and time stay proportional to the texture size.
    """
    cy = max(float(cell_y), 1.0)
    cx = max(float(cell_x if cell_x is not None else cell_y), 1.0)
    if cy == 1.0 and cx == 1.0:
        return white(rng, (h, w))
    fy, fx = max(1.0, cy / 32.0), max(1.0, cx / 32.0)
    lh, lw = int(np.ceil(h / fy)) + 1, int(np.ceil(w / fx)) + 1
    cy, cx = cy / fy, cx / fx
    gh, gw = int(np.ceil(lh / cy)) + 4, int(np.ceil(lw / cx)) + 4
    grid = white(rng, (gh, gw))
    big = cv2.resize(grid, (round(gw * cx), round(gh * cy)), interpolation=cv2.INTER_CUBIC)
    oy = int(rng.integers(round(cy), 2 * round(cy) + 1))
    ox = int(rng.integers(round(cx), 2 * round(cx) + 1))
    low = big[oy : oy + lh, ox : ox + lw]
    if fy > 1.0 or fx > 1.0:
        low = cv2.resize(low, (round(lw * fx), round(lh * fy)), interpolation=cv2.INTER_LINEAR)
    return low[:h, :w] * np.float32(1.0 / _CUBIC_STD)


def fbm(
    rng: np.random.Generator,
    h: int,
    w: int,
    min_cell: float,
    max_cell: float,
    gain: float = 0.6,
    aspect: float = 1.0,
) -> np.ndarray:
    """Multi-octave noise from `max_cell` down to `min_cell` texels, normalised to unit std.

    `gain` is the amplitude ratio between successive finer octaves; `aspect` stretches the
    cells along x (grain, brushed metal).
    """
    min_cell = max(min_cell, 1.0)
    cell, amp = max(max_cell, min_cell), 1.0
    # Coarse octaves are synthesised on a reduced grid (still >= 4 texels per cell there) and
    # upsampled once, pyramid style, so their cost is a fraction of a full-size octave.
    levels: dict[int, np.ndarray] = {}
    total = 0.0
    while True:
        f = 1
        while min(cell, cell * aspect) / (2 * f) >= 4.0 and f < 256:
            f *= 2
        lh, lw = -(-h // f) + 1, -(-w // f) + 1
        octave = value_noise(rng, lh, lw, cell / f, cell * aspect / f) * np.float32(amp)
        levels[f] = levels[f] + octave if f in levels else octave
        total += amp * amp
        if cell <= min_cell * 1.0001:
            break
        cell, amp = max(cell / 2.0, min_cell), amp * gain
    f = max(levels)
    acc = levels[f]
    while f > 1:
        f //= 2
        lh, lw = -(-h // f) + 1, -(-w // f) + 1
        size = (acc.shape[1] * 2, acc.shape[0] * 2)
        acc = cv2.resize(acc, size, interpolation=cv2.INTER_LINEAR)[:lh, :lw]
        if f in levels:
            acc = acc + levels[f]
    return acc[:h, :w] * np.float32(1.0 / np.sqrt(total))


def axis_cells(n: int, pitch: float, offset: float, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Cell index (from 0) and position inside the cell (texels) along image axis 0 or 1.

    Both are shaped (n, 1) for rows or (1, n) for columns so they broadcast over (h, w).
    """
    pos = np.arange(n, dtype=np.float64) + offset
    idx = np.floor(pos / pitch)
    local = (pos - idx * pitch).astype(np.float32)
    idx = idx.astype(np.int32)
    shape = (n, 1) if axis == 0 else (1, n)
    return (idx - idx.min()).reshape(shape), local.reshape(shape)


def lookup(table: np.ndarray, iy: np.ndarray, ix: np.ndarray) -> np.ndarray:
    """Per-texel entries of a per-cell table; `iy` and `ix` broadcast to the image shape."""
    return np.take(table, iy * np.int32(table.shape[1]) + ix)

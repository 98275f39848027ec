"""Small file helpers: atomic writes, so a crash never leaves a half-written result behind."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import cv2
import numpy as np


def atomic_write_bytes(path: str | Path, data: bytes, seal: bool = False) -> None:
    """Write to a temporary file in the same folder, then rename over `path`; with `seal`,
    also its integrity seal (a cache artifact, see `cache_integrity`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes files private; results are not
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    if seal:
        from pixelloop_bench.cache_integrity import seal_bytes

        seal_bytes(path, data)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | Path, text: str, seal: bool = False) -> None:
    atomic_write_bytes(path, text.encode(), seal)


def write_json(path: str | Path, obj: Any, seal: bool = False) -> None:
    atomic_write_text(path, json.dumps(obj, indent=1, sort_keys=True) + "\n", seal)


def write_image(path: str | Path, image: np.ndarray, bgr: bool = False) -> None:
    """PNG (or any OpenCV format by suffix) written atomically; RGB input unless bgr=True."""
    path = Path(path)
    img = image if bgr or image.ndim == 2 else image[..., ::-1]
    ok, buf = cv2.imencode(path.suffix or ".png", np.ascontiguousarray(img))
    if not ok:
        raise OSError(f"could not encode image for {path}")
    atomic_write_bytes(path, buf.tobytes())

"""pybullet, imported without the build-time line its C library writes to stderr on import
(it would otherwise open the output of every command)."""

from __future__ import annotations

import os
import sys


def _import_pybullet():
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # stderr replaced (e.g. captured by pytest)
        import pybullet

        return pybullet
    sys.stderr.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            import pybullet
    finally:
        os.dup2(saved, fd)
        os.close(saved)
    return pybullet


pybullet = _import_pybullet()


def connect_direct() -> int:
    """A new pybullet client in DIRECT mode (no GUI)."""
    return pybullet.connect(pybullet.DIRECT)

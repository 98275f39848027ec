"""Where the project's data lives: the cache, the scene specs, the protocol files."""

from __future__ import annotations

import os
import sys
from pathlib import Path

CACHE_ENV = "PIXELLOOP_BENCH_CACHE"
ENVS_ENV = "PIXELLOOP_BENCH_ENVS"


def cache_root(override: str | Path | None = None) -> Path:
    """The cache directory: an explicit path, $PIXELLOOP_BENCH_CACHE, or the user cache dir."""
    if override is not None:
        return Path(override)
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "pixelloop-bench"


def repo_root() -> Path | None:
    """The source checkout holding this package, if it is run from one."""
    root = Path(__file__).resolve().parents[1]
    return root if (root / "pyproject.toml").exists() else None


def installed_data() -> Path:
    """Where a (non-editable) install puts the project's data files: envs/, baselines/,
    episodes/."""
    return Path(sys.prefix) / "share" / "pixelloop-bench"


def project_file(path: str | Path) -> Path:
    """A project file named relative to the checkout (`baselines/pixelloop.yaml`,
    `episodes/smoke.json`): the path itself where it exists from here, else the checkout's
    copy, else the installed copy, so that the defaults work from any working directory."""
    path = Path(path)
    if path.is_absolute() or path.exists():
        return path
    root = repo_root()
    for base in ([root] if root is not None else []) + [installed_data()]:
        if (base / path).exists():
            return base / path
    return path


def envs_dir() -> Path:
    """The scene specs: $PIXELLOOP_BENCH_ENVS, the checkout's envs/, or the installed copy."""
    if os.environ.get(ENVS_ENV):
        return Path(os.environ[ENVS_ENV])
    root = repo_root()
    if root is not None and (root / "envs").is_dir():
        return root / "envs"
    installed = installed_data() / "envs"
    if installed.is_dir():
        return installed
    raise FileNotFoundError(
        f"cannot find the scene specs (envs/); set ${ENVS_ENV} to the folder holding them"
    )

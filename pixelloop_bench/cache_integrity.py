"""Cache artifacts that detect their own damage.

Every cached artifact is sealed when it is written: a file by a sidecar `.NAME.seal` (its
size and SHA-256), a folder built in one go (a scene, a mapping run) by `integrity.json`
(size and SHA-256 of every file in it). Before an artifact is used, `intact_file` /
`intact_folder` check it against its seal once per process (sizes always, hashes on first
use: the hash is what catches a garbled or replaced file of the same size); a missing seal,
a missing, truncated or altered file makes the artifact damaged: it is deleted with a one-line
warning naming the path, and the caller rebuilds it, as it would a missing one.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
from functools import lru_cache
from pathlib import Path

FOLDER_SEAL = "integrity.json"
CHUNK = 1 << 20


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(CHUNK):
            h.update(block)
    return h.hexdigest()


def seal_path(path: Path) -> Path:
    return path.with_name(f".{path.name}.seal")


def seal_bytes(path: str | Path, data: bytes) -> None:
    """Write the seal of a file whose content is `data` (after the file itself)."""
    from pixelloop_bench.io import atomic_write_bytes

    path = Path(path)
    seal = {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    atomic_write_bytes(seal_path(path), json.dumps(seal).encode())


def seal_folder(folder: str | Path) -> None:
    """Write `integrity.json`: size and hash of every file under `folder`."""
    folder = Path(folder)
    files = {}
    for path in sorted(p for p in folder.rglob("*") if p.is_file() and p.name != FOLDER_SEAL):
        files[path.relative_to(folder).as_posix()] = [path.stat().st_size, sha256_file(path)]
    (folder / FOLDER_SEAL).write_text(json.dumps({"files": files}, sort_keys=True) + "\n")


def _stamp(path: Path) -> tuple[int, int] | None:
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size


def file_problem(path: str | Path) -> str | None:
    """Why a sealed file cannot be trusted, or None when it matches its seal."""
    path = Path(path)
    return _file_problem(str(path), _stamp(path), _stamp(seal_path(path)))


@lru_cache(maxsize=4096)
def _file_problem(path: str, stamp, seal_stamp) -> str | None:
    """Memoised on the file's and the seal's (mtime, size): a file is hashed once per
    process unless it changes."""
    if stamp is None:
        return "missing"
    if seal_stamp is None:
        return "no integrity seal (written by an older version, or not completely)"
    try:
        seal = json.loads(seal_path(Path(path)).read_text())
        size, digest = int(seal["size"]), str(seal["sha256"])
    except (OSError, ValueError, KeyError, TypeError):
        return "its integrity seal is unreadable"
    if stamp[1] != size:
        return f"{stamp[1]} bytes, sealed with {size}"
    if sha256_file(Path(path)) != digest:
        return "its content differs from the sealed content"
    return None


def folder_problem(folder: str | Path) -> str | None:
    """Why a sealed folder cannot be trusted (the first damaged file), or None."""
    folder = Path(folder)
    return _folder_problem(str(folder), _stamp(folder / FOLDER_SEAL))


@lru_cache(maxsize=1024)
def _folder_problem(folder: str, seal_stamp) -> str | None:
    if seal_stamp is None:
        return f"no {FOLDER_SEAL} (written by an older version, or not completely)"
    root = Path(folder)
    try:
        files = json.loads((root / FOLDER_SEAL).read_text())["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return f"{FOLDER_SEAL} is unreadable"
    for rel, (size, _) in files.items():  # sizes first: cheap, and catch truncation
        stamp = _stamp(root / rel)
        if stamp is None:
            return f"{rel} is missing"
        if stamp[1] != size:
            return f"{rel} has {stamp[1]} bytes, sealed with {size}"
    for rel, (_, digest) in files.items():
        if sha256_file(root / rel) != digest:
            return f"{rel} differs from the sealed content"
    return None


def warn(message: str) -> None:
    print(f"pixelloop-bench: warning: {message}", file=sys.stderr, flush=True)


def intact_file(path: str | Path) -> bool:
    """Whether a cached file exists and matches its seal; a damaged one is deleted (with a
    warning) so that the caller rebuilds it. False for a missing file, silently."""
    path = Path(path)
    if not path.exists():
        return False
    problem = file_problem(path)
    if problem is None:
        return True
    warn(f"{path}: damaged ({problem}); rebuilding it")
    for p in (path, seal_path(path)):
        try:
            os.unlink(p)
        except FileNotFoundError:
            pass
    return False


def intact_folder(folder: str | Path, marker: str) -> bool:
    """Whether a cached folder (complete when `marker` exists in it) matches its seal; a
    damaged one is removed (with a warning) so that the caller rebuilds it."""
    folder = Path(folder)
    if not (folder / marker).exists() and not folder.exists():
        return False
    problem = folder_problem(folder)
    if problem is None:
        return True
    warn(f"{folder}: damaged ({problem}); rebuilding it")
    shutil.rmtree(folder, ignore_errors=True)
    return False

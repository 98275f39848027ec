"""Loop pairs and their files.

A `LoopPairs` holds frame-index pairs (i < j) of one mapping run, a score per pair and the
source name and parameters that made them. On disk it is a plain text file of `i j` lines
(what a user can write by hand, and what the `file` source reads) plus a JSON sidecar
`<name>.json` with the scores, the source and its parameters.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pixelloop_bench.io import atomic_write_text, write_json


class LoopFileError(ValueError):
    """A pairs file is malformed; the message names the file and the line."""


@dataclass(frozen=True)
class LoopPairs:
    """Loop-closure pairs of one mapping run."""

    pairs: np.ndarray  # (N, 2) int64, i < j
    scores: np.ndarray  # (N,) float64, higher = more confident
    source: str
    params: dict = field(default_factory=dict)
    run_key: str = ""
    stats: dict = field(default_factory=dict)  # timings and counts, not part of the identity

    def __post_init__(self) -> None:
        pairs = np.asarray(self.pairs, dtype=np.int64).reshape(-1, 2)
        scores = np.asarray(self.scores, dtype=np.float64).reshape(-1)
        if len(scores) != len(pairs):
            raise ValueError(f"{len(pairs)} pairs but {len(scores)} scores")
        if len(pairs) and not (pairs[:, 0] < pairs[:, 1]).all():
            raise ValueError("loop pairs must have i < j")
        object.__setattr__(self, "pairs", pairs)
        object.__setattr__(self, "scores", scores)

    def __len__(self) -> int:
        return len(self.pairs)

    def as_tuples(self) -> list[tuple[int, int]]:
        return [(int(i), int(j)) for i, j in self.pairs]

    @classmethod
    def empty(cls, source: str, params: dict | None = None, run_key: str = "") -> LoopPairs:
        return cls(np.zeros((0, 2), np.int64), np.zeros(0), source, params or {}, run_key)


def sidecar_path(path: str | Path) -> Path:
    return Path(path).with_suffix(".json")


def save_loop_pairs(path: str | Path, loops: LoopPairs, seal: bool = False) -> None:
    """Write `path` (`i j` lines) and its JSON sidecar, each atomically (and sealed, for the
    cache)."""
    path = Path(path)
    lines = [f"# loop pairs of {loops.run_key or 'a mapping run'} from {loops.source}"]
    lines += [f"{i} {j}" for i, j in loops.as_tuples()]
    atomic_write_text(path, "\n".join(lines) + "\n", seal)
    write_json(
        sidecar_path(path),
        {
            "source": loops.source,
            "run_key": loops.run_key,
            "params": loops.params,
            "scores": [round(float(s), 6) for s in loops.scores],
            "stats": loops.stats,
        },
        seal,
    )


def load_loop_pairs(path: str | Path, n_frames: int | None = None) -> LoopPairs:
    """Read a pairs file (validated, see `read_pairs_file`) and its sidecar if there is one;
    without a sidecar every score is 1 and the source is `file`."""
    path = Path(path)
    pairs = read_pairs_file(path, n_frames)
    side = sidecar_path(path)
    if not side.exists():
        return LoopPairs(pairs, np.ones(len(pairs)), "file", {"path": str(path)})
    meta = json.loads(side.read_text())
    scores = np.asarray(meta.get("scores", []), dtype=np.float64)
    if len(scores) != len(pairs):
        raise LoopFileError(f"{side}: {len(scores)} scores for {len(pairs)} pairs in {path}")
    return LoopPairs(
        pairs,
        scores,
        meta.get("source", "file"),
        meta.get("params", {}),
        meta.get("run_key", ""),
        meta.get("stats", {}),
    )


def read_pairs_file(path: str | Path, n_frames: int | None = None) -> np.ndarray:
    """(N, 2) pairs from a text file of `i j` lines, each pair ordered i < j.

    Blank lines and `#` comments are skipped. Raises LoopFileError naming the file and line
    for a malformed line, a negative or (given `n_frames`) out-of-range index, a self-pair,
    or a duplicate (in either order)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise LoopFileError(f"{path}: cannot read loop pairs file ({exc.strerror})") from exc
    pairs: list[tuple[int, int]] = []
    seen: dict[tuple[int, int], int] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        where = f"{path}:{lineno}"
        fields = line.split()
        if len(fields) != 2:
            raise LoopFileError(f"{where}: expected two frame indices 'i j', got {raw.strip()!r}")
        try:
            i, j = (int(f) for f in fields)
        except ValueError:
            raise LoopFileError(
                f"{where}: frame indices must be integers, got {raw.strip()!r}"
            ) from None
        for k in (i, j):
            if k < 0 or (n_frames is not None and k >= n_frames):
                limit = f"0..{n_frames - 1}" if n_frames is not None else ">= 0"
                raise LoopFileError(f"{where}: frame index {k} out of range ({limit})")
        if i == j:
            raise LoopFileError(f"{where}: self-pair {i} {j} (a loop joins two frames)")
        key = (min(i, j), max(i, j))
        if key in seen:
            raise LoopFileError(
                f"{where}: duplicate pair {key[0]} {key[1]} (first on line {seen[key]})"
            )
        seen[key] = lineno
        pairs.append(key)
    return np.asarray(pairs, dtype=np.int64).reshape(-1, 2)

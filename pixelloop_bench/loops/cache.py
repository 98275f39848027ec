"""Cached loop detection: `loops_for_run(source, run)` keeps each source's pairs per mapping
run and parameters under `cache_root() / "loops" / <run key>/`, written atomically."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from pixelloop_bench.cache_integrity import intact_file
from pixelloop_bench.loops.base import LoopSource
from pixelloop_bench.loops.pairs import LoopPairs, load_loop_pairs, save_loop_pairs, sidecar_path
from pixelloop_bench.mapping.maprun import MapRun
from pixelloop_bench.paths import cache_root

LOOPS_VERSION = "2"  # bump when a source's output changes for the same parameters


def cache_key(source: LoopSource) -> str:
    """Hash of the source's parameters (its display label, derived from them, left out)."""
    params = {k: v for k, v in source.describe().items() if k != "label"}
    payload = json.dumps({"source": params, "version": LOOPS_VERSION}, sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()[:12]


def cache_path(source: LoopSource, run: MapRun, cache_dir: str | Path | None = None) -> Path:
    return cache_root(cache_dir) / "loops" / run.key / f"{source.name}-{cache_key(source)}.txt"


def loops_for_run(
    source: LoopSource,
    run: MapRun,
    cache_dir: str | Path | None = None,
    refresh: bool = False,
) -> LoopPairs:
    """The source's loops for the run, from the cache when there (unless `refresh`)."""
    if not source.cacheable:
        return source.detect(run)
    path = cache_path(source, run, cache_dir)
    if not refresh and intact_file(path) and intact_file(sidecar_path(path)):
        return load_loop_pairs(path, n_frames=len(run))
    loops = source.detect(run)
    save_loop_pairs(path, loops, seal=True)
    return loops

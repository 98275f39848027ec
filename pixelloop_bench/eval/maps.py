"""From a configuration (loop source, matcher, depth model) to a scene's loops and map.

Shared by the costmap-MAE table, the navigation agents and `eval`, so that they all use the
same cached loop pairs and the same cached pixel-level maps.
"""

from __future__ import annotations

from pathlib import Path

from pixelloop_bench.loops import LoopPairs, get_loop_source, loops_for_run
from pixelloop_bench.mapping.maprun import MapRun

# Row labels of the tables (the paper's names).
LOOP_LABELS = {"none": "None", "gt-covisibility": "GT-Covisibility", "detected": "Detected"}


def loop_label(source: str) -> str:
    return LOOP_LABELS.get(source, source)


def make_loop_source(source: str, depth_name: str = "noisy", **params):
    """The loop source `source`; `detected` reads the given sensor depth model."""
    if source == "detected":
        params = {"depth": depth_name, **params}
    if source.startswith("file:"):
        return get_loop_source("file", path=source.partition(":")[2])
    return get_loop_source(source, **params)


def run_loops(
    source: str, run: MapRun, depth_name: str = "noisy", cache_dir: str | Path | None = None
) -> LoopPairs:
    """The loop pairs of `source` for the run (cached)."""
    return loops_for_run(make_loop_source(source, depth_name), run, cache_dir)


def run_map(
    run: MapRun,
    loop_source: str,
    matcher_name: str,
    depth_name: str,
    cache_dir: str | Path | None = None,
):
    """The pixel-level map of the run for this configuration (built into the cache if needed)."""
    from pixelloop_bench.perception.registry import get_depth_model, get_matcher
    from pixelloop_bench.topo.store import ensure_graph

    loops = run_loops(loop_source, run, depth_name, cache_dir)
    return ensure_graph(
        run,
        get_matcher(matcher_name),
        get_depth_model(depth_name),
        loops.as_tuples(),
        cache_dir=cache_dir,
    )

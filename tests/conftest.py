"""Shared fixtures: one scene cache per test session (or $PIXELLOOP_BENCH_TEST_CACHE to reuse
one between runs while developing)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from pixelloop_bench.mapping.maprun import MapRun, load_map_run
from pixelloop_bench.scenes.scene import Scene, load_scene
from pixelloop_bench.sim.camera import SensorSettings


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory) -> Path:
    reuse = os.environ.get("PIXELLOOP_BENCH_TEST_CACHE")
    return Path(reuse) if reuse else tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="session")
def tiny_scene(cache_dir) -> Scene:
    return load_scene("tiny_ring", cache_dir)


@pytest.fixture(scope="session")
def bench_scene(cache_dir) -> Scene:
    return load_scene("bench_0", cache_dir)


@pytest.fixture(scope="session")
def tiny_run(tiny_scene, cache_dir) -> MapRun:
    """The tiny scene's mapping run at the default 160 x 120 sensor."""
    return load_map_run(tiny_scene, SensorSettings(), cache_dir=cache_dir)

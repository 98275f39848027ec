"""Mapping-route targets for a user's scene, scaled with its navigable area: a scene this
large (REFERENCE_AREA m^2) or larger gets the benchmark's route, a smaller one targets scaled
down with its area, never below the tiny CI scenes' (FLOORS)."""

from __future__ import annotations

import dataclasses

from pixelloop_bench.mapping.route import RouteConfig

REFERENCE_AREA = 150.0
FLOORS = dict(
    min_length=10.0,
    max_length=35.0,
    min_frames=30,
    max_frames=140,
    min_subtrajectories=2,
    min_revisits=2,
)


def scaled_targets(area: float) -> dict:
    """RouteConfig's fields with the length, frame, sub-trajectory and revisit targets of the
    benchmark route scaled by area / REFERENCE_AREA (at most 1), each at least its FLOORS
    value; counts are rounded."""
    bench = dataclasses.asdict(RouteConfig())
    scale = min(1.0, max(area, 0.0) / REFERENCE_AREA)
    for name, floor in FLOORS.items():
        value = bench[name] * scale
        bench[name] = max(floor, value if isinstance(floor, float) else round(value))
    return bench

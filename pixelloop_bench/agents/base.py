"""The agent protocol and what an agent is given.

An agent is reset with the episode and an `AgentContext` holding what a real robot would
have: the mapping run's images (with sensor depth), intrinsics and sensor settings, and lazily
built maps. It then acts on observations only. Ground truth (the live pose, the geodesic
oracle) is in `context.privileged`, which is None unless a named option grants it; the option
is written into every result.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, TypeVar

import numpy as np

from pixelloop_bench.mapping.maprun import MapRun
from pixelloop_bench.protocol.schema import Episode
from pixelloop_bench.sim.camera import Intrinsics, SensorSettings
from pixelloop_bench.sim.geodesic import GeodesicOracle


@dataclass(frozen=True)
class Privileged:
    """Ground truth an agent may use only under a named option (e.g. the oracle agent)."""

    pose: Callable[[], tuple[float, float, float]]  # live (x, y, yaw)
    oracle: GeodesicOracle
    camera_pose: Callable[[], np.ndarray] | None = None  # live (4, 4) camera-to-world
    rendered_depth: Callable[[], np.ndarray] | None = None  # depth of the live frame


@dataclass
class AgentContext:
    map_run: MapRun
    sensor: SensorSettings
    intrinsics: Intrinsics
    privileged: Privileged | None = None
    extras: dict[str, Any] = field(default_factory=dict)  # maps, goal plans (built lazily)


class Agent(Protocol):
    name: str
    debug: dict  # pictures and per-stage timings of the last step, for reports
    timings: dict[str, float]  # seconds per stage, summed over the episode

    def reset(self, episode: Episode, context: AgentContext) -> None: ...

    def act(self, observation: dict) -> np.ndarray: ...


T = TypeVar("T")


def optional_part(cls: type[T], setting: bool | dict) -> T | None:
    """An agent's optional part from its setting: off (false), on with its defaults (true),
    or on with these fields (a mapping, e.g. `reverse: {follow: true}` in a YAML file)."""
    if isinstance(setting, dict):
        return cls(**setting)
    return cls() if setting else None

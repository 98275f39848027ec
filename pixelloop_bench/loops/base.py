"""The loop-source interface.

A loop source turns a mapping run into loop-closure pairs: `detect(run) -> LoopPairs`. It has a
`name` (its registry name), `describe()` (the parameters that identify its output: recorded in
the sidecar and hashed into the cache key) and `cacheable` (whether `loops_for_run` may cache
its output). Sources are built by name with `pixelloop_bench.loops.registry.get_loop_source`.

To plug in another detector (a learned place recogniser and matcher, say), write a class with
these three members, build it from a frozen parameter dataclass, give it only `View`s built
with `ground_truth=False`, and register it with `register_loop_source`.
"""

from __future__ import annotations

from typing import Protocol

from pixelloop_bench.loops.pairs import LoopPairs
from pixelloop_bench.mapping.maprun import MapRun


class LoopSource(Protocol):
    name: str
    cacheable: bool

    def describe(self) -> dict: ...

    def detect(self, run: MapRun) -> LoopPairs: ...


class NoLoops:
    """No loop closures: the map is the route alone (the paper's no-loop baseline)."""

    name = "none"
    cacheable = False

    def describe(self) -> dict:
        return {"name": self.name}

    def detect(self, run: MapRun) -> LoopPairs:
        return LoopPairs.empty(self.name, self.describe(), run.key)

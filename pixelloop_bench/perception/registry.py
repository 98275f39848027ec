"""Perception backends by name: matchers and depth models, imported only when asked for.

Entries are "module:Class" paths, so a backend with heavy dependencies (a learned matcher and
its framework) costs nothing until it is used. To plug in your own matcher:

    register_matcher("mine", "my_package.my_module:MyMatcher")
    matcher = get_matcher("mine", some_param=3)  # MyMatcher(some_param=3)

or name it by its path (`matcher: my_package.my_module:MyMatcher` in an agent file), which
also reaches the worker processes of a sweep.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field

from pixelloop_bench.perception.types import DepthModel, Matcher


@dataclass
class Registry:
    """Names mapped to "module:Class" import paths."""

    kind: str
    entries: dict[str, str] = field(default_factory=dict)

    def register(self, name: str, path: str, replace: bool = False) -> None:
        if not name:
            raise ValueError(f"a {self.kind} needs a non-empty name")
        module, sep, attr = path.partition(":")
        if not sep or not module or not attr:
            raise ValueError(
                f"{self.kind} path must look like 'package.module:Class', got {path!r}"
            )
        if name in self.entries and self.entries[name] != path and not replace:
            raise ValueError(
                f"{self.kind} {name!r} is already registered as {self.entries[name]!r}; "
                "pass replace=True to override it"
            )
        self.entries[name] = path

    def resolve(self, name: str) -> type:
        """The class registered as `name`, or at `name` itself when it is a "module:Class"
        path (which works in worker processes too, where nothing was registered)."""
        path = self.entries.get(name, name if ":" in name else None)
        if path is None:
            known = ", ".join(sorted(self.entries)) or "none"
            raise ValueError(
                f"unknown {self.kind} {name!r}; known: {known}, or a 'module:Class' path"
            )
        module, _, attr = path.partition(":")
        try:
            return getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise ImportError(f"cannot load {self.kind} {name!r} from {path!r}: {exc}") from exc

    def create(self, name: str, **params: object) -> object:
        return self.resolve(name)(**params)


MATCHERS = Registry(
    "matcher",
    {
        "gt": "pixelloop_bench.perception.gt_matcher:GTMatcher",
        "classical": "pixelloop_bench.perception.classical:ClassicalMatcher",
    },
)
DEPTH_MODELS = Registry(
    "depth model",
    {
        "gt": "pixelloop_bench.perception.depth:GTDepth",
        "noisy": "pixelloop_bench.perception.depth:NoisyDepth",
    },
)


def register_matcher(name: str, path: str, replace: bool = False) -> None:
    """Make `get_matcher(name)` build the class at "module:Class"."""
    MATCHERS.register(name, path, replace)


def register_depth_model(name: str, path: str, replace: bool = False) -> None:
    """Make `get_depth_model(name)` build the class at "module:Class"."""
    DEPTH_MODELS.register(name, path, replace)


def get_matcher(name: str, **params: object) -> Matcher:
    """A matcher by registered name, built with `params`; ValueError for an unknown name."""
    return MATCHERS.create(name, **params)  # type: ignore[return-value]


def matcher_uses_ground_truth(name: str) -> bool:
    """Whether the matcher of this name gets poses and rendered depth (`uses_ground_truth`);
    False for "none" (agents without a matcher)."""
    from pixelloop_bench.perception.types import uses_ground_truth

    return name != "none" and uses_ground_truth(get_matcher(name))


def get_depth_model(name: str, **params: object) -> DepthModel:
    """A depth model by registered name, built with `params`; ValueError for an unknown name."""
    return DEPTH_MODELS.create(name, **params)  # type: ignore[return-value]


def matcher_names() -> list[str]:
    return sorted(MATCHERS.entries)


def depth_model_names() -> list[str]:
    return sorted(DEPTH_MODELS.entries)

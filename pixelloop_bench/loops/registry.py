"""Loop sources by name: `get_loop_source(name, **params)`.

Built in: `none`, `gt-covisibility` (params: `CovisibilityParams` fields), `detected`
(`DetectedParams` fields, plus `vocabulary` = path of another vocabulary) and `file`
(`path`). Entries are factories, so another source is registered with
`register_loop_source(name, factory)` where `factory(**params)` returns the source.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from pixelloop_bench.loops.base import LoopSource, NoLoops


def _dataclass_params(cls: type, name: str, params: dict, extra: tuple[str, ...] = ()) -> Any:
    allowed = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(params) - set(allowed) - set(extra))
    if unknown:
        raise ValueError(
            f"unknown parameter(s) {', '.join(unknown)} for loop source {name!r}; "
            f"allowed: {', '.join(allowed + list(extra))}"
        )
    return cls(**{k: v for k, v in params.items() if k in allowed})


def _none(**params: Any) -> LoopSource:
    if params:
        raise ValueError(f"loop source 'none' takes no parameters, got {sorted(params)}")
    return NoLoops()


def _gt(**params: Any) -> LoopSource:
    from pixelloop_bench.loops.gt_covisibility import CovisibilityParams, GTCovisibility

    return GTCovisibility(_dataclass_params(CovisibilityParams, "gt-covisibility", params))


def _detected(**params: Any) -> LoopSource:
    from pixelloop_bench.loops.detected import DetectedLoops, DetectedParams

    p = _dataclass_params(DetectedParams, "detected", params, extra=("vocabulary",))
    return DetectedLoops(p, vocabulary=params.get("vocabulary"))


def _file(**params: Any) -> LoopSource:
    from pixelloop_bench.loops.file_source import FileLoops

    if set(params) != {"path"}:
        raise ValueError(f"loop source 'file' needs exactly one parameter, path; got {params}")
    return FileLoops(params["path"])


_SOURCES: dict[str, Callable[..., LoopSource]] = {
    "none": _none,
    "gt-covisibility": _gt,
    "detected": _detected,
    "file": _file,
}


def loop_source_names() -> list[str]:
    return sorted(_SOURCES)


def register_loop_source(
    name: str, factory: Callable[..., LoopSource], replace: bool = False
) -> None:
    """Make `get_loop_source(name, **params)` return `factory(**params)`."""
    if not name:
        raise ValueError("a loop source needs a non-empty name")
    if name in _SOURCES and not replace:
        raise ValueError(f"loop source {name!r} is already registered; pass replace=True")
    _SOURCES[name] = factory


def get_loop_source(name: str, **params: Any) -> LoopSource:
    """A loop source by name; ValueError naming the known sources for an unknown name."""
    if name not in _SOURCES:
        raise ValueError(f"unknown loop source {name!r}; known: {', '.join(loop_source_names())}")
    return _SOURCES[name](**params)

"""Agents by name, and the agent specs of baselines/*.yaml (one file per compared system)."""

from __future__ import annotations

import hashlib
import importlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pixelloop_bench.config import ConfigError, load_dataclass, read_yaml, to_plain
from pixelloop_bench.paths import project_file

AGENTS: dict[str, str] = {
    "oracle": "pixelloop_bench.agents.oracle:OracleAgent",
    "costmap-oracle": "pixelloop_bench.agents.costmap_oracle:CostmapOracleAgent",
    "pixelloop": "pixelloop_bench.agents.pixelloop:PixelLoopAgent",
    "image-graph": "pixelloop_bench.agents.image_graph_agent:ImageGraphAgent",
    "object-graph": "pixelloop_bench.agents.object_graph_agent:ObjectGraphAgent",
}


@dataclass(frozen=True)
class AgentSpec:
    """One compared system: which agent class, its parameters, and the options that shape
    what it sees (all shown in every result table)."""

    name: str  # label in the tables
    agent: str  # a registered name or "package.module:Class"
    params: dict[str, Any] = field(default_factory=dict)  # the agent class's settings
    loop_source: str = "none"  # none, gt-covisibility, detected or file:PATH
    matcher: str = "classical"  # classical, gt (ground truth) or module:Class
    depth: str = "noisy"  # noisy, or gt (ground truth)
    localization: str = "visual"  # visual | oracle (nearest map poses: an ablation)
    privileged: bool = False  # ground-truth pose and geodesic oracle (the oracle agent only)
    seed: int = 0  # the draws of the live depth noise and of RANSAC (a rerun with new draws)
    description: str = ""  # free text

    def __post_init__(self) -> None:
        if self.localization not in ("visual", "oracle"):
            raise ValueError(
                f"localization must be 'visual' or 'oracle', got {self.localization!r}"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")

    def key(self) -> str:
        """Identifies the configuration: results of equal keys are interchangeable."""
        plain = to_plain(self)
        plain.pop("description")
        if plain["seed"] == 0:  # seed 0 keeps the keys of the results recorded before seeds
            plain.pop("seed")
        return hashlib.sha256(json.dumps(plain, sort_keys=True).encode()).hexdigest()[:12]

    def with_options(self, **changes) -> AgentSpec:
        from dataclasses import replace

        return replace(self, **changes)


def load_agent_spec(path: str | Path) -> AgentSpec:
    """An agent file, relative to the working directory or to the checkout."""
    path = project_file(path)
    return load_dataclass(AgentSpec, read_yaml(path), str(path))


def register_agent(name: str, target: str) -> None:
    """Make `target` ("package.module:Class") available as agent `name`."""
    if ":" not in target:
        raise ValueError(f"agent target must be 'module:Class', got {target!r}")
    AGENTS[name] = target


def agent_class(ref: str) -> type:
    target = AGENTS.get(ref, ref)
    if ":" not in target:
        raise ConfigError(
            f"unknown agent {ref!r}; known: {', '.join(sorted(AGENTS))} "
            "(or give 'package.module:Class')"
        )
    module, _, cls = target.partition(":")
    try:
        return getattr(importlib.import_module(module), cls)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(f"agent {ref!r}: cannot import {target} ({exc})") from exc


def make_agent(spec: AgentSpec):
    cls = agent_class(spec.agent)
    try:
        return cls(**spec.params)
    except TypeError as exc:
        raise ConfigError(f"agent {spec.name!r}: bad params {spec.params} ({exc})") from exc

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import pytest

from pixelloop_bench.config import ConfigError, load_dataclass, read_yaml


@dataclass(frozen=True)
class Inner:
    size: tuple[float, float]
    mode: Literal["a", "b"] = "a"

    def __post_init__(self) -> None:
        if self.size[0] <= 0:
            raise ValueError(f"size must be positive, got {list(self.size)}")


@dataclass(frozen=True)
class Outer:
    name: str
    count: int = 1
    inner: Inner = field(default_factory=lambda: Inner((1.0, 1.0)))
    ratio: float | None = None


def test_valid_mapping_builds_nested_dataclasses():
    cfg = load_dataclass(Outer, {"name": "x", "inner": {"size": [2, 3], "mode": "b"}}, "f.yaml")
    assert cfg == Outer("x", 1, Inner((2.0, 3.0), "b"), None)
    assert isinstance(cfg.inner.size[0], float)


@pytest.mark.parametrize(
    "data, words",
    [
        ({"name": "x", "colour": 1}, ["f.yaml", "unknown field", "'colour'", "allowed"]),
        ({"name": "x", "inner": {"size": [1, 1], "sise": 2}}, ["field 'inner'", "'sise'"]),
        ({"name": "x", "count": "3"}, ["field 'count'", "an integer", "'3'"]),
        ({"name": "x", "count": True}, ["field 'count'", "an integer"]),
        ({"name": "x", "inner": {"size": [1]}}, ["field 'inner.size'", "a list of 2 values"]),
        ({"name": "x", "inner": {"size": [1, 1], "mode": "c"}}, ["inner.mode", "one of 'a', 'b'"]),
        ({"name": "x", "inner": {"size": [-1, 1]}}, ["field 'inner'", "size must be positive"]),
        ({"count": 2}, ["missing required field 'name'"]),
        ({"name": "x", "ratio": "high"}, ["field 'ratio'", "a number or null"]),
        ([1, 2], ["f.yaml", "expected a mapping"]),
    ],
)
def test_bad_input_names_file_and_field(data, words):
    with pytest.raises(ConfigError) as err:
        load_dataclass(Outer, data, "f.yaml")
    for word in words:
        assert word in str(err.value)


def test_read_yaml_reports_file_on_parse_error(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match="bad.yaml: not valid YAML"):
        read_yaml(bad)
    with pytest.raises(ConfigError, match="cannot read file"):
        read_yaml(tmp_path / "missing.yaml")


def test_every_baseline_file_builds_its_agent():
    """Each compared system's YAML names a registered agent with parameters it accepts."""
    from pixelloop_bench.agents.registry import load_agent_spec, make_agent
    from pixelloop_bench.paths import repo_root

    files = sorted((repo_root() / "baselines").rglob("*.yaml"))
    assert len(files) >= 5
    for path in files:
        spec = load_agent_spec(path)
        agent = make_agent(spec)
        assert hasattr(agent, "reset") and hasattr(agent, "act"), path
    objects = make_agent(load_agent_spec(repo_root() / "baselines" / "objectreact.yaml"))
    assert type(objects).__name__ == "ObjectGraphAgent" and objects.min_shared == 3

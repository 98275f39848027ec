"""The episode protocol file: a versioned JSON schema, loaded with errors that name the episode
and field that are wrong."""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

from pixelloop_bench.io import atomic_write_text
from pixelloop_bench.paths import project_file
from pixelloop_bench.sim.camera import SensorSettings

SCHEMA_VERSION = 1


class ProtocolError(ValueError):
    """A protocol file is malformed or does not fit the scenes."""


@dataclass(frozen=True)
class Episode:
    id: str
    scene: str
    scene_key: str
    map_run: str
    start_frame: int
    start_pose: tuple[float, float, float]  # x, y, yaw
    goal_frame: int
    goal_pixel: tuple[int, int]  # u, v at the protocol's resolution
    goal_position: tuple[float, float, float]
    d0: float  # geodesic start-to-goal, metres
    # (route length from the start frame to the goal frame, plus the goal frame's own geodesic
    # distance to the goal) / d0: how much longer the way a map without loops leads is
    detour_ratio: float

    @property
    def shortcut(self) -> bool:
        """Episodes where a map without loops leads at least twice the shortest way."""
        return bool(self.detour_ratio >= 2.0)


@dataclass(frozen=True)
class Protocol:
    name: str
    sensor: SensorSettings
    success_radius: float
    max_steps: int
    episodes: tuple[Episode, ...]
    generator: dict = field(default_factory=dict)
    schema_version: int = SCHEMA_VERSION
    # scene name -> spec file, for scenes that are not in the benchmark's envs/ (absolute
    # here; stored relative to the protocol file)
    scene_specs: dict = field(default_factory=dict)

    def scenes(self) -> list[str]:
        return sorted({e.scene for e in self.episodes})

    def scene_source(self, name: str) -> str:
        """What `load_scene` takes for one of the protocol's scenes: its spec file, or its
        name in envs/."""
        return self.scene_specs.get(name, name)

    def to_json(self, folder: str | Path | None = None) -> str:
        """The file's text; spec paths relative to `folder` (the file's own) where given."""
        data = {
            "protocol": self.name,
            "schema_version": self.schema_version,
            "sensor": asdict(self.sensor),
            "success_radius": self.success_radius,
            "max_steps": self.max_steps,
            "generator": self.generator,
            "episodes": [asdict(e) for e in self.episodes],
        }
        if self.scene_specs:
            data["scene_specs"] = {
                name: os.path.relpath(spec, folder) if folder is not None else str(spec)
                for name, spec in self.scene_specs.items()
            }
        return json.dumps(data, indent=1, sort_keys=True) + "\n"

    def save(self, path: str | Path) -> None:
        path = Path(path)
        atomic_write_text(path, self.to_json(path.resolve().parent))


_EPISODE_TYPES = {
    "id": str,
    "scene": str,
    "scene_key": str,
    "map_run": str,
    "start_frame": int,
    "start_pose": (float, 3),
    "goal_frame": int,
    "goal_pixel": (int, 2),
    "goal_position": (float, 3),
    "d0": float,
    "detour_ratio": float,
}


def load_protocol(path: str | Path) -> Protocol:
    """Read a protocol file (relative to the working directory or to the checkout) or a named
    protocol (`smoke`, `pixelloop-73`, ...), checking its schema; ProtocolError names what
    is wrong."""
    path = project_file(_named_protocol_file(str(path)))
    try:
        data = json.loads(path.read_text())
    except OSError as exc:
        raise ProtocolError(f"{path}: cannot read ({exc.strerror})") from exc
    except json.JSONDecodeError as exc:
        raise ProtocolError(f"{path}: not valid JSON ({exc})") from exc
    if not isinstance(data, dict):
        raise ProtocolError(f"{path}: expected a JSON object")
    version = data.get("schema_version")
    if version != SCHEMA_VERSION:
        raise ProtocolError(
            f"{path}: field 'schema_version': expected {SCHEMA_VERSION}, got {version!r}"
        )
    for key in ("protocol", "sensor", "success_radius", "max_steps", "episodes"):
        if key not in data:
            raise ProtocolError(f"{path}: missing field '{key}'")
    try:
        sensor = SensorSettings(**data["sensor"])
    except (TypeError, ValueError) as exc:
        raise ProtocolError(f"{path}: field 'sensor': {exc}") from exc
    radius, steps = data["success_radius"], data["max_steps"]
    if not _is(radius, float) or not math.isfinite(radius) or radius <= 0:
        raise ProtocolError(f"{path}: field 'success_radius': expected metres > 0, got {radius!r}")
    if not _is(steps, int) or steps < 1:
        raise ProtocolError(f"{path}: field 'max_steps': expected an integer >= 1, got {steps!r}")
    if not isinstance(data["episodes"], list) or not data["episodes"]:
        raise ProtocolError(f"{path}: field 'episodes': expected a non-empty list")
    episodes = tuple(_episode(path, k, e) for k, e in enumerate(data["episodes"]))
    ids = [e.id for e in episodes]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise ProtocolError(f"{path}: duplicate episode ids {dup}")
    specs = data.get("scene_specs", {})
    if not isinstance(specs, dict) or not all(isinstance(v, str) for v in specs.values()):
        raise ProtocolError(f"{path}: field 'scene_specs': expected a mapping of scene to file")
    specs = {name: str((path.resolve().parent / spec).resolve()) for name, spec in specs.items()}
    return Protocol(
        data["protocol"],
        sensor,
        float(data["success_radius"]),
        int(data["max_steps"]),
        episodes,
        data.get("generator", {}),
        version,
        specs,
    )


def _named_protocol_file(name: str) -> str:
    """`episodes/<file>` for a protocol named in the catalogue, else `name` unchanged."""
    if name.endswith(".json") or "/" in name:
        return name
    from pixelloop_bench.protocol.catalog import PROTOCOLS

    return f"episodes/{PROTOCOLS[name][2]}" if name in PROTOCOLS else name


def _episode(path: Path, k: int, raw) -> Episode:
    where = f"{path}: episodes[{k}]"
    if not isinstance(raw, dict):
        raise ProtocolError(f"{where}: expected an object")
    where = f"{where} ({raw.get('id', '?')})"
    missing = sorted(set(_EPISODE_TYPES) - set(raw))
    unknown = sorted(set(raw) - set(_EPISODE_TYPES))
    if missing or unknown:
        raise ProtocolError(f"{where}: missing fields {missing}, unknown fields {unknown}")
    values = {}
    for name, kind in _EPISODE_TYPES.items():
        value = raw[name]
        if isinstance(kind, tuple):
            typ, n = kind
            ok = isinstance(value, list) and len(value) == n and all(_is(v, typ) for v in value)
            if not ok or not all(math.isfinite(v) for v in value):
                raise ProtocolError(
                    f"{where}: field '{name}': expected {n} finite numbers, got {value!r}"
                )
            value = tuple(typ(v) for v in value)
        elif not _is(value, kind) or (kind is float and not math.isfinite(value)):
            raise ProtocolError(f"{where}: field '{name}': expected {kind.__name__}, got {value!r}")
        values[name] = kind(value) if kind in (int, float, str) else value
    for name in ("start_frame", "goal_frame"):
        if values[name] < 0:
            raise ProtocolError(f"{where}: field '{name}': expected a frame index >= 0")
    for name in ("d0", "detour_ratio"):
        if values[name] <= 0:
            raise ProtocolError(f"{where}: field '{name}': expected a number > 0")
    return Episode(**values)


def _is(value, typ) -> bool:
    if isinstance(value, bool):
        return False
    if typ is float:
        return isinstance(value, (int, float))
    return isinstance(value, typ)

"""Scene specifications: the YAML files in envs/ that define every scene of the benchmark."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

from pixelloop_bench.config import ConfigError, load_dataclass, read_yaml, to_plain

Split = Literal["benchmark", "validation", "train", "smoke", "user"]
FURNITURE_SHAPES = (
    "table",
    "chair",
    "cabinet",
    "bookshelf",
    "sofa",
    "bed",
    "desk",
    "round_table",
    "plant",
    "floor_lamp",
    "armchair",
)


def _check_range(name: str, pair: tuple[float, float], low: float = 0.0) -> None:
    if not low <= pair[0] <= pair[1]:
        raise ValueError(f"{name} must be [min, max] with {low} <= min <= max, got {list(pair)}")


@dataclass(frozen=True)
class LayoutSpec:
    """Floor plan of a procedural building: rooms split from a footprint, doors, corridors."""

    footprint: tuple[float, float]  # [x, y] metres of the building
    corridor: Literal["none", "straight", "L"] = "straight"  # none, straight or L
    corridor_width: float = 1.4  # metres
    min_room: float = 2.4  # metres, the smallest room side
    max_room: float = 5.5  # metres; larger rooms are split
    wall_height: float = 2.7  # metres
    wall_thickness: float = 0.12  # metres
    door_width: tuple[float, float] = (0.9, 1.2)  # [min, max] metres
    door_height: float = 2.1  # metres
    min_cycles: int = 2  # independent cycles of the room graph (loops to close)

    def __post_init__(self) -> None:
        if min(self.footprint) <= 0:
            raise ValueError(f"footprint must be positive, got {list(self.footprint)}")
        if self.min_room <= 1.0:
            raise ValueError(f"min_room must be > 1.0 m, got {self.min_room}")
        if self.max_room < self.min_room:
            raise ValueError(f"max_room ({self.max_room}) must be >= min_room ({self.min_room})")
        if self.corridor != "none" and not 0.8 <= self.corridor_width <= 4.0:
            raise ValueError(f"corridor_width must be in [0.8, 4.0] m, got {self.corridor_width}")
        if not 0.02 <= self.wall_thickness <= 0.5:
            raise ValueError(f"wall_thickness must be in [0.02, 0.5] m, got {self.wall_thickness}")
        _check_range("door_width", self.door_width, low=0.6)
        if not 1.6 <= self.door_height < self.wall_height:
            raise ValueError(
                f"door_height must be in [1.6, wall_height={self.wall_height}), "
                f"got {self.door_height}"
            )
        if self.min_cycles < 0:
            raise ValueError(f"min_cycles must be >= 0, got {self.min_cycles}")


@dataclass(frozen=True)
class FurnitureSpec:
    """How many pieces to place, of which shapes, and how often a model is repeated."""

    per_room: tuple[int, int] = (1, 4)  # [min, max] pieces per room
    min_total: int = 0  # pieces in the scene
    shapes: tuple[str, ...] = FURNITURE_SHAPES  # the shapes drawn from
    repeat_prob: float = 0.35  # chance a piece repeats an earlier model

    def __post_init__(self) -> None:
        if not 0 <= self.per_room[0] <= self.per_room[1]:
            raise ValueError(
                f"per_room must be [min, max] with 0 <= min <= max, got {self.per_room}"
            )
        unknown = sorted(set(self.shapes) - set(FURNITURE_SHAPES))
        if unknown:
            raise ValueError(
                f"unknown furniture shape(s) {unknown}; known: {list(FURNITURE_SHAPES)}"
            )
        if not 0.0 <= self.repeat_prob <= 1.0:
            raise ValueError(f"repeat_prob must be in [0, 1], got {self.repeat_prob}")


@dataclass(frozen=True)
class AppearanceSpec:
    """Texture scale and the share of rooms that reuse another room's wall style (aliasing)."""

    texel_size: float = 0.015  # metres per texel, never stretched
    shared_style_prob: float = 0.3  # chance a room reuses another room's wall style
    decals: bool = True  # posters, signs and marks on walls

    def __post_init__(self) -> None:
        if not 0.002 <= self.texel_size <= 0.1:
            raise ValueError(f"texel_size must be in [0.002, 0.1] m, got {self.texel_size}")
        if not 0.0 <= self.shared_style_prob <= 1.0:
            raise ValueError(f"shared_style_prob must be in [0, 1], got {self.shared_style_prob}")


@dataclass(frozen=True)
class MeshSpec:
    """A user mesh (.obj, .glb, .ply) turned into a scene."""

    path: str  # .obj, .glb, .gltf or .ply, relative to the spec file
    units: float = 1.0  # metres per mesh unit (0.01 for a mesh in centimetres)
    up_axis: Literal["z", "y", "-y", "x", "-x", "-z"] = "z"  # the mesh's up axis
    ground_height: float | None = None  # null: the lowest large upward level

    def __post_init__(self) -> None:
        if not self.units > 0:
            raise ValueError(f"units must be > 0 (metres per mesh unit), got {self.units}")
        if Path(self.path).suffix.lower() not in (".obj", ".glb", ".gltf", ".ply"):
            raise ValueError(f"path must end in .obj, .glb, .gltf or .ply, got {self.path!r}")


@dataclass(frozen=True)
class NavSpec:
    """Navigation grid settings (Habitat's default agent: radius 0.1 m, height 1.5 m)."""

    cell_size: float = 0.05  # metres per grid cell
    agent_radius: float = 0.1  # metres
    agent_height: float = 1.5  # metres; obstacles below this height block

    def __post_init__(self) -> None:
        for name in ("cell_size", "agent_radius", "agent_height"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class RouteSpec:
    """Targets of the scene's mapping route that replace the ones derived from its size (see
    `RouteConfig.for_scene`); a field left out keeps the derived value."""

    seed: int | None = None  # the route planner's seed
    min_length: float | None = None  # metres
    max_length: float | None = None  # metres
    min_frames: int | None = None  # frames recorded
    max_frames: int | None = None  # frames recorded
    min_subtrajectories: int | None = None  # legs of the route
    min_revisits: int | None = None  # places passed again (revisit events)
    coverage_radius: float | None = None  # metres a frame's place covers
    min_coverage: float | None = None  # share of the navigable floor within that radius

    def __post_init__(self) -> None:
        for name in ("min_length", "max_length", "min_frames", "max_frames", "coverage_radius"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"{name} must be > 0, got {value}")
        for name in ("min_subtrajectories", "min_revisits"):
            value = getattr(self, name)
            if value is not None and value < 0:
                raise ValueError(f"{name} must be >= 0, got {value}")
        if self.min_coverage is not None and not 0 < self.min_coverage <= 1:
            raise ValueError(f"min_coverage must be in (0, 1], got {self.min_coverage}")

    def overrides(self) -> dict:
        """The fields the spec sets."""
        return {k: v for k, v in to_plain(self).items() if v is not None}


@dataclass(frozen=True)
class SceneSpec:
    """One scene: procedural (seed + layout) or an imported mesh."""

    name: str  # letters, digits, _ or -; names the cache folder and the tables' rows
    split: Split  # benchmark, validation, train, smoke or user (your own)
    seed: int = 0  # the generator's seed (procedural scenes)
    kind: Literal["procedural", "mesh"] = "procedural"  # procedural or mesh
    layout: LayoutSpec | None = None  # the floor plan (procedural)
    furniture: FurnitureSpec = field(default_factory=FurnitureSpec)  # pieces (procedural)
    appearance: AppearanceSpec = field(default_factory=AppearanceSpec)  # textures (procedural)
    mesh: MeshSpec | None = None  # the mesh file (kind: mesh)
    nav: NavSpec = field(default_factory=NavSpec)  # navigation grid
    route: RouteSpec = field(default_factory=RouteSpec)  # the mapping route's targets
    description: str = ""  # free text

    def __post_init__(self) -> None:
        if not self.name or not all(c.isalnum() or c in "_-" for c in self.name):
            raise ValueError(f"name must be letters, digits, '_' or '-', got {self.name!r}")
        if self.kind == "procedural" and self.layout is None:
            raise ValueError("a procedural scene needs a 'layout' section")
        if self.kind == "mesh" and self.mesh is None:
            raise ValueError("a mesh scene needs a 'mesh' section")

    def content_hash(self, generator_version: str) -> str:
        """Hash of everything that determines the built scene."""
        plain = to_plain(self)
        del plain["route"]  # shapes the mapping run (keyed by its own settings), not the scene
        if self.mesh is not None:  # the file's content, not where it happens to lie
            plain["mesh"]["path"] = hashlib.sha256(Path(self.mesh.path).read_bytes()).hexdigest()
        payload = json.dumps({"spec": plain, "generator": generator_version}, sort_keys=True)
        return hashlib.sha256(payload.encode()).hexdigest()[:16]


def load_spec(path: str | Path) -> SceneSpec:
    """Load and validate a scene spec YAML; relative mesh paths resolve against the file."""
    path = Path(path)
    data = read_yaml(path)
    spec = load_dataclass(SceneSpec, data, str(path))
    if spec.mesh is not None and not Path(spec.mesh.path).is_absolute():
        mesh_path = (path.parent / spec.mesh.path).resolve()
        if not mesh_path.exists():
            raise ConfigError(f"{path}: field 'mesh.path': no such file {mesh_path}")
        spec = replace(spec, mesh=replace(spec.mesh, path=str(mesh_path)))
    return spec

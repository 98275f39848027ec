"""A built scene as the rest of the benchmark sees it: bodies to render, instance table,
navigation grid and geodesic oracle, and (for procedural scenes) the floor plan."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

from pixelloop_bench.config import ConfigError
from pixelloop_bench.paths import cache_root, envs_dir
from pixelloop_bench.scenes.build import MANIFEST, NAVGRID, ensure_built
from pixelloop_bench.scenes.spec import SceneSpec, load_spec
from pixelloop_bench.sim.geodesic import GeodesicOracle
from pixelloop_bench.sim.navgrid import NavGrid
from pixelloop_bench.sim.renderer import RenderBody


@dataclass
class Scene:
    root: Path
    manifest: dict = field(repr=False)
    # the spec's `route:` block (mapping-route targets); not part of the built scene
    route_overrides: dict = field(default_factory=dict)

    @classmethod
    def open(cls, root: str | Path) -> Scene:
        root = Path(root)
        try:
            manifest = json.loads((root / MANIFEST).read_text())
        except FileNotFoundError as exc:
            raise FileNotFoundError(f"{root} is not a built scene (no {MANIFEST})") from exc
        return cls(root, manifest)

    @property
    def name(self) -> str:
        return self.manifest["name"]

    @property
    def split(self) -> str:
        return self.manifest["split"]

    @property
    def key(self) -> str:
        """Identifies the built content: name plus spec hash."""
        return f"{self.name}-{self.manifest['spec_hash']}"

    @property
    def bodies(self) -> list[dict]:
        return self.manifest["bodies"]

    @property
    def floorplan(self) -> dict | None:
        return self.manifest.get("floorplan")

    def render_bodies(self) -> list[RenderBody]:
        return [RenderBody(self.root / b["mesh"], b["instance_id"]) for b in self.bodies]

    def instance_categories(self) -> list[str]:
        """Category of each instance id (floor, wall, ceiling or a furniture shape)."""
        return [b["category"] for b in self.bodies]

    @cached_property
    def navgrid(self) -> NavGrid:
        return NavGrid.load(self.root / NAVGRID)

    @cached_property
    def oracle(self) -> GeodesicOracle:
        return GeodesicOracle(self.navgrid)


def resolve_spec(name_or_path: str | Path) -> SceneSpec:
    """A scene spec by name (envs/<name>.yaml) or by path to a YAML file."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml"):
        return load_spec(path)
    candidate = envs_dir() / f"{name_or_path}.yaml"
    if not candidate.exists():
        known = sorted(p.stem for p in envs_dir().glob("*.yaml"))
        raise ConfigError(f"unknown scene {str(name_or_path)!r}; known scenes: {', '.join(known)}")
    return load_spec(candidate)


def load_scene(name_or_path: str | Path | SceneSpec, cache_dir: str | Path | None = None) -> Scene:
    """Open a scene, building it into the cache first if needed."""
    spec = name_or_path if isinstance(name_or_path, SceneSpec) else resolve_spec(name_or_path)
    try:
        root = ensure_built(spec, cache_root(cache_dir))
    except ValueError as exc:  # the spec cannot be built: name the file
        raise ConfigError(f"{spec_source(name_or_path, spec)}: {exc}") from exc
    scene = Scene.open(root)
    scene.route_overrides = spec.route.overrides()
    return scene


def spec_source(name_or_path, spec: SceneSpec) -> str:
    """The file a spec was read from, for messages."""
    if isinstance(name_or_path, (str, Path)) and Path(name_or_path).suffix in (".yaml", ".yml"):
        return str(name_or_path)
    if isinstance(name_or_path, SceneSpec):
        return f"scene {spec.name!r}"
    return str(envs_dir() / f"{spec.name}.yaml")


def list_scenes(split: str | None = None) -> list[str]:
    """Names of the scene specs in envs/, optionally of one split."""
    names = []
    for path in sorted(envs_dir().glob("*.yaml")):
        if split is None or load_spec(path).split == split:
            names.append(path.stem)
    return names


def scene_summary(scene: Scene) -> dict:
    """The figures the issue tracker and README quote for a scene."""
    plan = scene.floorplan or {}
    furniture = [b for b in scene.bodies if b.get("footprint")]
    return {
        "scene": scene.name,
        "split": scene.split,
        "navigable_m2": round(scene.navgrid.area(), 1),
        "islands": scene.navgrid.num_islands,
        "rooms": len(plan.get("rooms", [])),
        "doors": len(plan.get("doors", [])),
        "cycle_rank": plan.get("cycle_rank", 0),
        "furniture": len(furniture),
        "furniture_shapes": len({b["category"] for b in furniture}),
        "repeated_models": len(furniture) - len({b["model_id"] for b in furniture}),
        "bodies": len(scene.bodies),
    }

"""The named protocols of the benchmark and how each is regenerated."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from pixelloop_bench.config import to_plain
from pixelloop_bench.mapping.maprun import load_map_run
from pixelloop_bench.mapping.route import RouteConfig
from pixelloop_bench.paths import repo_root
from pixelloop_bench.protocol.generate import ProtocolConfig, make_episodes
from pixelloop_bench.protocol.schema import Protocol
from pixelloop_bench.scenes.scene import list_scenes, load_scene
from pixelloop_bench.sim.camera import SensorSettings

PROTOCOLS: dict[str, tuple[ProtocolConfig, tuple[str, ...], str]] = {
    # name: (generator settings, scene splits, file under episodes/)
    "pixelloop-73": (
        ProtocolConfig(name="pixelloop-73", seed=73),
        ("benchmark",),
        "protocol-73.json",
    ),
    # tuning episodes on the validation scene (never used for reported numbers)
    "validation": (
        ProtocolConfig(name="validation", seed=11, starts_per_goal=(4, 4), total_episodes=12),
        ("validation",),
        "validation.json",
    ),
    # a wider tuning set: the validation scene and the three training scenes, 12 episodes
    # each (never used for reported numbers; the loop detector's vocabulary is trained on
    # these scenes, so detected loops are easier here than on the benchmark scenes)
    "tuning": (
        ProtocolConfig(name="tuning", seed=17, starts_per_goal=(4, 4), total_episodes=48),
        ("validation", "train"),
        "tuning.json",
    ),
    "smoke": (
        ProtocolConfig(
            name="smoke",
            seed=5,
            goals_per_scene=2,
            starts_per_goal=(2, 2),
            total_episodes=8,
            d0_range=(1.5, 8.0),
            min_goal_separation=2.0,
            goal_depth=(0.8, 2.5),
        ),
        ("smoke",),
        "smoke.json",
    ),
}


def protocol_path(name: str) -> Path:
    """Where a named protocol file lives in the checkout (episodes/)."""
    if name not in PROTOCOLS:
        raise ValueError(f"unknown protocol {name!r}; known: {', '.join(PROTOCOLS)}")
    root = repo_root()
    if root is None:
        raise FileNotFoundError("protocol files live in the source checkout's episodes/")
    return root / "episodes" / PROTOCOLS[name][2]


def build_protocol(name: str, cache_dir=None, sensor: SensorSettings | None = None) -> Protocol:
    """Generate a named protocol from its scenes (deterministic)."""
    if name not in PROTOCOLS:
        raise ValueError(f"unknown protocol {name!r}; known: {', '.join(PROTOCOLS)}")
    cfg, splits, _ = PROTOCOLS[name]
    scenes = [n for split in splits for n in list_scenes(split)]
    return protocol_for_scenes(scenes, cfg, cache_dir, sensor)


def protocol_for_scenes(
    scenes: list[str],
    cfg: ProtocolConfig,
    cache_dir=None,
    sensor: SensorSettings | None = None,
) -> Protocol:
    """A protocol over any scenes (names in envs/ or spec files), deterministic from cfg;
    spec files are recorded in the protocol so that `eval` finds their scenes."""
    sensor = sensor or SensorSettings()
    pairs = []
    route_configs = {}
    specs = {}
    for source in scenes:
        scene = load_scene(source, cache_dir)
        if scene.name in route_configs:
            raise ValueError(f"scene {scene.name!r} is given twice")
        if Path(source).suffix in (".yaml", ".yml"):
            specs[scene.name] = str(Path(source).resolve())
        route = RouteConfig.for_scene(scene)
        pairs.append((scene, load_map_run(scene, sensor, route, cache_dir)))
        route_configs[scene.name] = to_plain(route)
    episodes = make_episodes(pairs, cfg)
    generator = {
        "config": to_plain(cfg),
        "route_configs": route_configs,
        "scene_keys": {s.name: s.key for s, _ in pairs},
    }
    return Protocol(
        cfg.name,
        sensor,
        cfg.success_radius,
        cfg.max_steps,
        tuple(episodes),
        generator,
        scene_specs=specs,
    )


def protocol_summary(protocol: Protocol) -> list[dict]:
    """Per scene: episodes, shortcut share, detour ratios and d0."""
    rows = []
    for scene in protocol.scenes():
        eps = [e for e in protocol.episodes if e.scene == scene]
        ratios = sorted(e.detour_ratio for e in eps)
        rows.append(
            {
                "scene": scene,
                "episodes": len(eps),
                "goals": len({e.goal_frame for e in eps}),
                "shortcut": sum(e.shortcut for e in eps),
                "detour_min": round(ratios[0], 2),
                "detour_median": round(ratios[len(ratios) // 2], 2),
                "detour_max": round(ratios[-1], 2),
                "d0_min": round(min(e.d0 for e in eps), 1),
                "d0_max": round(max(e.d0 for e in eps), 1),
            }
        )
    return rows


__all__ = ["PROTOCOLS", "build_protocol", "protocol_path", "protocol_summary", "asdict"]

"""Helpers shared by the command modules: scene and loop-source arguments, sensor settings."""

from __future__ import annotations

import argparse


def scene_names(args: argparse.Namespace) -> list[str]:
    from pixelloop_bench.scenes.scene import list_scenes

    if args.scenes:
        return list(args.scenes)
    return list_scenes(args.split)


def sensor_settings(args: argparse.Namespace):
    from pixelloop_bench.sim.camera import SensorSettings

    return SensorSettings(width=args.width, height=args.height)


def loop_sources(args: argparse.Namespace) -> list[str]:
    return [s.strip() for s in ",".join(args.loops).split(",") if s.strip()]


def key_values(items: list[str] | None, option: str) -> dict[str, object]:
    """`KEY=VALUE` strings as a dict, each value read as YAML (`2.0`, `false`, `[16, 48]`)."""
    import yaml

    out: dict[str, object] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"{option}: expected KEY=VALUE, got {item!r}")
        out[key.strip()] = yaml.safe_load(value)
    return out


def benchmark_scenes() -> list[str]:
    from pixelloop_bench.scenes.scene import list_scenes

    return list_scenes("benchmark")


def scene_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenes", nargs="*", help="scene names or spec paths (default: all)")
    p.add_argument(
        "--split",
        default=None,
        help="only scenes of this split (benchmark, validation, train, smoke)",
    )


def sensor_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--width", type=int, default=160)
    p.add_argument("--height", type=int, default=120)


def report_args(p: argparse.ArgumentParser, run_id: str) -> None:
    p.add_argument("--scenes", nargs="*", default=None, help="default: the benchmark scenes")
    p.add_argument("--run-id", default=run_id, help="results/<run-id>/ receives the files")
    p.add_argument("--results", default="results")
    p.add_argument("--depth", default="noisy", help="sensor depth model: gt or noisy")
    sensor_args(p)

"""The `pixelloop-bench` command line."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from pixelloop_bench.config import ConfigError


def _scene_names(args: argparse.Namespace) -> list[str]:
    from pixelloop_bench.scenes.scene import list_scenes

    if args.scenes:
        return list(args.scenes)
    return list_scenes(args.split)


def cmd_scenes(args: argparse.Namespace) -> int:
    """Build (or reuse) scenes and print a table of their figures."""
    import pandas as pd

    from pixelloop_bench.scenes.scene import load_scene, scene_summary

    rows = []
    for name in _scene_names(args):
        t0 = time.perf_counter()
        scene = load_scene(name, args.cache_dir)
        rows.append({**scene_summary(scene), "load_s": round(time.perf_counter() - t0, 2)})
    print(pd.DataFrame(rows).to_string(index=False))
    return 0


def cmd_scene_pictures(args: argparse.Namespace) -> int:
    """Top-down map and a contact sheet of rendered views per scene."""
    from pixelloop_bench.io import write_image
    from pixelloop_bench.scenes.scene import load_scene
    from pixelloop_bench.viz.topdown import scene_map
    from pixelloop_bench.viz.views import scene_views

    out = Path(args.out)
    for name in _scene_names(args):
        scene = load_scene(name, args.cache_dir)
        scene_map(scene).save(out / f"{name}_topdown.png")
        write_image(out / f"{name}_views.jpg", scene_views(scene))
        print(f"{name}: {out / f'{name}_topdown.png'}, {out / f'{name}_views.jpg'}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """Timing benchmarks, written as Markdown."""
    from pixelloop_bench.bench.sim_bench import run_sim_bench

    report = run_sim_bench(args.scene, args.cache_dir, repeats=args.repeats)
    from pixelloop_bench.io import atomic_write_text

    atomic_write_text(args.out, report)
    print(report)
    print(f"written to {args.out}")
    return 0


# What `eval` runs today and what later stages will add; printed so that nobody mistakes a
# partial run for the full benchmark.
NOT_YET = (
    "mapping runs and the 73-episode protocol",
    "loop sources (none, gt-covisibility, detected)",
    "pixel-level topological maps, costmaps and the costmap-MAE table",
    "agents, the episode runner and the navigation tables",
)


def cmd_eval(args: argparse.Namespace) -> int:
    """The full benchmark: every stage that exists, and a plain list of what does not."""
    args.scenes = args.scenes or None
    args.split = "benchmark"
    print("== scenes ==")
    cmd_scenes(args)
    print("\nNOT YET IMPLEMENTED (no numbers are produced for these stages):")
    for item in NOT_YET:
        print(f"  - {item}")
    return 0


def cmd_smoke(args: argparse.Namespace) -> int:
    """Quick end-to-end check on the tiny CI scenes: build, environment check, a short drive."""
    import numpy as np
    from gymnasium.utils.env_checker import check_env

    from pixelloop_bench.scenes.scene import list_scenes, load_scene
    from pixelloop_bench.sim.env import PixelLoopNavEnv

    for name in list_scenes("smoke"):
        env = PixelLoopNavEnv(load_scene(name, args.cache_dir))
        check_env(env, skip_render_check=True)
        env.reset(seed=0)
        collisions = sum(env.step(np.array([0.05, 0.05]))[4]["collided"] for _ in range(100))
        env.close()
        print(f"{name}: environment check passed, 100 steps, {collisions} collided")
    print("NOT YET IMPLEMENTED: smoke episodes with agents (they arrive with the protocol).")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pixelloop-bench", description=__doc__)
    parser.add_argument(
        "--cache-dir",
        default=None,
        help="cache folder (default: $PIXELLOOP_BENCH_CACHE or ~/.cache)",
    )
    parser.add_argument(
        "--traceback", action="store_true", help="show the full traceback of an error"
    )
    sub = parser.add_subparsers(dest="command", required=True)

    def scene_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("scenes", nargs="*", help="scene names or spec paths (default: all)")
        p.add_argument(
            "--split",
            default=None,
            help="only scenes of this split (benchmark, validation, train, smoke)",
        )

    p = sub.add_parser("scenes", help="build scenes and print their figures")
    scene_args(p)
    p.set_defaults(func=cmd_scenes)

    p = sub.add_parser("scene-pictures", help="top-down maps and rendered views")
    scene_args(p)
    p.add_argument("--out", default="results/scenes")
    p.set_defaults(func=cmd_scene_pictures)

    p = sub.add_parser("eval", help="the full benchmark (what exists so far)")
    p.add_argument("--scenes", nargs="*", default=None, help="a subset of benchmark scenes")
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser("smoke", help="quick check on the tiny CI scenes")
    p.set_defaults(func=cmd_smoke)

    p = sub.add_parser("bench", help="speed benchmarks (results/bench.md)")
    p.add_argument("--scene", default="bench_0")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--out", default="results/bench.md")
    p.set_defaults(func=cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ConfigError, ValueError, FileNotFoundError) as exc:
        if args.traceback:
            raise
        print(f"pixelloop-bench: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""Commands for loops and maps: loops, matching, costmap-mae (paper Table I)."""

from __future__ import annotations

import argparse
from pathlib import Path

from pixelloop_bench.commands import common


def cmd_loops(args: argparse.Namespace) -> int:
    """Loop pairs of every source on the benchmark scenes, and their quality."""
    from pixelloop_bench.loops.quality import write_loop_report

    scenes = args.scenes or common.benchmark_scenes()
    out = write_loop_report(
        args.run_id, scenes, common.sensor_settings(args), args.depth, args.results, args.cache_dir
    )
    print((out / "loops.md").read_text())
    print(f"written to {out}")
    return 0


def cmd_matching(args: argparse.Namespace) -> int:
    """Precision of a matcher against ground-truth reprojection on the benchmark scenes."""
    from pixelloop_bench.perception.precision import write_matching_report
    from pixelloop_bench.perception.registry import get_matcher

    scenes = args.scenes or common.benchmark_scenes()
    params = common.key_values(args.set, "--set")
    try:
        get_matcher(args.matcher, **params)
    except TypeError as err:  # an unknown keyword: say which settings exist
        raise ValueError(f"--set: {err}; see the matcher's parameters") from None
    summary = write_matching_report(
        args.run_id,
        scenes,
        common.sensor_settings(args),
        args.matcher,
        args.depth,
        args.results,
        viewpoint_per_bin=args.viewpoint,
        matcher_params=params,
        stride=args.stride,
    )
    print(summary.to_string(index=False))
    print(f"written to {Path(args.results) / args.run_id}")
    return 0


def cmd_costmap_mae(args: argparse.Namespace) -> int:
    """The costmap-MAE table (paper Table I) for the chosen loop sources and backend."""
    from pixelloop_bench.eval.costmap_mae import write_costmap_mae
    from pixelloop_bench.eval.maps import loop_label, run_loops
    from pixelloop_bench.mapping.maprun import load_map_run
    from pixelloop_bench.scenes.scene import load_scene

    scenes = args.scenes or common.benchmark_scenes()
    sensor = common.sensor_settings(args)
    loop_sets: dict[str, dict[str, list]] = {}
    for source in common.loop_sources(args):
        per_scene = {}
        for name in scenes:
            run = load_map_run(load_scene(name, args.cache_dir), sensor, cache_dir=args.cache_dir)
            per_scene[name] = run_loops(source, run, args.depth, args.cache_dir).as_tuples()
        loop_sets[loop_label(source)] = per_scene
    write_costmap_mae(
        args.run_id,
        scenes,
        sensor,
        args.matcher,
        args.depth,
        loop_sets,
        out_root=args.results,
        cache_dir=args.cache_dir,
        workers=args.workers,
        object_map={} if args.object_map else None,
    )
    out = Path(args.results) / args.run_id / "costmap_mae.md"
    print(out.read_text())
    print(f"written to {out}")
    return 0


def register(sub) -> None:
    """Add these commands to the `pixelloop-bench` sub-parsers."""
    p = sub.add_parser("loops", help="loop pairs of every source and their quality")
    common.report_args(p, "loops-160x120-noisy")
    p.set_defaults(func=cmd_loops)

    p = sub.add_parser("matching", help="matcher precision against ground truth")
    common.report_args(p, "matching-160x120-classical-noisy")
    p.add_argument("--matcher", default="classical")
    p.add_argument(
        "--viewpoint",
        type=int,
        default=0,
        metavar="N",
        help="also N pairs per bin of camera distance x heading difference (the matcher's range)",
    )
    p.add_argument(
        "--stride",
        type=int,
        default=1,
        metavar="N",
        help="window pairs from every N-th frame only (default: every frame)",
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="a matcher setting, e.g. --set geometry=planar --set ratio=1.0 (repeatable)",
    )
    p.set_defaults(func=cmd_matching)

    p = sub.add_parser("costmap-mae", help="the costmap-MAE table (paper Table I)")
    common.report_args(p, "costmap-mae-160x120-classical-noisy")
    p.add_argument("--matcher", default="classical")
    p.add_argument(
        "--loops",
        nargs="+",
        default=["none,gt-covisibility,detected"],
        help="loop sources (comma or space separated; file:PATH for a pairs file)",
    )
    p.add_argument("--workers", type=int, default=2, help="scenes scored in parallel")
    p.add_argument(
        "--object-map",
        action="store_true",
        help="also score the object-level map of each loop source (object-graph agent defaults)",
    )
    p.set_defaults(func=cmd_costmap_mae)

"""Commands for scenes, mapping runs and protocols: scenes, scene-pictures, map-run,
make-protocol, validate, protocol-pictures, oracle."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pixelloop_bench.commands import common


def cmd_scenes(args: argparse.Namespace) -> int:
    """Build (or reuse) scenes and print a table of their figures."""
    import pandas as pd

    from pixelloop_bench.scenes.scene import load_scene, scene_summary

    rows = []
    for name in common.scene_names(args):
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
    for name in common.scene_names(args):
        scene = load_scene(name, args.cache_dir)
        scene_map(scene).save(out / f"{name}_topdown.png")
        write_image(out / f"{name}_views.jpg", scene_views(scene))
        print(f"{name}: {out / f'{name}_topdown.png'}, {out / f'{name}_views.jpg'}")
    return 0


def map_run_summary(name: str, sensor, cache_dir=None) -> str:
    """Build (or reuse) one scene's mapping run and describe it in two lines."""
    from pixelloop_bench.mapping.maprun import load_map_run
    from pixelloop_bench.scenes.scene import load_scene

    t0 = time.perf_counter()
    run = load_map_run(load_scene(name, cache_dir), sensor, cache_dir=cache_dir)
    st = run.stats
    return (
        f"{name}: {st['length_m']:.1f} m, {len(run)} frames, {st['subtrajectories']} "
        f"sub-trajectories, {st['revisits']} revisit events ({st['revisits_same_heading']} "
        f"within 45 deg of the earlier heading, {st['revisits_opposite_heading']} beyond "
        f"90 deg), coverage {100 * st['coverage']:.1f}% within "
        f"{run.meta['route_config']['coverage_radius']} m, {time.perf_counter() - t0:.1f} s"
        f"\n  {run.root}"
    )


def cmd_map_run(args: argparse.Namespace) -> int:
    """Build (or reuse) the scenes' mapping runs, in parallel over scenes with `--workers`,
    and print their figures in scene order."""
    from pixelloop_bench.eval.workers import map_in_workers

    calls = [(name, common.sensor_settings(args), args.cache_dir) for name in args.scene]
    for line in map_in_workers(map_run_summary, calls, min(args.workers, len(calls))):
        print(line)
    return 0


def cmd_make_protocol(args: argparse.Namespace) -> int:
    """Regenerate the named protocol files in episodes/, or make a protocol for any scenes
    (`--scenes`, names or spec files) with the benchmark generator's settings."""
    import pandas as pd

    from pixelloop_bench.protocol.catalog import (
        PROTOCOLS,
        build_protocol,
        protocol_for_scenes,
        protocol_path,
        protocol_summary,
    )
    from pixelloop_bench.protocol.generate import ProtocolConfig

    if args.scenes:
        if args.name or not args.out:
            raise ValueError("make-protocol --scenes takes no protocol names and needs --out")
        goals = args.goals
        total = args.episodes or goals * len(args.scenes) * 2
        starts = tuple(args.starts) if args.starts else (1, max(1, -(-total // goals)))
        cfg = ProtocolConfig(
            name=args.protocol_name or Path(args.out).stem,
            seed=args.seed,
            goals_per_scene=goals,
            starts_per_goal=starts,
            total_episodes=total,
        )
        made = [(cfg.name, protocol_for_scenes(args.scenes, cfg, args.cache_dir), args.out)]
    else:
        made = [
            (name, build_protocol(name, args.cache_dir), args.out or protocol_path(name))
            for name in args.name or list(PROTOCOLS)
        ]
    for name, protocol, path in made:
        protocol.save(path)
        print(f"{name}: {len(protocol.episodes)} episodes -> {path}")
        print(pd.DataFrame(protocol_summary(protocol)).to_string(index=False))
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    """Check a protocol file against the scenes; exit 1 when anything is wrong."""
    from pixelloop_bench.protocol.schema import ProtocolError, load_protocol
    from pixelloop_bench.protocol.validate import validate_protocol

    try:
        protocol = load_protocol(args.protocol)
    except ProtocolError as exc:
        print(f"INVALID: {exc}")
        return 1
    errors, notes = validate_protocol(protocol, args.cache_dir)
    for note in notes:
        print(f"note: {note}")
    for err in errors:
        print(f"{args.protocol}: {err}")
    if errors:
        print(f"INVALID: {len(errors)} error(s) in {len(protocol.episodes)} episodes")
        return 1
    print(f"OK: {len(protocol.episodes)} episodes of {len(protocol.scenes())} scenes are valid")
    return 0


def cmd_protocol_pictures(args: argparse.Namespace) -> int:
    """Top-down route/episode maps and frame contact sheets per scene of a protocol."""
    from pixelloop_bench.io import write_image
    from pixelloop_bench.mapping.maprun import load_map_run
    from pixelloop_bench.protocol.schema import load_protocol
    from pixelloop_bench.scenes.scene import load_scene
    from pixelloop_bench.viz.protocol_maps import frames_sheet, protocol_map

    protocol = load_protocol(args.protocol)
    out = Path(args.out)
    for name in protocol.scenes():
        scene = load_scene(protocol.scene_source(name), args.cache_dir)
        run = load_map_run(scene, protocol.sensor, cache_dir=args.cache_dir)
        episodes = [e for e in protocol.episodes if e.scene == name]
        protocol_map(scene, run, episodes).save(out / f"{name}_protocol.png")
        write_image(out / f"{name}_frames.jpg", frames_sheet(run))
        print(f"{name}: {out / f'{name}_protocol.png'}")
    return 0


def cmd_oracle(args: argparse.Namespace) -> int:
    """Run the geodesic oracle agent over a protocol and print SR, SPL and step counts."""
    import numpy as np
    import pandas as pd

    from pixelloop_bench.agents.registry import load_agent_spec
    from pixelloop_bench.eval.metrics import aggregate
    from pixelloop_bench.eval.runner import config_key, load_records, run_sweep
    from pixelloop_bench.io import atomic_write_text
    from pixelloop_bench.protocol.schema import load_protocol

    protocol = load_protocol(args.protocol)
    spec = load_agent_spec("baselines/oracle.yaml")
    scenes = list(getattr(args, "scenes", None) or protocol.scenes())
    unknown = sorted(set(scenes) - set(protocol.scenes()))
    if unknown:
        raise ValueError(f"{args.protocol}: no episodes in scenes {unknown}")
    run_sweep(
        protocol, spec, args.out, workers=args.workers, cache_dir=args.cache_dir, scenes=scenes
    )
    # the table covers every recorded episode of this protocol, not only this call's scenes
    records = load_records(args.out, config_key(spec, protocol))
    recorded = {r["scene"] for r in records}
    rows = []
    for scene in [*(s for s in protocol.scenes() if s in recorded), "all"]:
        mine = [r for r in records if scene in ("all", r["scene"])]
        agg = aggregate(mine)
        steps = np.array([r["steps"] for r in mine])
        rows.append(
            {
                "scene": scene,
                "episodes": agg["episodes"],
                "SR": round(agg["SR"], 1),
                "SPL-A": round(agg["SPL-A"], 1),
                "steps_min": int(steps.min()),
                "steps_median": int(np.median(steps)),
                "steps_max": int(steps.max()),
                "collisions": sum(r["collisions"] for r in mine),
            }
        )
    text = (
        f"# Oracle agent on {protocol.name}\n\nThe geodesic shortest path, followed with the "
        f"ground-truth pose under the environment's kinematics ({protocol.sensor.tag}; success "
        f"at <= {protocol.success_radius} m geodesic, at most {protocol.max_steps} steps).\n\n"
        + pd.DataFrame(rows).to_markdown(index=False)
        + "\n"
    )
    summary = Path(args.out).with_suffix(".md")
    atomic_write_text(summary, text)
    print(text + f"\nwritten to {summary}")
    return 0 if rows[-1]["SR"] == 100.0 else 1


def register(sub) -> None:
    """Add these commands to the `pixelloop-bench` sub-parsers."""
    p = sub.add_parser("scenes", help="build scenes and print their figures")
    common.scene_args(p)
    p.set_defaults(func=cmd_scenes)

    p = sub.add_parser("scene-pictures", help="top-down maps and rendered views")
    common.scene_args(p)
    p.add_argument("--out", default="results/scenes")
    p.set_defaults(func=cmd_scene_pictures)

    p = sub.add_parser("map-run", help="build (or reuse) mapping runs and print their figures")
    p.add_argument("--scene", nargs="+", required=True)
    common.sensor_args(p)
    p.add_argument("--workers", type=int, default=1, help="scenes built in parallel")
    p.set_defaults(func=cmd_map_run)

    p = sub.add_parser(
        "make-protocol", help="regenerate protocol files in episodes/, or make one for any scenes"
    )
    p.add_argument("name", nargs="*", help="protocol names (default: all of them)")
    p.add_argument("--out", default=None, help="write here instead of episodes/")
    p.add_argument(
        "--scenes", nargs="+", default=None, help="scene names or spec files (needs --out)"
    )
    p.add_argument("--protocol-name", default=None, help="with --scenes (default: --out's stem)")
    p.add_argument("--goals", type=int, default=3, help="goals per scene, with --scenes")
    p.add_argument(
        "--episodes", type=int, default=None, help="episodes in all (default: 2 per goal)"
    )
    p.add_argument(
        "--starts",
        type=int,
        nargs=2,
        default=None,
        metavar=("MIN", "MAX"),
        help="starts per goal (default: 1 to as many as the episodes need)",
    )
    p.add_argument("--seed", type=int, default=0, help="the generator's seed, with --scenes")
    p.set_defaults(func=cmd_make_protocol)

    p = sub.add_parser("validate", help="check a protocol file against the scenes")
    p.add_argument("--protocol", required=True)
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("protocol-pictures", help="route and episode maps per scene")
    p.add_argument("--protocol", default="episodes/protocol-73.json")
    p.add_argument("--out", default="results/protocol")
    p.set_defaults(func=cmd_protocol_pictures)

    p = sub.add_parser("oracle", help="run the geodesic oracle agent over a protocol")
    p.add_argument("--protocol", default="episodes/protocol-73.json")
    p.add_argument("--out", default="results/protocol/oracle.jsonl")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--scenes", nargs="*", default=None, help="a subset of the scenes")
    p.set_defaults(func=cmd_oracle)

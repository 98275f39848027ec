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


def _sensor(args: argparse.Namespace):
    from pixelloop_bench.sim.camera import SensorSettings

    return SensorSettings(width=args.width, height=args.height)


def cmd_map_run(args: argparse.Namespace) -> int:
    """Build (or reuse) a scene's mapping run and print its figures."""
    from pixelloop_bench.mapping.maprun import load_map_run
    from pixelloop_bench.scenes.scene import load_scene

    for name in args.scene:
        t0 = time.perf_counter()
        scene = load_scene(name, args.cache_dir)
        run = load_map_run(scene, _sensor(args), cache_dir=args.cache_dir)
        st = run.stats
        print(
            f"{name}: {st['length_m']:.1f} m, {len(run)} frames, {st['subtrajectories']} "
            f"sub-trajectories, {st['revisits']} revisit events ({st['revisits_same_heading']} "
            f"within 45 deg of the earlier heading, {st['revisits_opposite_heading']} beyond "
            f"90 deg), coverage {100 * st['coverage']:.1f}% within "
            f"{run.meta['route_config']['coverage_radius']} m, {time.perf_counter() - t0:.1f} s"
            f"\n  {run.root}"
        )
    return 0


def cmd_make_protocol(args: argparse.Namespace) -> int:
    """Regenerate the named protocol files in episodes/ (deterministic)."""
    import pandas as pd

    from pixelloop_bench.protocol.catalog import build_protocol, protocol_path, protocol_summary

    for name in args.name:
        protocol = build_protocol(name, args.cache_dir)
        path = Path(args.out) if args.out else protocol_path(name)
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
        scene = load_scene(name, args.cache_dir)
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
    from pixelloop_bench.paths import repo_root
    from pixelloop_bench.protocol.schema import load_protocol

    protocol = load_protocol(args.protocol)
    spec = load_agent_spec(Path(repo_root() or ".") / "baselines" / "oracle.yaml")
    run_sweep(protocol, spec, args.out, workers=args.workers, cache_dir=args.cache_dir)
    records = load_records(args.out, config_key(spec, protocol))
    rows = []
    for scene in [*protocol.scenes(), "all"]:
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


def _loop_sources(args: argparse.Namespace) -> list[str]:
    return [s.strip() for s in ",".join(args.loops).split(",") if s.strip()]


def cmd_loops(args: argparse.Namespace) -> int:
    """Loop pairs of every source on the benchmark scenes, and their quality."""
    from pixelloop_bench.loops.quality import write_loop_report

    scenes = args.scenes or _benchmark_scenes()
    out = write_loop_report(
        args.run_id, scenes, _sensor(args), args.depth, args.results, args.cache_dir
    )
    print((out / "loops.md").read_text())
    print(f"written to {out}")
    return 0


def cmd_matching(args: argparse.Namespace) -> int:
    """Precision of a matcher against ground-truth reprojection on the benchmark scenes."""
    from pixelloop_bench.perception.precision import write_matching_report

    scenes = args.scenes or _benchmark_scenes()
    summary = write_matching_report(
        args.run_id, scenes, _sensor(args), args.matcher, args.depth, args.results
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

    scenes = args.scenes or _benchmark_scenes()
    sensor = _sensor(args)
    loop_sets: dict[str, dict[str, list]] = {}
    for source in _loop_sources(args):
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
    )
    out = Path(args.results) / args.run_id / "costmap_mae.md"
    print(out.read_text())
    print(f"written to {out}")
    return 0


def _benchmark_scenes() -> list[str]:
    from pixelloop_bench.scenes.scene import list_scenes

    return list_scenes("benchmark")


def cmd_bench(args: argparse.Namespace) -> int:
    """Timing benchmarks, written as Markdown."""
    from pixelloop_bench.bench.loops_bench import run_loops_bench
    from pixelloop_bench.bench.mapping_bench import run_mapping_bench
    from pixelloop_bench.bench.sim_bench import run_sim_bench
    from pixelloop_bench.bench.topo_bench import run_topo_bench
    from pixelloop_bench.io import atomic_write_text

    sections = {
        "sim": lambda: run_sim_bench(args.scene, args.cache_dir, repeats=args.repeats),
        "mapping": lambda: run_mapping_bench(args.scene, args.cache_dir, repeats=3),
        "loops": lambda: run_loops_bench((args.scene,), cache_dir=args.cache_dir),
        "topo": lambda: run_topo_bench((args.scene,), cache_dir=args.cache_dir),
    }
    wanted = args.only or list(sections)
    unknown = sorted(set(wanted) - set(sections))
    if unknown:
        raise ValueError(f"unknown bench section(s) {unknown}; known: {', '.join(sections)}")
    report = "\n".join(sections[k]() for k in wanted)
    atomic_write_text(args.out, report)
    print(report)
    print(f"written to {args.out}")
    return 0


def _eval_options(args: argparse.Namespace, protocol: str, results: str):
    from pixelloop_bench.eval.pipeline import EvalOptions

    return EvalOptions(
        protocol=protocol,
        agents=tuple(args.agents),
        loop_sources=tuple(_loop_sources(args)),
        matcher=args.matcher,
        depth=args.depth,
        localization=args.localization,
        scenes=tuple(args.scenes) if args.scenes else None,
        run_id=args.run_id,
        results=results,
        workers=args.workers,
        costmap_mae=not args.no_costmap_mae,
        loop_report=not args.no_loop_report,
        cache_dir=args.cache_dir,
    )


def cmd_eval(args: argparse.Namespace) -> int:
    """The full benchmark: scenes, mapping runs, protocol check, oracle, loops, maps, the
    costmap-MAE table and the navigation sweeps with their tables."""
    from pixelloop_bench.eval.pipeline import run_eval
    from pixelloop_bench.scenes.scene import list_scenes

    t0 = time.perf_counter()
    opts = _eval_options(args, args.protocol, args.results)
    scenes = args.scenes or None
    args.split = "benchmark"
    print("== scenes ==")
    args.scenes = scenes
    cmd_scenes(args)
    print("\n== mapping runs ==")
    args.scene = scenes or list_scenes("benchmark")
    args.width, args.height = 160, 120
    cmd_map_run(args)
    print("\n== protocol ==")
    if cmd_validate(args) != 0:
        return 1
    print("\n== geodesic oracle (feasibility and upper bound) ==")
    oracle_args = argparse.Namespace(**vars(args))
    oracle_args.out = str(Path(args.results) / "protocol" / "oracle.jsonl")
    if cmd_oracle(oracle_args) != 0:
        return 1
    out = run_eval(opts)
    print(f"eval done in {(time.perf_counter() - t0) / 60:.1f} min; results in {out}")
    return 0


def cmd_strip(args: argparse.Namespace) -> int:
    """Run one episode per loop source and draw what the agent saw (costmap strips)."""
    from pixelloop_bench.eval.pipeline import EvalOptions, agent_specs
    from pixelloop_bench.eval.runner import EpisodeRunner
    from pixelloop_bench.io import write_image
    from pixelloop_bench.protocol.schema import load_protocol
    from pixelloop_bench.viz.costmap_strip import StripRecorder, costmap_strip

    protocol = load_protocol(args.protocol)
    episode = next((e for e in protocol.episodes if e.id == args.episode), None)
    if episode is None:
        raise ValueError(f"{args.protocol}: no episode {args.episode!r}")
    opts = EvalOptions(
        protocol=args.protocol,
        agents=(args.agent,),
        loop_sources=tuple(_loop_sources(args)),
        matcher=args.matcher,
        depth=args.depth,
        localization=args.localization,
    )
    for spec in agent_specs(opts):
        runner = EpisodeRunner(spec, protocol, args.cache_dir)
        recorder = StripRecorder()
        rec = runner(episode, observe=recorder)
        runner.close()
        verdict = "success" if rec["success"] else "failure"
        title = f"{episode.id} [{spec.loop_source}]: {verdict}, {rec['steps']} steps"
        path = Path(args.out) / f"{episode.id}-{spec.loop_source}.png"
        write_image(path, costmap_strip(recorder.rows, runner.run, title, args.rows))
        print(f"{title}; drawn in {path}")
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
    args.protocol = "episodes/smoke.json"
    if cmd_validate(args) != 0:
        return 1
    args.out, args.workers = "results/smoke/oracle.jsonl", 1
    if cmd_oracle(args) != 0:
        return 1
    from pixelloop_bench.eval.pipeline import EvalOptions, run_eval

    run_eval(
        EvalOptions(
            protocol="episodes/smoke.json",
            run_id="smoke",
            costmap_mae=False,
            loop_report=False,
            workers=1,
            pictures=2,
            cache_dir=args.cache_dir,
        )
    )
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

    def sensor_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("--width", type=int, default=160)
        p.add_argument("--height", type=int, default=120)

    p = sub.add_parser("map-run", help="build (or reuse) mapping runs and print their figures")
    p.add_argument("--scene", nargs="+", required=True)
    sensor_args(p)
    p.set_defaults(func=cmd_map_run)

    p = sub.add_parser("make-protocol", help="regenerate protocol files in episodes/")
    p.add_argument("name", nargs="*", default=["pixelloop-73", "validation", "smoke"])
    p.add_argument("--out", default=None, help="write here instead of episodes/")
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
    p.set_defaults(func=cmd_oracle)

    def report_args(p: argparse.ArgumentParser, run_id: str) -> None:
        p.add_argument("--scenes", nargs="*", default=None, help="default: the benchmark scenes")
        p.add_argument("--run-id", default=run_id, help="results/<run-id>/ receives the files")
        p.add_argument("--results", default="results")
        p.add_argument("--depth", default="noisy", help="sensor depth model: gt or noisy")
        sensor_args(p)

    p = sub.add_parser("loops", help="loop pairs of every source and their quality")
    report_args(p, "loops-160x120-noisy")
    p.set_defaults(func=cmd_loops)

    p = sub.add_parser("matching", help="matcher precision against ground truth")
    report_args(p, "matching-160x120-classical-noisy")
    p.add_argument("--matcher", default="classical")
    p.set_defaults(func=cmd_matching)

    p = sub.add_parser("costmap-mae", help="the costmap-MAE table (paper Table I)")
    report_args(p, "costmap-mae-160x120-classical-noisy")
    p.add_argument("--matcher", default="classical")
    p.add_argument(
        "--loops",
        nargs="+",
        default=["none,gt-covisibility,detected"],
        help="loop sources (comma or space separated; file:PATH for a pairs file)",
    )
    p.set_defaults(func=cmd_costmap_mae)

    def eval_args(p: argparse.ArgumentParser, protocol: str, run_id: str | None) -> None:
        p.add_argument("--protocol", default=protocol)
        p.add_argument("--scenes", nargs="*", default=None, help="a subset of the scenes")
        p.add_argument(
            "--agents", nargs="+", default=["baselines/pixelloop.yaml"], help="agent files"
        )
        p.add_argument(
            "--loops",
            nargs="+",
            default=["none,gt-covisibility,detected"],
            help="loop sources swept (comma or space separated; file:PATH for a pairs file)",
        )
        p.add_argument("--matcher", default=None, help="override the agents' matcher (gt, ...)")
        p.add_argument("--depth", default=None, help="override the agents' depth (gt, noisy)")
        p.add_argument("--localization", default=None, help="visual or oracle (an ablation)")
        p.add_argument("--run-id", default=run_id, help="results/<run-id>/ (default: derived)")
        p.add_argument("--results", default="results")
        p.add_argument("--workers", type=int, default=2)
        p.add_argument("--no-costmap-mae", action="store_true", help="skip the Table I stage")
        p.add_argument("--no-loop-report", action="store_true", help="skip the loop report")

    p = sub.add_parser("eval", help="the full benchmark: tables I and II")
    eval_args(p, "episodes/protocol-73.json", None)
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser("strip", help="what an agent saw along one episode (costmap strips)")
    p.add_argument("--episode", required=True, help="episode id, e.g. bench_0-g1-s2")
    p.add_argument("--protocol", default="episodes/protocol-73.json")
    p.add_argument("--agent", default="baselines/pixelloop.yaml")
    p.add_argument("--loops", nargs="+", default=["none,detected"], help="loop sources")
    p.add_argument("--matcher", default=None)
    p.add_argument("--depth", default=None)
    p.add_argument("--localization", default=None)
    p.add_argument("--rows", type=int, default=8, help="perceptions drawn, spread evenly")
    p.add_argument("--out", default="results/strips")
    p.set_defaults(func=cmd_strip)

    p = sub.add_parser("smoke", help="quick check on the tiny CI scenes")
    p.set_defaults(func=cmd_smoke)

    p = sub.add_parser("bench", help="speed benchmarks (results/bench.md)")
    p.add_argument("--scene", default="bench_0")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--only", nargs="*", default=None, help="bench sections to run")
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

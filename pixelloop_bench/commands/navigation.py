"""Commands that drive agents: eval (the benchmark), tables (a run's navigation tables
again), strip (what an agent saw), diagnose (why an episode failed), smoke."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pixelloop_bench.commands import common
from pixelloop_bench.commands.world import cmd_map_run, cmd_oracle, cmd_scenes, cmd_validate


def _eval_options(args: argparse.Namespace, protocol: str, results: str):
    from pixelloop_bench.eval.pipeline import EvalOptions

    return EvalOptions(
        protocol=protocol,
        agents=tuple(args.agents),
        loop_sources=tuple(common.loop_sources(args)),
        matcher=args.matcher,
        depth=args.depth,
        localization=args.localization,
        seed=args.seed,
        scenes=tuple(args.scenes) if args.scenes else None,
        run_id=args.run_id,
        results=results,
        workers=args.workers,
        costmap_mae=not args.no_costmap_mae,
        loop_report=not args.no_loop_report,
        cache_dir=args.cache_dir,
        retry_errors=not args.no_retry_errors,
    )


def cmd_eval(args: argparse.Namespace) -> int:
    """The full benchmark: scenes, mapping runs, protocol check, oracle, loops, maps, the
    costmap-MAE table and the navigation sweeps with their tables."""
    from pixelloop_bench.eval.pipeline import run_eval
    from pixelloop_bench.protocol.schema import load_protocol

    t0 = time.perf_counter()
    opts = _eval_options(args, args.protocol, args.results)
    protocol = load_protocol(args.protocol)
    scenes = list(args.scenes or protocol.scenes())  # the protocol's scenes
    unknown = sorted(set(scenes) - set(protocol.scenes()))
    if unknown:
        raise ValueError(f"{args.protocol}: no episodes in scenes {unknown}")
    sources = [protocol.scene_source(name) for name in scenes]
    args.split = None
    print("== scenes ==")
    args.scenes = sources
    cmd_scenes(args)
    print("\n== mapping runs ==")
    args.scene = sources
    args.width, args.height = 160, 120
    cmd_map_run(args)
    args.scenes = scenes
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


def _episodes(args: argparse.Namespace):
    """The protocol, the episodes `args.episode` names (an id, or `all`) and the agent specs
    (one per loop source)."""
    from pixelloop_bench.eval.pipeline import EvalOptions, agent_specs
    from pixelloop_bench.protocol.schema import load_protocol

    protocol = load_protocol(args.protocol)
    if args.episode == "all":
        episodes = list(protocol.episodes)
    else:
        episodes = [e for e in protocol.episodes if e.id == args.episode]
        if not episodes:
            raise ValueError(f"{args.protocol}: no episode {args.episode!r}")
    opts = EvalOptions(
        protocol=args.protocol,
        agents=(args.agent,),
        loop_sources=tuple(common.loop_sources(args)),
        matcher=args.matcher,
        depth=args.depth,
        localization=args.localization,
    )
    return protocol, episodes, agent_specs(opts)


def _one_episode(args: argparse.Namespace):
    """The protocol, the episode `args.episode` and the agent specs (one per loop source)."""
    protocol, episodes, specs = _episodes(args)
    if len(episodes) != 1:
        raise ValueError(f"name one episode of {args.protocol}, not {args.episode!r}")
    return protocol, episodes[0], specs


def cmd_strip(args: argparse.Namespace) -> int:
    """Run one episode per loop source and draw what the agent saw (costmap strips)."""
    from pixelloop_bench.eval.runner import EpisodeRunner
    from pixelloop_bench.io import write_image
    from pixelloop_bench.viz.costmap_strip import StripRecorder, costmap_strip

    protocol, episode, specs = _one_episode(args)
    for spec in specs:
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


def cmd_diagnose(args: argparse.Namespace) -> int:
    """Run one episode (or, with `--episode all`, every episode of the protocol) per loop
    source and write a per-perception table of each: the true pose (read by the observer,
    never given to the agent) next to the agent's reference and matches; with several
    episodes also their summaries, one row each (summary-<loops>.csv)."""
    import pandas as pd

    from pixelloop_bench.eval.diagnosis import PerceptionLog, pooled, summarize
    from pixelloop_bench.eval.runner import EpisodeRunner
    from pixelloop_bench.io import atomic_write_text

    protocol, episodes, specs = _episodes(args)
    for spec in specs:
        runner = EpisodeRunner(spec, protocol, args.cache_dir)
        rows = []
        for episode in episodes:
            runner.open_scene(episode.scene)
            env = runner.env
            log = PerceptionLog(lambda env=env: env.pose, runner.run.states)
            rec = runner(episode, observe=log)
            table = log.table()
            path = Path(args.out) / f"{episode.id}-{spec.loop_source}.csv"
            atomic_write_text(path, table.to_csv(index=False, float_format="%.3f"))
            verdict = "success" if rec["success"] else f"failure (dT {rec['dT']:.2f} m)"
            print(f"{episode.id} [{spec.loop_source}]: {verdict}, {rec['steps']} steps; {path}")
            summary = summarize(table)
            rows.append({"episode": episode.id, "success": rec["success"], **summary})
            if len(episodes) == 1:
                for k, v in summary.items():
                    print(f"  {k}: {v:.2f}" if isinstance(v, float) else f"  {k}: {v}")
        runner.close()
        if len(episodes) > 1:
            summaries = pd.DataFrame(rows)
            path = Path(args.out) / f"summary-{spec.loop_source}.csv"
            atomic_write_text(path, summaries.to_csv(index=False, float_format="%.3f"))
            print(f"[{spec.loop_source}] {pooled(summaries)}; {path}")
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


def _one_episode_args(p: argparse.ArgumentParser, protocol: str, example: str, loops: str) -> None:
    """The options of the commands that run one episode per loop source (strip, diagnose)."""
    p.add_argument("--episode", required=True, help=f"episode id, e.g. {example}")
    p.add_argument("--protocol", default=protocol)
    p.add_argument("--agent", default="baselines/pixelloop.yaml")
    p.add_argument("--loops", nargs="+", default=[loops], help="loop sources")
    p.add_argument("--matcher", default=None)
    p.add_argument("--depth", default=None)
    p.add_argument("--localization", default=None)


def _run_records(folder: str) -> tuple[Path, list[dict]]:
    """A run folder and its episode records; a one-line error when it has none."""
    from pixelloop_bench.eval.runner import load_records

    run = Path(folder)
    path = run / "episodes.jsonl"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no episode records (expected a run folder of eval)")
    records = load_records(path)
    if not records:
        raise ValueError(f"{path}: no episode records in the file")
    return run, records


def cmd_tables(args: argparse.Namespace) -> int:
    """Rewrite a run's navigation tables (nav.md, nav.csv) from its episodes.jsonl."""
    from pixelloop_bench.eval.nav_report import records_title, write_nav_tables

    run, records = _run_records(args.run)
    table = write_nav_tables(records, run, args.title or records_title(records))
    print(table.to_string(index=False))
    print(f"written to {run / 'nav.md'}, nav.csv and nav_gains.csv")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """Rebuild a run's report.md and its plots from its episodes.jsonl."""
    from pixelloop_bench.eval.nav_report import records_title
    from pixelloop_bench.eval.run_report import headline_table, write_report

    run, records = _run_records(args.run)
    report = write_report(run, records, args.title or records_title(records))
    print(headline_table(records).to_string(index=False))
    print(f"report: {report}")
    return 0


def register(sub) -> None:
    """Add these commands to the `pixelloop-bench` sub-parsers."""
    p = sub.add_parser("eval", help="the full benchmark: tables I and II")
    p.add_argument("--protocol", default="episodes/protocol-73.json")
    p.add_argument("--scenes", nargs="*", default=None, help="a subset of the scenes")
    p.add_argument("--agents", nargs="+", default=["baselines/pixelloop.yaml"], help="agent files")
    p.add_argument(
        "--loops",
        nargs="+",
        default=["none,gt-covisibility,detected"],
        help="loop sources swept (comma or space separated; file:PATH for a pairs file)",
    )
    p.add_argument("--matcher", default=None, help="override the agents' matcher (gt, ...)")
    p.add_argument("--depth", default=None, help="override the agents' depth (gt, noisy)")
    p.add_argument("--localization", default=None, help="visual or oracle (an ablation)")
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of the live depth noise and RANSAC draws (default 0; others: reruns)",
    )
    p.add_argument("--run-id", default=None, help="results/<run-id>/ (default: derived)")
    p.add_argument("--results", default="results")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--no-costmap-mae", action="store_true", help="skip the Table I stage")
    p.add_argument("--no-loop-report", action="store_true", help="skip the loop report")
    p.add_argument(
        "--no-retry-errors",
        action="store_true",
        help="keep recorded agent errors instead of running those episodes again",
    )
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser("tables", help="rewrite a run's navigation tables from its records")
    p.add_argument("run", help="a run folder, results/<run-id>/, holding episodes.jsonl")
    p.add_argument("--title", default=None, help="the tables' title (default: from records)")
    p.set_defaults(func=cmd_tables)

    p = sub.add_parser("report", help="rebuild a run's report.md and plots from its records")
    p.add_argument("run", help="a run folder, results/<run-id>/, holding episodes.jsonl")
    p.add_argument("--title", default=None, help="the report's title (default: from records)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("strip", help="what an agent saw along one episode (costmap strips)")
    _one_episode_args(p, "episodes/protocol-73.json", "bench_0-g1-s2", "none,detected")
    p.add_argument("--rows", type=int, default=8, help="perceptions drawn, spread evenly")
    p.add_argument("--out", default="results/strips")
    p.set_defaults(func=cmd_strip)

    p = sub.add_parser(
        "diagnose",
        help="per-perception tables of one episode (or all): true pose next to the reference",
    )
    _one_episode_args(p, "episodes/validation.json", "val_0-g2-s2 (or all)", "detected")
    p.add_argument("--out", default="results/diagnosis")
    p.set_defaults(func=cmd_diagnose)

    p = sub.add_parser("smoke", help="quick check on the tiny CI scenes")
    p.set_defaults(func=cmd_smoke)

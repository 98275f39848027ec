"""`pixelloop-bench eval`: everything from an empty cache to the tables.

1. scenes and mapping runs, the protocol check and the geodesic oracle (feasibility);
2. per scene, in parallel: loop pairs of every source, the pixel-level maps and the goal
   plans of the protocol's goals (all cached, so a rerun skips what exists);
3. the navigation sweeps (every agent x loop source, resumable) and their table (Table II),
   with trajectory pictures of shortcut episodes;
4. the loop-quality report and the costmap-MAE table (paper Table I).
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from pixelloop_bench.agents.registry import AgentSpec, load_agent_spec
from pixelloop_bench.eval.errors import SweepIncomplete, error_summary
from pixelloop_bench.eval.run_report import PROVENANCE, headline_table, provenance, write_report
from pixelloop_bench.eval.runner import (
    config_key,
    load_records,
    run_sweep,
)
from pixelloop_bench.eval.workers import map_in_workers
from pixelloop_bench.io import atomic_write_text
from pixelloop_bench.protocol.schema import Protocol, load_protocol

DEFAULT_LOOPS = ("none", "gt-covisibility", "detected")


@dataclass
class EvalOptions:
    protocol: str = "episodes/protocol-73.json"
    agents: tuple[str, ...] = ("baselines/pixelloop.yaml",)
    loop_sources: tuple[str, ...] = DEFAULT_LOOPS
    matcher: str | None = None  # None: each agent file's own
    depth: str | None = None
    localization: str | None = None
    seed: int | None = None  # None: each agent file's own (0 unless it says otherwise)
    scenes: tuple[str, ...] | None = None
    run_id: str | None = None
    results: str = "results"
    workers: int = 2
    costmap_mae: bool = True
    loop_report: bool = True
    pictures: int = 4  # shortcut episodes drawn with every loop source
    cache_dir: str | None = None
    retry_errors: bool = True  # rerun episodes whose record ended with an agent error
    log: object = field(default=print, repr=False)


def episode_seconds(records: list[dict]) -> dict[str, float]:
    """Summed wall time of the recorded episodes per agent and loop source: unlike the times
    of one invocation, it survives resuming (a rerun that only writes the tables adds 0)."""
    total: dict[str, float] = {}
    for r in records:
        key = f"{r['agent']} [{r['loop_source']}]"
        total[key] = total.get(key, 0.0) + float(r["wall_s"])
    return {k: round(v, 1) for k, v in sorted(total.items())}


def agent_specs(opts: EvalOptions) -> list[AgentSpec]:
    """Every agent file x loop source, with the command line's perception options applied."""
    specs = []
    for path in opts.agents:
        base = load_agent_spec(path)
        changes = {
            k: v
            for k, v in (
                ("matcher", opts.matcher),
                ("depth", opts.depth),
                ("localization", opts.localization),
                ("seed", opts.seed),
            )
            if v is not None
        }
        base = base.with_options(**changes)
        for source in opts.loop_sources:
            specs.append(base.with_options(loop_source=source))
    return specs


def default_run_id(specs: list[AgentSpec], protocol: Protocol) -> str:
    s = specs[0]
    size = f"{protocol.sensor.width}x{protocol.sensor.height}"
    return f"eval-{size}-{s.matcher}-{s.depth}-{s.localization}"


def prepare_scene(
    scene_name: str,
    protocol: Protocol,
    configs: list[tuple[str, str, str]],
    cache_dir=None,
    specs: Sequence[AgentSpec] = (),
) -> dict:
    """Loops, maps and goal plans of one scene for every (loop source, matcher, depth), and
    what the agents of `specs` build once per map run (`prepare_agents`)."""
    from pixelloop_bench.agents.navmap import NavMap
    from pixelloop_bench.mapping.maprun import load_map_run
    from pixelloop_bench.scenes.scene import load_scene

    t0 = time.perf_counter()
    scene = load_scene(protocol.scene_source(scene_name), cache_dir)
    run = load_map_run(scene, protocol.sensor, cache_dir=cache_dir)
    episodes = [e for e in protocol.episodes if e.scene == scene_name]
    goals = {(e.goal_frame, tuple(e.goal_pixel)): e for e in episodes}
    out = {"scene": scene_name, "maps": []}
    for source, matcher, depth in configs:
        t1 = time.perf_counter()
        navmap = NavMap(run, source, matcher, depth, cache_dir)
        if matcher == "none":
            continue
        graph = navmap.graph
        for e in goals.values():
            navmap.goal_plan(e, protocol.sensor)
        out["maps"].append(
            {
                "loops": source,
                "matcher": matcher,
                "depth": depth,
                "loop_pairs": len(navmap.loops),
                "nodes": graph.num_nodes,
                "seconds": round(time.perf_counter() - t1, 1),
            }
        )
    prepare_agents(run, specs, cache_dir)
    out["seconds"] = round(time.perf_counter() - t0, 1)
    return out


def prepare_agents(run, specs: Sequence[AgentSpec], cache_dir=None) -> None:
    """Call each agent's optional `prepare_map_run(run, matcher, cache_dir)` (`matcher`: the
    kind its map is built with): what it would otherwise compute (and cache) in its first
    episodes on the scene, in every worker of every sweep, is built here once per scene, in
    parallel over scenes."""
    from pixelloop_bench.agents.registry import make_agent

    done = set()
    for spec in specs:
        key = (spec.agent, spec.matcher, json.dumps(spec.params, sort_keys=True, default=str))
        if key in done:
            continue
        done.add(key)
        hook = getattr(make_agent(spec), "prepare_map_run", None)
        if hook is not None:
            hook(run, spec.matcher, cache_dir)


def prepare(protocol: Protocol, specs: list[AgentSpec], scenes: list[str], opts: EvalOptions):
    configs = sorted({(s.loop_source, s.matcher, s.depth) for s in specs if s.matcher != "none"})
    if not configs:
        return []
    calls = [(name, protocol, configs, opts.cache_dir, specs) for name in scenes]
    return list(map_in_workers(prepare_scene, calls, opts.workers))


def run_eval(opts: EvalOptions) -> Path:
    """The whole benchmark; returns the results folder."""
    from pixelloop_bench.eval.nav_report import write_nav_tables

    log = opts.log
    protocol = load_protocol(opts.protocol)
    scenes = list(opts.scenes or protocol.scenes())
    specs = agent_specs(opts)
    run_id = opts.run_id or default_run_id(specs, protocol)
    out = Path(opts.results) / run_id
    out.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}
    atomic_write_text(out / PROVENANCE, json.dumps(provenance(), indent=1) + "\n")

    t0 = time.perf_counter()
    log(f"\n== loops, maps and goal plans ({len(scenes)} scenes, {opts.workers} workers) ==")
    for row in prepare(protocol, specs, scenes, opts):
        maps = ", ".join(
            f"{m['loops']}: {m['loop_pairs']} loops {m['nodes']} nodes" for m in row["maps"]
        )
        log(f"{row['scene']}: {maps} ({row['seconds']} s)")
    timings["prepare_s"] = time.perf_counter() - t0

    log("\n== navigation ==")
    episodes_file = out / "episodes.jsonl"
    t0 = time.perf_counter()
    failures: dict[str, str] = {}
    for spec in specs:
        try:
            run_sweep(
                protocol,
                spec,
                episodes_file,
                opts.workers,
                opts.cache_dir,
                scenes,
                retry_errors=opts.retry_errors,
            )
        except SweepIncomplete as exc:  # the other sweeps and the tables go on
            failures.update({f"{k} [{spec.loop_source}]": v for k, v in exc.failures.items()})
    timings["navigation_s"] = time.perf_counter() - t0
    keys = {config_key(s, protocol) for s in specs}
    wanted = set(scenes)
    records = [
        r for r in load_records(episodes_file) if r["config_key"] in keys and r["scene"] in wanted
    ]
    title = f"protocol {protocol.name}, {len(scenes)} scenes, sensor {protocol.sensor.tag}"
    table = write_nav_tables(records, out, title)
    log(table.to_string(index=False))
    if opts.pictures:
        draw_pictures(records, protocol, out / "trajectories", opts.pictures, opts.cache_dir)
    depth = specs[0].depth
    if opts.loop_report and depth == "none":
        depth = "noisy"
    if opts.loop_report:
        from pixelloop_bench.loops.quality import write_loop_report

        t0 = time.perf_counter()
        log("\n== loop quality ==")
        write_loop_report(
            run_id,
            scenes,
            protocol.sensor,
            depth,
            opts.results,
            opts.cache_dir,
            scene_sources=protocol.scene_specs,
        )
        log(f"written to {out / 'loops.md'}")
        timings["loops_report_s"] = time.perf_counter() - t0

    map_specs = [s for s in specs if s.matcher != "none"]
    if opts.costmap_mae and not map_specs:
        log("\ncostmap MAE skipped: no agent of this run builds a pixel-level map (matcher none)")
    elif opts.costmap_mae:
        t0 = time.perf_counter()
        log("\n== costmap MAE (Table I) ==")
        write_mae(run_id, scenes, protocol, map_specs[0], opts)
        log(f"written to {out / 'costmap_mae.md'}")
        timings["costmap_mae_s"] = time.perf_counter() - t0

    summary = {"this_invocation_s": timings, "episodes_wall_s": episode_seconds(records)}
    atomic_write_text(out / "timings.json", json.dumps(summary, indent=1))
    written = [out / n for n in ("nav.md", "costmap_mae.md", "loops.md") if (out / n).exists()]
    log(f"\ntables: {', '.join(str(p) for p in written)}")
    report = write_report(out, records, title)
    log(f"\n{headline_table(records).to_string(index=False)}\n\nreport: {report}")
    for line in error_summary(records, failures):
        log(line)
    if failures:
        raise SweepIncomplete(failures)
    return out


def write_mae(run_id: str, scenes: list[str], protocol: Protocol, spec: AgentSpec, opts) -> None:
    from pixelloop_bench.eval.costmap_mae import write_costmap_mae
    from pixelloop_bench.eval.maps import loop_label, run_loops
    from pixelloop_bench.mapping.maprun import load_map_run
    from pixelloop_bench.scenes.scene import load_scene

    loop_sets: dict[str, dict[str, list]] = {}
    for source in opts.loop_sources:
        per_scene = {}
        for name in scenes:
            run = load_map_run(
                load_scene(protocol.scene_source(name), opts.cache_dir),
                protocol.sensor,
                cache_dir=opts.cache_dir,
            )
            per_scene[name] = run_loops(source, run, spec.depth, opts.cache_dir).as_tuples()
        loop_sets[loop_label(source)] = per_scene
    write_costmap_mae(
        run_id,
        scenes,
        protocol.sensor,
        spec.matcher,
        spec.depth,
        loop_sets,
        protocol_name=opts.protocol,
        out_root=opts.results,
        cache_dir=opts.cache_dir,
        log=opts.log,
        workers=opts.workers,
        object_map=object_map_settings(agent_specs(opts)),
    )


def object_map_settings(specs: list[AgentSpec]) -> dict | None:
    """The object map of the run's first object-graph agent (its segmenter and min_shared),
    for the costmap-MAE table; None when no agent of the run uses one."""
    from pixelloop_bench.agents.object_graph_agent import ObjectGraphAgent
    from pixelloop_bench.agents.registry import agent_class

    for spec in specs:
        if issubclass(agent_class(spec.agent), ObjectGraphAgent):
            keys = ("segmenter", "min_shared")
            return {k: spec.params[k] for k in keys if k in spec.params}
    return None


def draw_pictures(records: list[dict], protocol: Protocol, out: Path, count: int, cache_dir):
    """The shortcut episodes whose loop sources differ most in path length, every config drawn."""
    from pixelloop_bench.mapping.maprun import load_map_run
    from pixelloop_bench.scenes.scene import load_scene
    from pixelloop_bench.viz.trajectories import trajectories_picture

    by_episode: dict[str, list[dict]] = {}
    for r in records:
        by_episode.setdefault(r["episode"], []).append(r)
    episodes = {e.id: e for e in protocol.episodes}

    def spread(recs: list[dict]) -> float:
        steps = [r["steps"] for r in recs]
        return max(steps) - min(steps)

    chosen = sorted(
        (k for k, v in by_episode.items() if episodes[k].shortcut and len(v) > 1),
        key=lambda k: -spread(by_episode[k]),
    )[:count]
    for eid in chosen:
        e = episodes[eid]
        scene = load_scene(protocol.scene_source(e.scene), cache_dir)
        run = load_map_run(scene, protocol.sensor, cache_dir=cache_dir)
        trajectories_picture(scene, run, by_episode[eid], e.goal_position).save(out / f"{eid}.png")

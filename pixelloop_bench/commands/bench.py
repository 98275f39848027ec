"""The bench command: speed benchmarks written as Markdown (results/bench.md)."""

from __future__ import annotations

import argparse


def cmd_bench(args: argparse.Namespace) -> int:
    """Timing benchmarks, written as Markdown."""
    from pixelloop_bench.bench.agent_bench import run_agent_bench
    from pixelloop_bench.bench.loops_bench import run_loops_bench
    from pixelloop_bench.bench.mapping_bench import run_mapping_bench
    from pixelloop_bench.bench.sim_bench import run_sim_bench
    from pixelloop_bench.bench.soak_bench import run_soak_bench
    from pixelloop_bench.bench.topo_bench import run_topo_bench
    from pixelloop_bench.io import atomic_write_text

    sections = {
        "sim": lambda: run_sim_bench(args.scene, args.cache_dir, repeats=args.repeats),
        "mapping": lambda: run_mapping_bench(args.scene, args.cache_dir, repeats=3),
        "loops": lambda: run_loops_bench((args.scene,), cache_dir=args.cache_dir),
        "topo": lambda: run_topo_bench((args.scene,), cache_dir=args.cache_dir),
        "agent": lambda: run_agent_bench(
            tuple(args.agents),
            args.agent_protocol,
            args.agent_episodes,
            args.agent_loops,
            repeats=3,
            cache_dir=args.cache_dir,
        ),
        "soak": lambda: run_soak_bench(
            args.agents[0],
            args.soak_protocol,
            args.soak_episodes,
            args.agent_loops,
            cache_dir=args.cache_dir,
        ),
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


def register(sub) -> None:
    """Add these commands to the `pixelloop-bench` sub-parsers."""
    p = sub.add_parser("bench", help="speed benchmarks (results/bench.md)")
    p.add_argument("--scene", default="bench_0")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--only", nargs="*", default=None, help="bench sections to run")
    p.add_argument("--out", default="results/bench.md")
    p.add_argument(
        "--agents",
        nargs="+",
        default=["baselines/pixelloop.yaml"],
        help="agent files timed side by side by the agent section",
    )
    p.add_argument("--agent-protocol", default="episodes/validation.json")
    p.add_argument("--agent-episodes", type=int, default=3)
    p.add_argument("--agent-loops", default="detected")
    p.add_argument(
        "--soak-episodes", type=int, default=200, help="episodes of the soak section's worker"
    )
    p.add_argument("--soak-protocol", default="episodes/tuning.json")
    p.set_defaults(func=cmd_bench)

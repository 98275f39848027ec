"""Soak: many episodes in one worker, its resident memory after each. A worker of a long
sweep must not grow: the benchmark runs thousands of episodes per pool process."""

from __future__ import annotations

import os
import time
from dataclasses import replace

import numpy as np

from pixelloop_bench.agents.registry import load_agent_spec
from pixelloop_bench.eval.runner import EpisodeRunner
from pixelloop_bench.eval.workers import single_threaded
from pixelloop_bench.protocol.schema import load_protocol

FLAT = 0.10  # the last tenth's median RSS may exceed the second tenth's by this share


def resident_mb() -> float:
    """This process's resident memory now (not its peak), in MB."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def soak(agent_file: str, protocol_file: str, episodes: int, loops: str, cache_dir=None):
    """RSS (MB) after each of `episodes` episodes cycled through the protocol, and seconds."""
    single_threaded()
    protocol = load_protocol(protocol_file)
    spec = load_agent_spec(agent_file).with_options(loop_source=loops)
    runner = EpisodeRunner(spec, protocol, cache_dir)
    order = sorted(protocol.episodes, key=lambda e: (e.scene, e.id))
    rss, t0 = [], time.perf_counter()
    try:
        for k in range(episodes):
            runner(replace(order[k % len(order)]))
            rss.append(resident_mb())
    finally:
        runner.close()
    return np.array(rss), time.perf_counter() - t0


def run_soak_bench(
    agent_file: str = "baselines/pixelloop.yaml",
    protocol_file: str = "episodes/tuning.json",
    episodes: int = 200,
    loops: str = "detected",
    cache_dir=None,
) -> str:
    """The soak section of results/bench.md."""
    rss, seconds = soak(agent_file, protocol_file, episodes, loops, cache_dir)
    tenth = max(1, len(rss) // 10)
    early, late = float(np.median(rss[tenth : 2 * tenth])), float(np.median(rss[-tenth:]))
    growth = late / early - 1.0
    marks = sorted({int(i) for i in np.linspace(0, len(rss) - 1, 11)})
    rows = "\n".join(f"| {i + 1} | {rss[i]:.0f} |" for i in marks)
    verdict = "flat" if growth <= FLAT else "GROWS"
    return (
        f"## Soak: {len(rss)} episodes in one worker\n\n"
        f"`{agent_file}`, loops `{loops}`, the episodes of `{protocol_file}` in turn, "
        f"{seconds / 60:.1f} min. Resident memory after each episode; the first tenth warms "
        f"the caches (scenes, maps, map-frame features), so growth compares the last tenth's "
        f"median ({late:.0f} MB) with the second tenth's ({early:.0f} MB): "
        f"**{100 * growth:+.1f} %** ({verdict}: the target is within {100 * FLAT:.0f} %).\n\n"
        "| after episode | RSS (MB) |\n|---|---|\n" + rows + "\n"
    )

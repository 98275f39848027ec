"""Errors that heal: an infrastructure failure (a damaged file, a killed worker) is never
recorded as a result, is retried, and a rerun after the repair gives the clean result; an
agent's own error is recorded, and a rerun tries it again unless told not to."""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pixelloop_bench.agents.registry import AgentSpec, load_agent_spec
from pixelloop_bench.eval.errors import (
    AGENT,
    INFRASTRUCTURE,
    SweepIncomplete,
    error_kind,
    error_summary,
)
from pixelloop_bench.eval.runner import config_key, load_records, run_sweep
from pixelloop_bench.paths import repo_root
from pixelloop_bench.protocol.schema import load_protocol

ROOT = repo_root()
TIMING = ("wall_s", "timings", "peak_rss_mb")


@pytest.fixture(scope="module")
def smoke():
    return load_protocol(ROOT / "episodes" / "smoke.json")


def _same(a: dict, b: dict) -> bool:
    return {k: v for k, v in a.items() if k not in TIMING} == {
        k: v for k, v in b.items() if k not in TIMING
    }


def test_error_kinds():
    import zipfile

    assert error_kind(OSError("cannot read x.png")) == INFRASTRUCTURE
    assert error_kind(zipfile.BadZipFile("truncated")) == INFRASTRUCTURE
    assert error_kind(MemoryError()) == INFRASTRUCTURE
    assert error_kind(RuntimeError("boom")) == AGENT
    assert error_kind(ValueError("bad shape")) == AGENT


def test_damaged_map_frames_heal_on_rerun(tmp_path, smoke, monkeypatch, capsys):
    """The map run's images damaged: the seal catches it and the sweep rebuilds the run,
    recording what a clean run records. A read that fails for a reason no seal sees (here
    injected: the disk refuses the images) is not recorded, the sweep says so, and once the
    disk reads again the rerun records the clean result."""
    from pixelloop_bench.mapping.maprun import MapRun

    cache = tmp_path / "cache"
    subset = replace(smoke, episodes=smoke.episodes[:1], max_steps=80)
    spec = load_agent_spec(ROOT / "baselines" / "pixelloop.yaml").with_options(loop_source="none")
    clean = run_sweep(subset, spec, tmp_path / "clean.jsonl", cache_dir=cache, progress=False)[0]
    assert clean["error"] is None
    rgb = next((cache / "runs").iterdir()) / "rgb"
    for p in rgb.iterdir():
        p.write_bytes(p.read_bytes()[:20])
    capsys.readouterr()
    healed = run_sweep(subset, spec, tmp_path / "healed.jsonl", cache_dir=cache, progress=False)
    assert "damaged" in capsys.readouterr().err and _same(healed[0], clean)

    read = MapRun._read

    def refuse(self, kind, i):
        if kind == "rgb":
            raise OSError(f"cannot read {self.root / kind / f'{i:05d}.png'}")
        return read(self, kind, i)

    monkeypatch.setattr(MapRun, "_read", refuse)
    out = tmp_path / "sweep.jsonl"
    with pytest.raises(SweepIncomplete, match=r"1 episode\(s\) could not be run") as caught:
        run_sweep(subset, spec, out, cache_dir=cache, progress=False)
    assert "cannot read" in caught.value.failures[subset.episodes[0].id]
    assert not out.exists() or load_records(out) == []  # nothing recorded as a result
    monkeypatch.setattr(MapRun, "_read", read)  # the disk reads again
    again = run_sweep(subset, spec, out, cache_dir=cache, progress=False)
    assert len(again) == 1 and _same(again[0], clean)


class Exploding:
    name = "exploding"

    def __init__(self) -> None:
        self.debug, self.timings, self.calls = {}, {}, 0

    def reset(self, episode, context):
        self.episode = episode

    def act(self, observation):
        self.calls += 1
        if self.calls > 3 and self.episode.id.endswith("s0"):
            raise RuntimeError("boom")
        return np.array([0.0, 0.1])


def test_agent_errors_are_recorded_and_retried_on_rerun(tmp_path, smoke, cache_dir):
    spec = AgentSpec(name="exploding", agent=f"{__name__}:Exploding", matcher="none", depth="gt")
    subset = replace(smoke, episodes=smoke.episodes[:2], max_steps=6)
    out = tmp_path / "sweep.jsonl"
    first = run_sweep(subset, spec, out, cache_dir=cache_dir, progress=False)
    by_id = {r["episode"]: r for r in first}
    assert "boom" in by_id[subset.episodes[0].id]["error"]
    assert (
        run_sweep(subset, spec, out, cache_dir=cache_dir, progress=False, retry_errors=False) == []
    )
    again = run_sweep(subset, spec, out, cache_dir=cache_dir, progress=False)
    assert [r["episode"] for r in again] == [subset.episodes[0].id]  # the errored one only
    assert len(load_records(out, config_key(spec, subset))) == 2
    lines = error_summary(load_records(out), {})
    assert len(lines) == 1 and "1 episode(s) ended with an agent error" in lines[0]
    assert "RuntimeError: boom" in lines[0]


class DiesOnce:
    """Kills its worker process the first time it runs an episode whose marker file is
    missing (a worker lost to the machine), then drives as usual."""

    name = "dies-once"

    def __init__(self, marker: str) -> None:
        self.marker, self.debug, self.timings = Path(marker), {}, {}

    def reset(self, episode, context):
        self.episode = episode

    def act(self, observation):
        flag = self.marker.with_name(f"{self.marker.name}-{self.episode.id}")
        if self.episode.id.endswith("s1") and not flag.exists():
            flag.write_text("killed")
            os._exit(1)
        return np.array([0.05, 0.0])


def test_a_killed_worker_is_retried_and_recorded_once(tmp_path, smoke, cache_dir):
    params = {"marker": str(tmp_path / "marker")}
    spec = AgentSpec(
        name="dies-once", agent=f"{__name__}:DiesOnce", params=params, matcher="none", depth="gt"
    )
    subset = replace(smoke, episodes=smoke.episodes[:4], max_steps=5)
    out = tmp_path / "sweep.jsonl"
    records = run_sweep(subset, spec, out, workers=2, cache_dir=cache_dir, progress=False)
    ids = [r["episode"] for r in load_records(out)]
    assert sorted(ids) == sorted(e.id for e in subset.episodes)  # each exactly once
    assert len(out.read_text().splitlines()) == 4 and len(records) == 4
    assert all(r["error"] is None for r in records)


class DiskFails:
    """An agent whose reads fail as a broken disk's do (an OSError from inside `act`)."""

    name = "disk-fails"

    def __init__(self) -> None:
        self.debug, self.timings = {}, {}

    def reset(self, episode, context):
        self.episode = episode

    def act(self, observation):
        if self.episode.id.endswith("s0"):
            raise OSError("cannot read /nowhere/00001.png")
        return np.array([0.05, 0.0])


def test_eval_reports_errors_per_kind_and_exits_non_zero(tmp_path, smoke, cache_dir, capsys):
    from pixelloop_bench.cli import main

    subset = replace(smoke, episodes=smoke.episodes[:2])  # the oracle stage needs the steps
    subset.save(tmp_path / "two.json")
    agent = tmp_path / "disk.yaml"
    agent.write_text(f"name: Disk\nagent: {__name__}:DiskFails\nmatcher: none\ndepth: gt\n")
    args = ["--cache-dir", str(cache_dir), "eval", "--protocol", str(tmp_path / "two.json")]
    args += ["--agents", str(agent), "--loops", "none", "--workers", "1", "--results"]
    args += [str(tmp_path / "results"), "--run-id", "r", "--no-costmap-mae", "--no-loop-report"]
    assert main(args) == 2
    captured = capsys.readouterr()
    assert "1 episode(s) failed for infrastructure reasons (not recorded" in captured.out
    err = captured.err.strip().splitlines()[-1]  # after the progress bars: one line
    assert err.startswith("pixelloop-bench: error: 1 episode(s) could not be run")
    assert "cannot read" in err
    records = load_records(tmp_path / "results" / "r" / "episodes.jsonl")
    assert [r["episode"] for r in records] == [subset.episodes[1].id]  # the other one only

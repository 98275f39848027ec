"""Any scene end to end: a user's small mesh gets a mapping run that fits it, a protocol from
the command line, and an eval run from any working directory."""

from __future__ import annotations

import json
from dataclasses import asdict

import pandas as pd
import pytest
from user_mesh import write_corridor_spec

from pixelloop_bench.cli import main
from pixelloop_bench.config import ConfigError
from pixelloop_bench.mapping.route import RouteConfig
from pixelloop_bench.mapping.route_targets import FLOORS, scaled_targets
from pixelloop_bench.protocol.schema import load_protocol
from pixelloop_bench.scenes.scene import load_scene
from pixelloop_bench.scenes.spec import load_spec


def test_route_targets_scale_with_area():
    bench = asdict(RouteConfig())
    assert scaled_targets(150.0) == bench  # as large as a benchmark scene: its route
    assert scaled_targets(400.0) == bench
    small = scaled_targets(15.0)
    for name, floor in FLOORS.items():
        assert small[name] == floor, name
    mid = scaled_targets(75.0)
    assert mid["min_length"] == pytest.approx(bench["min_length"] / 2)
    assert mid["max_frames"] == bench["max_frames"] // 2
    assert FLOORS["min_length"] < mid["min_length"] < bench["min_length"]


def test_benchmark_scenes_keep_the_benchmark_route(bench_scene, tiny_scene):
    assert RouteConfig.for_scene(bench_scene) == RouteConfig()
    assert RouteConfig.for_scene(tiny_scene) == RouteConfig.for_split("smoke")


def test_route_block_overrides_and_is_strict(tmp_path, cache_dir):
    spec = write_corridor_spec(tmp_path, extra="route:\n  min_length: 12.5\n  min_revisits: 3\n")
    scene = load_scene(spec, cache_dir)
    cfg = RouteConfig.for_scene(scene)
    assert (cfg.min_length, cfg.min_revisits) == (12.5, 3)
    assert cfg.max_length == scaled_targets(scene.navgrid.area())["max_length"]
    # the block shapes the mapping run only: the built scene is the same
    (tmp_path / "plain").mkdir()
    assert load_scene(write_corridor_spec(tmp_path / "plain"), cache_dir).key == scene.key
    bad = write_corridor_spec(tmp_path, name="bad", extra="route:\n  min_lenght: 12\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: field 'route'.*min_lenght"):
        load_spec(bad)
    worse = write_corridor_spec(tmp_path, name="worse", extra="route:\n  min_length: -1\n")
    with pytest.raises(ConfigError, match=r"worse\.yaml: field 'route': min_length must be > 0"):
        load_spec(worse)


def test_small_mesh_end_to_end_from_another_folder(tmp_path, monkeypatch, capsys):
    """make-protocol on a 15 m^2 L-shaped corridor, then eval with the PixelLoop agent, run
    from a folder that is not the checkout."""
    scene_dir = tmp_path / "my_scene"
    scene_dir.mkdir()
    spec = write_corridor_spec(scene_dir)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    cache = str(tmp_path / "cache")
    out = "corridor.json"
    args = ["--cache-dir", cache, "make-protocol", "--scenes", str(spec), "--goals", "2"]
    assert main([*args, "--episodes", "2", "--out", out]) == 0
    protocol = load_protocol(work / out)
    assert [e.scene for e in protocol.episodes] == ["my_corridor"] * 2
    assert protocol.scene_source("my_corridor") == str(spec.resolve())
    text = json.loads((work / out).read_text())
    assert text["scene_specs"] == {"my_corridor": "../my_scene/my_corridor.yaml"}
    route = text["generator"]["route_configs"]["my_corridor"]
    assert route["min_length"] < RouteConfig().min_length  # scaled to the scene

    evaluation = ["--cache-dir", cache, "eval", "--protocol", out, "--run-id", "corridor"]
    quick = ["--loops", "none", "--workers", "1", "--no-costmap-mae", "--no-loop-report"]
    assert main([*evaluation, *quick, "--results", "results"]) == 0
    oracle = [json.loads(line) for line in open(work / "results/protocol/oracle.jsonl")]
    assert len(oracle) == 2 and all(r["success"] for r in oracle)
    records = [json.loads(line) for line in open(work / "results/corridor/episodes.jsonl")]
    assert sorted(r["episode"] for r in records) == [e.id for e in protocol.episodes]
    assert all(r["agent"].startswith("PixelLoop") and r["error"] is None for r in records)
    table = pd.read_csv(work / "results/corridor/nav.csv")
    assert table.loc[0, "episodes"] == 2 and table.loc[0, "SR"] == pytest.approx(
        100.0 * sum(r["success"] for r in records) / 2
    )


def test_a_scene_without_a_protocol_gets_one_line(tmp_path, capsys):
    spec = write_corridor_spec(tmp_path)
    args = ["--cache-dir", str(tmp_path / "cache"), "make-protocol", "--scenes", str(spec)]
    assert main([*args, "--goals", "6", "--out", str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "my_corridor: found only" in err and "need 6" in err
    assert not (tmp_path / "p.json").exists()


def test_a_route_that_cannot_be_met_gets_one_line(tmp_path, capsys):
    spec = write_corridor_spec(tmp_path, extra="route:\n  min_revisits: 400\n  attempts: 1\n")
    args = ["--cache-dir", str(tmp_path / "cache"), "map-run", "--scene", str(spec)]
    with pytest.raises(ConfigError):
        load_spec(spec)  # `attempts` is not a target a spec sets
    spec.write_text(spec.read_text().replace("  attempts: 1\n", ""))
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no mapping route met the constraints" in err
    assert "route:" in err


def test_project_files_resolve_from_any_folder(tmp_path, monkeypatch):
    from pixelloop_bench import paths
    from pixelloop_bench.agents.registry import load_agent_spec

    monkeypatch.chdir(tmp_path)
    assert load_protocol("smoke").name == "smoke"  # a named protocol
    assert load_protocol("episodes/smoke.json").name == "smoke"
    assert load_agent_spec("baselines/pixelloop.yaml").name == "PixelLoop"
    # an installed package without a checkout: the data files under sys.prefix/share
    share = tmp_path / "prefix" / "share" / "pixelloop-bench" / "baselines"
    share.mkdir(parents=True)
    (share / "mine.yaml").write_text("name: Mine\nagent: oracle\n")
    monkeypatch.setattr(paths, "repo_root", lambda: None)
    monkeypatch.setattr(paths.sys, "prefix", str(tmp_path / "prefix"))
    assert load_agent_spec("baselines/mine.yaml").name == "Mine"
    with pytest.raises(ConfigError, match="baselines/nothing.yaml: cannot read file"):
        load_agent_spec("baselines/nothing.yaml")

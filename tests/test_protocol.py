from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import trimesh
from reference_geodesic import room

from pixelloop_bench.agents.registry import load_agent_spec
from pixelloop_bench.eval.runner import run_sweep
from pixelloop_bench.paths import repo_root
from pixelloop_bench.protocol.catalog import build_protocol, protocol_path
from pixelloop_bench.protocol.schema import Protocol, ProtocolError, load_protocol
from pixelloop_bench.protocol.validate import validate_protocol
from pixelloop_bench.scenes.scene import load_scene

ROOT = repo_root()


@pytest.fixture(scope="module")
def smoke(cache_dir) -> Protocol:
    return build_protocol("smoke", cache_dir)


def test_smoke_protocol_regenerates_byte_identically(smoke):
    assert smoke.to_json() == protocol_path("smoke").read_text()


def test_smoke_protocol_shape(smoke):
    assert len(smoke.episodes) == 8 and smoke.success_radius == 0.5 and smoke.max_steps == 750
    for e in smoke.episodes:
        assert 1.5 <= e.d0 <= 8.0 and e.detour_ratio >= 1.0 - 1e-6
    assert sum(e.shortcut for e in smoke.episodes) >= 0.4 * len(smoke.episodes)


def test_committed_protocols_validate(cache_dir):
    for name in ("smoke.json",):
        errors, _ = validate_protocol(load_protocol(ROOT / "episodes" / name), cache_dir)
        assert errors == []


def test_benchmark_protocol_file_meets_the_protocol():
    p = load_protocol(ROOT / "episodes" / "protocol-73.json")
    assert len(p.episodes) == 73 and p.scenes() == [f"bench_{i}" for i in range(6)]
    for scene in p.scenes():
        eps = [e for e in p.episodes if e.scene == scene]
        goals = {e.goal_frame for e in eps}
        assert len(goals) == 3
        assert all(3 <= sum(e.goal_frame == g for e in eps) <= 5 for g in goals)
    assert all(3.0 <= e.d0 <= 20.0 for e in p.episodes)
    assert sum(e.shortcut for e in p.episodes) >= 0.4 * 73
    assert len({e.detour_ratio < 1.5 for e in p.episodes}) == 2  # the rest spread below 2


def write(path: Path, protocol: Protocol, edit) -> Path:
    data = json.loads(protocol.to_json())
    edit(data)
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d.update(schema_version=7), "field 'schema_version': expected 1, got 7"),
        (lambda d: d["episodes"][1].pop("d0"), r"episodes\[1\].*missing fields \['d0'\]"),
        (lambda d: d["episodes"][0].update(start_frame="x"), "field 'start_frame': expected int"),
        (lambda d: d["episodes"][0].update(goal_pixel=[1]), "field 'goal_pixel': expected 2"),
        (lambda d: d["episodes"][2].update(id=d["episodes"][0]["id"]), "duplicate episode ids"),
        (lambda d: d.update(success_radius=-1), "field 'success_radius': expected metres > 0"),
        (lambda d: d.update(success_radius="abc"), "field 'success_radius': expected metres"),
        (lambda d: d.update(max_steps=0), "field 'max_steps': expected an integer >= 1, got 0"),
        (lambda d: d.update(max_steps=7.5), "field 'max_steps': expected an integer"),
        (lambda d: d.update(episodes=[]), "field 'episodes': expected a non-empty list"),
        (
            lambda d: d["episodes"][3]["start_pose"].__setitem__(2, float("nan")),
            r"episodes\[3\].*field 'start_pose': expected 3 finite numbers",
        ),
        (lambda d: d["episodes"][0].update(d0=float("inf")), "field 'd0': expected float"),
        (lambda d: d["episodes"][0].update(d0=0.0), "field 'd0': expected a number > 0"),
        (lambda d: d["episodes"][0].update(goal_frame=-2), "field 'goal_frame': expected a frame"),
    ],
)
def test_schema_errors_name_episode_and_field(tmp_path, smoke, edit, message):
    with pytest.raises(ProtocolError, match=message):
        load_protocol(write(tmp_path / "p.json", smoke, edit))


@pytest.fixture(scope="module")
def two_rooms_yaml(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("two")
    mesh = trimesh.util.concatenate([room(3.0, 3.0), room(3.0, 3.0).apply_translation((4, 0, 0))])
    mesh.export(folder / "rooms.obj")
    path = folder / "two_rooms.yaml"
    path.write_text("name: two_rooms\nsplit: user\nkind: mesh\nmesh:\n  path: rooms.obj\n")
    return path


def test_validation_errors_name_episode_and_field(tmp_path, smoke, cache_dir, two_rooms_yaml):
    e0 = smoke.episodes[0]
    two = load_scene(two_rooms_yaml, cache_dir)
    cases = {
        "field 'scene': unknown scene 'nowhere'": replace(e0, scene="nowhere"),
        "field 'start_pose'": replace(e0, start_pose=(-40.0, -40.0, 0.0)),
        "field 'd0': stored": replace(e0, d0=e0.d0 + 0.5),
        "outside the protocol range": replace(e0, d0=25.0),
        "field 'goal_position': on island": replace(
            e0,
            scene=str(two_rooms_yaml),
            scene_key=two.key,
            start_pose=(1.5, 1.5, 0.0),
            goal_position=(5.5, 1.5, 0.0),
        ),
        "field 'scene_key'": replace(e0, scene_key="tiny_ring-0000"),
        "field 'goal_pixel': (0, 0) of goal_frame": replace(e0, goal_pixel=(0, 0)),
    }
    for message, episode in cases.items():
        bad = replace(smoke, episodes=(episode,))
        errors, _ = validate_protocol(bad, cache_dir)
        assert any(message in err and f"({e0.id})" in err for err in errors), (message, errors)
    assert validate_protocol(smoke, cache_dir)[0] == []


def test_oracle_reaches_every_smoke_episode(tmp_path, smoke, cache_dir):
    spec = load_agent_spec(ROOT / "baselines" / "oracle.yaml")
    records = run_sweep(smoke, spec, tmp_path / "oracle.jsonl", cache_dir=cache_dir, progress=False)
    assert len(records) == 8
    for r in records:
        assert r["success"] and r["error"] is None and r["steps"] < 750
        assert r["dT"] <= 0.5 and abs(r["d0"] - r["d0_protocol"]) < 0.01
        assert np.all(np.abs(np.diff(np.array(r["trajectory"])[:, :2], axis=0)) <= 0.0501)


def test_results_do_not_depend_on_workers(tmp_path, smoke, cache_dir):
    spec = load_agent_spec(ROOT / "baselines" / "oracle.yaml")
    subset = replace(smoke, episodes=smoke.episodes[:4])
    one = run_sweep(
        subset, spec, tmp_path / "one.jsonl", workers=1, cache_dir=cache_dir, progress=False
    )
    two = run_sweep(
        subset, spec, tmp_path / "two.jsonl", workers=2, cache_dir=cache_dir, progress=False
    )

    def strip(rs):
        return sorted((r["episode"], r["steps"], r["p"], r["trajectory"]) for r in rs)

    assert strip(one) == strip(two)


def test_benchmark_protocol_regenerates_byte_identically(cache_dir):
    """`pixelloop-bench make-protocol` reproduces the committed 73-episode file exactly."""
    assert (
        build_protocol("pixelloop-73", cache_dir).to_json()
        == protocol_path("pixelloop-73").read_text()
    )

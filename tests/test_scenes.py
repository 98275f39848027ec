from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
import pytest

from pixelloop_bench.config import ConfigError
from pixelloop_bench.scenes.build import ensure_built, generate_bodies
from pixelloop_bench.scenes.layout import shared_wall
from pixelloop_bench.scenes.scene import Scene, list_scenes, load_scene, resolve_spec
from pixelloop_bench.scenes.spec import load_spec

BENCH = [f"bench_{i}" for i in range(6)]


def write_spec(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scene.yaml"
    path.write_text(text)
    return path


GOOD = """name: t
split: smoke
seed: 1
layout:
  footprint: [5.2, 5.2]
  corridor: none
  min_room: 2.4
  max_room: 2.7
  min_cycles: 1
"""


@pytest.mark.parametrize(
    "edit, words",
    [
        (("seed: 1", "seed: one"), ["field 'seed'", "an integer"]),
        (("split: smoke", "split: test"), ["field 'split'", "'benchmark'"]),
        (("  min_cycles: 1", "  min_cycles: 1\n  colour: red"), ["field 'layout'", "'colour'"]),
        (("  min_room: 2.4", "  min_room: 0.5"), ["field 'layout'", "min_room must be > 1.0"]),
        (("  corridor: none", "  corridor: spiral"), ["layout.corridor", "'straight'"]),
        (("  footprint: [5.2, 5.2]", "  footprint: [5.2]"), ["layout.footprint"]),
        (("name: t", "name: t/x"), ["name must be letters"]),
        (("layout:", "furniture:\n  shapes: [throne]\nlayout:"), ["unknown furniture shape"]),
    ],
)
def test_malformed_spec_names_the_field(tmp_path, edit, words):
    path = write_spec(tmp_path, GOOD.replace(*edit))
    with pytest.raises(ConfigError) as err:
        load_spec(path)
    assert str(path) in str(err.value)
    for word in words:
        assert word in str(err.value)


def test_unknown_scene_name_lists_known_ones():
    with pytest.raises(ConfigError, match="unknown scene 'nowhere'.*bench_0"):
        resolve_spec("nowhere")


def test_impossible_cycles_is_a_clear_error(tmp_path, cache_dir):
    spec = load_spec(write_spec(tmp_path, GOOD.replace("min_cycles: 1", "min_cycles: 5")))
    with pytest.raises(ValueError, match="field 'layout.min_cycles'.*the spec asks for 5"):
        ensure_built(spec, cache_dir)
    path = write_spec(tmp_path, GOOD.replace("min_cycles: 1", "min_cycles: 5"))
    with pytest.raises(ConfigError, match=rf"{path}: field 'layout.min_cycles'"):
        load_scene(path, cache_dir)  # the message names the file
    assert not list((cache_dir / "scenes").glob("t-*")), "a failed build must leave nothing"


def test_splits_are_declared():
    assert list_scenes("benchmark") == BENCH
    assert list_scenes("validation") == ["val_0"]
    assert len(list_scenes("smoke")) >= 2
    assert len(list_scenes("train")) >= 2


@pytest.mark.parametrize("name", BENCH)
def test_benchmark_scene_meets_the_protocol(name, cache_dir):
    scene = load_scene(name, cache_dir)
    grid = scene.navgrid
    assert 80.0 <= grid.area() <= 250.0
    # one island holds essentially all of the floor (hollows inside furniture are dropped)
    assert (grid.islands == 0).sum() * grid.cell_size**2 >= 0.97 * grid.area()
    plan = scene.floorplan
    assert plan["cycle_rank"] >= 2
    furniture = [b for b in scene.bodies if b["footprint"]]
    assert len(furniture) >= 15
    assert len({b["category"] for b in furniture}) >= 5
    assert len({b["instance_id"] for b in scene.bodies}) == len(scene.bodies)


@pytest.mark.parametrize("name", BENCH)
def test_rooms_meet_across_walls_without_doors(name):
    """Spatially close but not directly connected: some shared walls have no door."""
    _, plan = generate_bodies(resolve_spec(name))
    shared = sum(
        shared_wall(a, b) is not None for i, a in enumerate(plan.rooms) for b in plan.rooms[i + 1 :]
    )
    assert shared - len(plan.doors) >= 3


def test_benchmark_layouts_differ_and_models_repeat(cache_dir):
    plans = [load_scene(n, cache_dir).floorplan for n in BENCH]
    signatures = {tuple(tuple(r["rect"]) for r in p["rooms"]) for p in plans}
    assert len(signatures) == len(BENCH)
    repeats = 0
    for name in BENCH:
        furniture = [b for b in load_scene(name, cache_dir).bodies if b["footprint"]]
        repeats += len(furniture) - len({b["model_id"] for b in furniture})
    assert repeats >= 6, "identical furniture models should recur (deliberate aliasing)"


def _digests(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name != "navgrid.npz"
    }


def test_build_is_byte_identical(tmp_path):
    spec = resolve_spec("tiny_ring")
    a = ensure_built(spec, tmp_path / "a")
    b = ensure_built(spec, tmp_path / "b")
    assert a.name == b.name
    da, db = _digests(a), _digests(b)
    assert len(da) > 10 and da == db
    ga, gb = Scene.open(a).navgrid, Scene.open(b).navgrid
    assert np.array_equal(ga.navigable, gb.navigable) and ga.origin == gb.origin


def test_cache_key_follows_the_spec(tmp_path):
    spec = resolve_spec("tiny_ring")
    other = load_spec(
        write_spec(tmp_path, Path(spec_path("tiny_ring")).read_text().replace("seed: 7", "seed: 8"))
    )
    assert spec.content_hash("1") != other.content_hash("1")
    assert spec.content_hash("1") != spec.content_hash("2")  # generator version is in the key


def spec_path(name: str) -> Path:
    from pixelloop_bench.paths import envs_dir

    return envs_dir() / f"{name}.yaml"


def test_textures_are_never_stretched(tiny_scene):
    """Every triangle maps to texture at exactly texel_size metres per texel."""
    import cv2

    from pixelloop_bench.scenes.importer import load_parts
    from pixelloop_bench.scenes.spec import MeshSpec

    texel = resolve_spec("tiny_ring").appearance.texel_size
    for body in tiny_scene.bodies:
        obj = tiny_scene.root / body["mesh"]
        part = load_parts(MeshSpec(str(obj)))[0]
        h, w = cv2.imread(str(obj.with_suffix(".png"))).shape[:2]
        uv = np.asarray(part.visual.uv) * [w, h]
        tri = part.triangles
        tuv = uv[part.faces]
        for i, j in ((0, 1), (1, 2), (2, 0)):
            metres = np.linalg.norm(tri[:, i] - tri[:, j], axis=1)
            texels = np.linalg.norm(tuv[:, i] - tuv[:, j], axis=1)
            ok = metres > 1e-3
            assert np.allclose(texels[ok] * texel, metres[ok], rtol=1e-3, atol=2e-4), body["name"]


def test_rooms_have_distinct_detailed_textures(tiny_scene):
    import cv2

    walls = [b for b in tiny_scene.bodies if b["category"] == "wall"]
    images = [cv2.imread(str((tiny_scene.root / b["mesh"]).with_suffix(".png"))) for b in walls]
    assert len({hashlib.sha256(i.tobytes()).hexdigest() for i in images}) == len(images)
    for img in images:
        grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(float)
        assert cv2.Laplacian(grey, cv2.CV_64F).std() > 2.0, "texture lacks fine detail"


def test_tiny_scenes_are_small_with_a_cycle(cache_dir):
    for name in list_scenes("smoke"):
        scene = load_scene(name, cache_dir)
        assert 5.0 <= scene.navgrid.area() <= 40.0
        assert scene.floorplan["cycle_rank"] >= 1
        assert scene.navgrid.num_islands == 1
        assert math.isfinite(
            scene.oracle.geodesic_distance(
                scene.oracle.sample_navigable(np.random.default_rng(0)),
                scene.oracle.sample_navigable(np.random.default_rng(1)),
            )
        )


def test_geodesics_match_16_connected_dijkstra_on_a_benchmark_scene(bench_scene):
    from reference_geodesic import dijkstra_16

    grid, oracle = bench_scene.navgrid, bench_scene.oracle
    rng = np.random.default_rng(3)
    goals = [oracle.sample_navigable(rng, island=0) for _ in range(6)]
    ref = dijkstra_16(grid.navigable, grid.cell_size, [grid.world_to_cell(g) for g in goals])
    errors = []
    for goal, dist in zip(goals, ref, strict=True):
        for _ in range(6):
            start = oracle.sample_navigable(rng, island=0)
            expected = dist[grid.world_to_cell(start)]
            if math.dist(start[:2], goal[:2]) > 1.0:
                errors.append(oracle.geodesic_distance(start, goal) / expected - 1.0)
    assert len(errors) >= 30
    assert max(abs(e) for e in errors) < 0.03

"""A damaged cache is detected and rebuilt: every artifact kind truncated, garbled or
replaced is rebuilt with a one-line warning naming its path, and the rebuilt files equal the
clean ones (so no trajectory changes without notice)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from pixelloop_bench.agents.navmap import NavMap
from pixelloop_bench.agents.place_ranking import DenseVlad
from pixelloop_bench.cache_integrity import file_problem, folder_problem, seal_bytes, seal_path
from pixelloop_bench.mapping.maprun import load_map_run
from pixelloop_bench.protocol.schema import load_protocol
from pixelloop_bench.scenes.scene import load_scene
from pixelloop_bench.sim.camera import SensorSettings


def truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: max(1, path.stat().st_size // 2)])


def garble(path: Path) -> None:
    """The same size, one byte changed in the middle (what a size check cannot see)."""
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))


def digest(folder: Path) -> dict[str, str]:
    return {
        p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def contents(path: Path):
    """A file's content: an npz's arrays (its zip headers carry the time it was written, and
    a graph's `meta` its build times)."""
    if path.suffix != ".npz":
        return path.read_bytes()
    with np.load(path) as z:
        return {k: z[k].tobytes() for k in z.files if k != "meta"}


def warned(capsys, path: Path) -> None:
    err = capsys.readouterr().err.strip().splitlines()
    hits = [line for line in err if str(path) in line and "damaged" in line]
    assert len(hits) == 1 and "rebuilding" in hits[0], err


def test_a_seal_catches_truncation_garbling_and_a_missing_seal(tmp_path):
    path = tmp_path / "a.npy"
    data = b"x" * 1000
    path.write_bytes(data)
    assert "no integrity seal" in file_problem(path)
    seal_bytes(path, data)
    assert file_problem(path) is None
    garble(path)
    assert file_problem(path) == "its content differs from the sealed content"
    truncate(path)
    assert file_problem(path) == "500 bytes, sealed with 1000"
    seal_path(path).write_text("{not json")
    assert file_problem(path) == "its integrity seal is unreadable"


@pytest.fixture()
def fresh_cache(tmp_path) -> Path:
    return tmp_path / "cache"


@pytest.mark.parametrize(
    "damage, target",
    [
        (truncate, "navgrid.npz"),
        (garble, "navgrid.npz"),
        (truncate, "scene.json"),
        (garble, "bodies/*.obj"),  # a mesh changed in place
        (lambda p: p.unlink(), "bodies/*.png"),  # a texture gone
    ],
)
def test_damaged_scene_is_rebuilt(fresh_cache, capsys, damage, target):
    clean = load_scene("tiny_ring", fresh_cache)
    before = digest(clean.root)
    victim = sorted(clean.root.glob(target))[0]
    damage(victim)
    capsys.readouterr()
    again = load_scene("tiny_ring", fresh_cache)
    warned(capsys, again.root)
    assert digest(again.root) == before and folder_problem(again.root) is None


def test_a_shrunk_mesh_is_rebuilt(fresh_cache, capsys):
    clean = load_scene("tiny_ring", fresh_cache)
    before = digest(clean.root)
    obj = sorted(clean.root.glob("bodies/*.obj"))[0]
    lines = []
    for line in obj.read_text().splitlines():
        if line.startswith("v "):
            x, y, z = (float(v) * 0.3 for v in line.split()[1:4])
            line = f"v {x:.6f} {y:.6f} {z:.6f}"
        lines.append(line)
    obj.write_text("\n".join(lines) + "\n")
    capsys.readouterr()
    again = load_scene("tiny_ring", fresh_cache)
    warned(capsys, again.root)
    assert digest(again.root) == before


@pytest.mark.parametrize(
    "damage, target",
    [(truncate, "rgb/00040.png"), (garble, "depth/00010.png"), (truncate, "run.json")],
)
def test_damaged_map_run_is_rebuilt(fresh_cache, capsys, damage, target):
    scene = load_scene("tiny_ring", fresh_cache)
    run = load_map_run(scene, SensorSettings(), cache_dir=fresh_cache)
    before = digest(run.root)
    damage(run.root / target)
    capsys.readouterr()
    again = load_map_run(scene, SensorSettings(), cache_dir=fresh_cache)
    warned(capsys, again.root)
    assert digest(again.root) == before


def _navmap(cache: Path) -> NavMap:
    scene = load_scene("tiny_ring", cache)
    run = load_map_run(scene, SensorSettings(), cache_dir=cache)
    return NavMap(run, "gt-covisibility", "classical", "noisy", cache)


def test_damaged_map_files_are_rebuilt(fresh_cache, capsys):
    """The pixel graph, the window matches, a goal plan and the loop pairs."""
    from pixelloop_bench.loops.cache import cache_path
    from pixelloop_bench.loops.registry import get_loop_source

    navmap = _navmap(fresh_cache)
    episode = next(e for e in load_protocol("smoke").episodes if e.scene == "tiny_ring")
    plan = navmap.goal_plan(episode, SensorSettings())
    nodes = navmap.graph.num_nodes
    root = Path(navmap.planner.cache_dir).parent
    windows = sorted(fresh_cache.glob("maps/*/window-matches.npz"))  # shared across loops
    files = [root / "graph.npz", *windows, *root.glob("goals/*.npz")]
    assert len(files) == 3
    pairs = cache_path(get_loop_source("gt-covisibility"), navmap.run, fresh_cache)
    files.append(pairs)
    before = {p: contents(p) for p in files}
    for k, path in enumerate(files):
        (garble if k % 2 else truncate)(path)
    capsys.readouterr()
    again = _navmap(fresh_cache)
    again_plan = again.goal_plan(episode, SensorSettings())
    assert again.graph.num_nodes == nodes
    np.testing.assert_array_equal(again_plan.node_dist, plan.node_dist)
    err = capsys.readouterr().err
    for path in files:
        assert f"{path}: damaged" in err, path
        assert contents(path) == before[path], path


def test_damaged_place_descriptors_are_rebuilt(tmp_path, capsys):
    rng = np.random.default_rng(0)
    rgbs = [(rng.random((120, 160, 3)) * 255).astype(np.uint8) for _ in range(3)]
    cache = tmp_path / "run-vlad.npy"
    first = DenseVlad(rgbs, cache).map
    stored = next(p for p in tmp_path.iterdir() if p.suffix == ".npy")
    garble(stored)
    capsys.readouterr()
    again = DenseVlad(rgbs, cache).map
    warned(capsys, stored)
    np.testing.assert_array_equal(again, first)

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet_data
import pytest
import trimesh
from PIL import Image
from reference_geodesic import room

from pixelloop_bench.config import ConfigError
from pixelloop_bench.scenes.importer import load_parts
from pixelloop_bench.scenes.scene import load_scene
from pixelloop_bench.scenes.spec import MeshSpec, load_spec
from pixelloop_bench.sim.camera import Intrinsics, camera_pose
from pixelloop_bench.sim.renderer import Renderer


def mesh_scene(folder: Path, mesh_file: str, extra: str = "") -> Path:
    path = folder / f"{Path(mesh_file).stem}.yaml"
    path.write_text(
        f"name: {Path(mesh_file).stem}\nsplit: user\nkind: mesh\nmesh:\n  path: {mesh_file}\n"
        + extra
    )
    return path


def test_pybullet_data_mesh_becomes_a_scene(tmp_path, cache_dir):
    """The samurai monastery that ships with pybullet_data: y-up, metres, untextured parts."""
    obj = Path(pybullet_data.getDataPath()) / "samurai_monastry.obj"
    spec_path = tmp_path / "samurai.yaml"
    spec_path.write_text(
        f"name: samurai\nsplit: user\nkind: mesh\nmesh:\n  path: {obj}\n  up_axis: 'y'\n"
        "nav:\n  cell_size: 0.1\n"
    )
    scene = load_scene(load_spec(spec_path), cache_dir)
    grid = scene.navgrid
    lo, hi = np.array(scene.manifest["bounds"])
    assert hi[2] - lo[2] == pytest.approx(30.36, abs=0.05)  # y extent of the file is now z
    assert grid.area() > 1000.0
    assert len(scene.bodies) > 50
    p = scene.oracle.sample_navigable(np.random.default_rng(0))
    with Renderer(scene.render_bodies(), Intrinsics.from_hfov(160, 120, 90.0)) as r:
        frame = r.render(camera_pose(p[0], p[1], 0.0, p[2] + 0.9))
    assert (frame.instance >= 0).mean() > 0.3 and frame.rgb.std() > 1.0


def textured_room() -> trimesh.Trimesh:
    mesh = room(3.0, 2.0)
    rng = np.random.default_rng(0)
    image = Image.fromarray((rng.random((64, 64, 3)) * 255).astype(np.uint8))
    uv = rng.random((len(mesh.vertices), 2))
    mesh.visual = trimesh.visual.TextureVisuals(uv=uv, image=image)
    return mesh


def test_units_and_up_axis(tmp_path):
    mesh = textured_room()
    mesh.apply_transform(
        trimesh.transformations.rotation_matrix(-np.pi / 2, (1, 0, 0))
    )  # z-up to y-up
    mesh.apply_scale(100.0)  # metres to centimetres
    mesh.export(tmp_path / "room_cm.glb")
    parts = load_parts(MeshSpec(str(tmp_path / "room_cm.glb"), units=0.01, up_axis="y"))
    bounds = trimesh.util.concatenate(parts).bounds
    assert np.allclose(bounds, [[-0.1, -0.1, -0.1], [3.1, 2.1, 2.5]], atol=1e-4)


@pytest.mark.parametrize("suffix", [".glb", ".ply", ".obj"])
def test_formats_import_with_textures(tmp_path, cache_dir, suffix):
    mesh = textured_room() if suffix != ".ply" else room(3.0, 2.0)
    if suffix == ".ply":
        mesh.visual.face_colors = np.random.default_rng(1).integers(0, 255, (len(mesh.faces), 4))
    mesh.export(tmp_path / f"room{suffix}")
    scene = load_scene(load_spec(mesh_scene(tmp_path, f"room{suffix}")), cache_dir)
    assert 3.0 * 2.0 * 0.8 < scene.navgrid.area() < 3.0 * 2.0
    for body in scene.bodies:
        assert (scene.root / body["mesh"]).with_suffix(".png").exists()
    p = scene.oracle.sample_navigable(np.random.default_rng(0))
    with Renderer(scene.render_bodies(), Intrinsics.from_hfov(64, 48, 90.0)) as r:
        frame = r.render(camera_pose(p[0], p[1], 0.0, 0.9))
    assert (frame.instance >= 0).all() and frame.rgb.std() > 5.0


def test_bad_mesh_specs(tmp_path):
    (tmp_path / "x.stl").write_text("solid x\nendsolid x\n")
    with pytest.raises(ConfigError, match="mesh.*must end in .obj, .glb"):
        load_spec(mesh_scene(tmp_path, "x.stl"))
    with pytest.raises(ConfigError, match="mesh.path.*no such file"):
        load_spec(mesh_scene(tmp_path, "missing.obj"))
    with pytest.raises(ConfigError, match="units must be > 0"):
        load_spec(mesh_scene(tmp_path, "x.stl".replace("stl", "obj"), "  units: 0\n"))
    (tmp_path / "empty.obj").write_text("# nothing\n")
    with pytest.raises(ValueError, match="empty.obj: mesh has no triangles"):
        load_parts(MeshSpec(str(tmp_path / "empty.obj")))


def test_a_garbage_mesh_is_one_clear_line(tmp_path, cache_dir):
    (tmp_path / "bad.obj").write_bytes(b"garbage\x00\xff\xfe not an obj \x81\x82")
    spec = mesh_scene(tmp_path, "bad.obj")
    with pytest.raises(ConfigError, match=r"bad\.yaml: .*bad\.obj: cannot load mesh \(not a"):
        load_scene(spec, cache_dir)

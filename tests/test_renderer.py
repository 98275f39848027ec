from __future__ import annotations

import numpy as np
import pytest

from pixelloop_bench.sim.camera import Intrinsics, backproject, camera_pose, project, transform
from pixelloop_bench.sim.renderer import RenderBody, Renderer


def plane_obj(path, corners) -> RenderBody:
    """A double-sided quad."""
    lines = [f"v {x} {y} {z}" for x, y, z in corners]
    lines += ["f 1 2 3", "f 1 3 4", "f 3 2 1", "f 4 3 1"]
    path.write_text("\n".join(lines) + "\n")
    return RenderBody(path, 0)


@pytest.mark.parametrize("size", [(160, 120), (320, 240)])
@pytest.mark.parametrize("axis", ["u", "v"])
def test_rendered_pixels_follow_the_intrinsics(tmp_path, size, axis):
    """A plane edge at pixel coordinate c + d covers pixel c+1 but not c when d > 0 (pixel
    centres at integer coordinates, principal point at (W/2, H/2))."""
    w, h = size
    intr = Intrinsics.from_hfov(w, h, 90.0)
    pose = camera_pose(0.0, 0.0, 0.0, 1.0)  # looking along +x
    for k, frac in enumerate((-0.2, 0.2)):
        centre = (intr.cx if axis == "u" else intr.cy) + 7
        edge = centre + frac
        off = (edge - (intr.cx if axis == "u" else intr.cy)) / intr.fx * 3.0
        if axis == "u":  # camera x is world -y: the plane covers camera x >= off
            corners = [(3, -off, -5), (3, -20, -5), (3, -20, 6), (3, -off, 6)]
        else:  # camera y is world -z: the plane covers camera y >= off
            corners = [(3, -20, -5), (3, 20, -5), (3, 20, 1 - off), (3, -20, 1 - off)]
        with Renderer([plane_obj(tmp_path / f"p{axis}{k}.obj", corners)], intr) as r:
            hit = r.render(pose).instance >= 0
        line = hit[h // 2] if axis == "u" else hit[:, w // 2]
        first = int(np.argmax(line))
        assert first == (int(centre) if frac < 0 else int(centre) + 1)


def test_depth_backprojects_onto_the_geometry(tmp_path):
    intr = Intrinsics.from_hfov(160, 120, 90.0)
    body = plane_obj(
        tmp_path / "wall.obj", [(2.5, -9, -5), (2.5, 9, -5), (2.5, 9, 6), (2.5, -9, 6)]
    )
    pose = camera_pose(0.0, 0.0, 0.3, 0.9)  # yawed: the wall is oblique
    with Renderer([body], intr) as r:
        frame = r.render(pose)
    assert frame.depth.dtype == np.float32 and frame.depth.shape == (120, 160)
    assert (frame.depth > 0).all()
    world = transform(pose, backproject(frame.depth, intr))
    assert np.abs(world[..., 0] - 2.5).max() < 2e-3
    # and projecting world points back gives the pixel grid
    cam = transform(np.linalg.inv(pose), world)
    u, v = project(cam, intr)
    assert np.abs(u - np.arange(160)[None]).max() < 1e-3
    assert np.abs(v - np.arange(120)[:, None]).max() < 1e-3


def test_instances_and_background(tmp_path):
    intr = Intrinsics.from_hfov(160, 120, 90.0)
    left = plane_obj(tmp_path / "l.obj", [(3, 0, -5), (3, 9, -5), (3, 9, 6), (3, 0, 6)])
    right = plane_obj(tmp_path / "r.obj", [(3, -9, -5), (3, 0, -5), (3, 0, 6), (3, -9, 6)])
    bodies = [RenderBody(left.mesh_path, 4), RenderBody(right.mesh_path, 9)]
    with Renderer(bodies, intr) as r:
        frame = r.render(camera_pose(0.0, 0.0, 0.0, 1.0))
        again = r.render(camera_pose(0.0, 0.0, 0.0, 1.0))
        sky = r.render(camera_pose(0.0, 0.0, np.pi, 1.0))  # looking away from both
    assert set(np.unique(frame.instance)) == {4, 9}
    assert (frame.instance[:, :70] == 4).all() and (frame.instance[:, 90:] == 9).all()
    assert (sky.instance == -1).all() and (sky.depth == 0).all()
    for a, b in ((frame.rgb, again.rgb), (frame.depth, again.depth)):
        assert np.array_equal(a, b)


def test_renderer_rejects_bad_clip_planes(tmp_path):
    with pytest.raises(ValueError, match="near"):
        Renderer([], Intrinsics.from_hfov(16, 12, 90.0), near=1.0, far=0.5)

"""Rendered views of a scene for a quick look: cameras in room corners facing the room."""

from __future__ import annotations

import math

import cv2
import numpy as np

from pixelloop_bench.scenes.scene import Scene
from pixelloop_bench.sim.camera import Intrinsics, camera_pose
from pixelloop_bench.sim.renderer import Renderer


def corner_poses(scene: Scene, count: int, height: float = 0.9) -> list[np.ndarray]:
    """Camera poses in the largest rooms, near a corner, looking at the room centre."""
    plan = scene.floorplan
    oracle = scene.oracle
    poses = []
    if plan is None:  # an imported mesh: spread samples over the grid
        rng = np.random.default_rng(0)
        for _ in range(count):
            p = oracle.sample_navigable(rng)
            poses.append(camera_pose(p[0], p[1], rng.uniform(-math.pi, math.pi), p[2] + height))
        return poses
    rooms = sorted(
        plan["rooms"], key=lambda r: -(r["rect"][2] - r["rect"][0]) * (r["rect"][3] - r["rect"][1])
    )
    for k, room in enumerate(rooms[:count]):
        x0, y0, x1, y1 = room["interior"]
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        corner = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)][k % 4]
        want = (corner[0] + 0.2 * (cx - corner[0]), corner[1] + 0.2 * (cy - corner[1]))
        p = oracle.snap_point(want, max_dist=3.0)
        if p is None:
            continue
        yaw = math.atan2(cy - p[1], cx - p[0])
        poses.append(camera_pose(p[0], p[1], yaw, scene.navgrid.ground_z + height))
    return poses


def contact_sheet(images: list[np.ndarray], columns: int = 3) -> np.ndarray:
    """Images (equal size, RGB) tiled into one, row by row."""
    h, w = images[0].shape[:2]
    rows = math.ceil(len(images) / columns)
    sheet = np.zeros((rows * h, columns * w, 3), np.uint8)
    for i, img in enumerate(images):
        r, c = divmod(i, columns)
        sheet[r * h : (r + 1) * h, c * w : (c + 1) * w] = img
    return sheet


def scene_views(scene: Scene, count: int = 6, width: int = 320, height: int = 240) -> np.ndarray:
    """A contact sheet of `count` views of the scene (RGB)."""
    intr = Intrinsics.from_hfov(width, height, 90.0)
    with Renderer(scene.render_bodies(), intr) as renderer:
        images = [renderer.render(p).rgb for p in corner_poses(scene, count)]
    return contact_sheet(images)


def depth_to_color(depth: np.ndarray, max_depth: float = 8.0) -> np.ndarray:
    """A depth image as an RGB picture (turbo colours, black where invalid)."""
    d = np.clip(np.nan_to_num(depth, nan=0.0) / max_depth, 0, 1)
    img = cv2.applyColorMap((d * 255).astype(np.uint8), cv2.COLORMAP_TURBO)[:, :, ::-1]
    img[~(depth > 0)] = 0
    return img

"""Record a mapping run: render every frame of a route and store it compactly in the cache.

Layout of a run folder: rgb/NNNNN.png (8-bit), depth/NNNNN.png (16-bit millimetres, 0 = no
return), instance/NNNNN.png (16-bit, instance id + 1, 0 = nothing hit), run.json (poses,
intrinsics, sensor settings, route and its statistics). Folders are written to a temporary
name and renamed, so a run in the cache is always complete.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import asdict
from pathlib import Path

import cv2
import numpy as np

from pixelloop_bench.cache_integrity import intact_folder, seal_folder
from pixelloop_bench.config import to_plain
from pixelloop_bench.mapping.route import Route, RouteConfig, plan_route
from pixelloop_bench.scenes.scene import Scene
from pixelloop_bench.sim.camera import SensorSettings, camera_pose
from pixelloop_bench.sim.renderer import Renderer

ROUTE_VERSION = "3"
RUN_FILE = "run.json"
DEPTH_SCALE = 1000.0  # depth PNG units per metre


def run_key(scene: Scene, config: RouteConfig, sensor: SensorSettings) -> str:
    """Cache key of a mapping run: scene content, route settings, sensor settings."""
    payload = json.dumps({"route": to_plain(config), "version": ROUTE_VERSION}, sort_keys=True)
    route_hash = hashlib.sha256(payload.encode()).hexdigest()[:10]
    return f"{scene.key}-r{route_hash}-{sensor.tag}"


def record_run(scene: Scene, route: Route, sensor: SensorSettings, out: Path) -> None:
    """Render and write every frame of `route` into the folder `out`."""
    for sub in ("rgb", "depth", "instance"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    intr = sensor.intrinsics
    z = scene.navgrid.ground_z + sensor.camera_height
    poses = [camera_pose(x, y, yaw, z) for x, y, yaw in route.frame_states]
    with Renderer(scene.render_bodies(), intr) as renderer:
        for i, pose in enumerate(poses):
            frame = renderer.render(pose)
            name = f"{i:05d}.png"
            _write(out / "rgb" / name, frame.rgb[:, :, ::-1])
            depth_mm = np.round(frame.depth * DEPTH_SCALE).clip(0, 65535).astype(np.uint16)
            _write(out / "depth" / name, depth_mm)
            _write(out / "instance" / name, (frame.instance + 1).astype(np.uint16))
    meta = {
        "scene": scene.name,
        "scene_key": scene.key,
        "sensor": asdict(sensor),
        "intrinsics": intr.to_dict(),
        "depth_scale": DEPTH_SCALE,
        "route_config": to_plain(route.config),
        "route_version": ROUTE_VERSION,
        "stats": route.stats,
        "frames": [
            {
                "step": int(step),
                "state": [round(float(v), 6) for v in state],
                "subtrajectory": int(route.subtrajectory[step]),
                "arclength": round(float(s), 4),
                "pose": np.round(pose, 6).reshape(-1).tolist(),
            }
            for step, state, s, pose in zip(
                route.frames, route.frame_states, route.frame_arclength(), poses, strict=True
            )
        ],
        "steps": np.round(route.steps, 6).tolist(),
        "step_subtrajectory": route.subtrajectory.tolist(),
    }
    (out / RUN_FILE).write_text(json.dumps(meta, sort_keys=True) + "\n")


def _write(path: Path, image: np.ndarray) -> None:
    if not cv2.imwrite(str(path), image):
        raise OSError(f"could not write {path}")


def ensure_run(scene: Scene, config: RouteConfig, sensor: SensorSettings, cache: Path) -> Path:
    """The run's cache folder, planning and recording it first if it is missing."""
    target = cache / "runs" / run_key(scene, config, sensor)
    if intact_folder(target, RUN_FILE):
        return target
    route = plan_route(scene, config)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}-", dir=target.parent))
    try:
        record_run(scene, route, sensor, tmp)
        seal_folder(tmp)
        try:
            os.replace(tmp, target)
        except OSError:  # built concurrently by another process
            if not (target / RUN_FILE).exists():
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return target

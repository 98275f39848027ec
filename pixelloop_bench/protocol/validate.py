"""Check a protocol file against the scenes: every error names the episode and the field."""

from __future__ import annotations

import math

import numpy as np

from pixelloop_bench.config import ConfigError
from pixelloop_bench.mapping.maprun import MapRun
from pixelloop_bench.mapping.recorder import RUN_FILE
from pixelloop_bench.paths import cache_root
from pixelloop_bench.protocol.generate import GOAL_SNAP
from pixelloop_bench.protocol.schema import Protocol
from pixelloop_bench.scenes.scene import Scene, load_scene

D0_TOLERANCE = 0.05  # metres between a stored d0 and the recomputed geodesic
# metres between the goal position and the floor point its pixel sees: the generator snaps
# that point to the grid (at most GOAL_SNAP), so a consistent episode lies within it
GOAL_PIXEL_TOLERANCE = GOAL_SNAP + 0.05


def validate_protocol(protocol: Protocol, cache_dir=None) -> tuple[list[str], list[str]]:
    """(errors, notes): errors make the file invalid; notes say what could not be checked."""
    errors: list[str] = []
    notes: list[str] = []
    d_lo, d_hi = protocol.generator.get("config", {}).get("d0_range", (3.0, 20.0))
    scenes: dict[str, Scene | None] = {}
    for k, ep in enumerate(protocol.episodes):
        where = f"episodes[{k}] ({ep.id})"
        if ep.scene not in scenes:
            try:
                scenes[ep.scene] = load_scene(protocol.scene_source(ep.scene), cache_dir)
            except ConfigError as exc:
                scenes[ep.scene] = None
                errors.append(f"{where}: field 'scene': {exc}")
        scene = scenes[ep.scene]
        if scene is None:
            continue
        if scene.key != ep.scene_key:
            errors.append(
                f"{where}: field 'scene_key': {ep.scene_key} is not the scene built "
                f"from its spec now ({scene.key}); regenerate the protocol"
            )
        errors += _check_geometry(where, ep, scene, d_lo, d_hi)
        run_dir = cache_root(cache_dir) / "runs" / ep.map_run
        if (run_dir / RUN_FILE).exists():
            errors += _check_frames(where, ep, MapRun(run_dir))
        elif not any(ep.map_run in n for n in notes):
            notes.append(
                f"map run {ep.map_run} is not in the cache: start/goal frame checks "
                "skipped for its episodes (run `pixelloop-bench map-run` first)"
            )
    return errors, notes


def _check_geometry(where: str, ep, scene: Scene, d_lo: float, d_hi: float) -> list[str]:
    oracle = scene.oracle
    x, y, _ = ep.start_pose
    out = []
    if not oracle.is_navigable((x, y)):
        out.append(f"{where}: field 'start_pose': ({x:.3f}, {y:.3f}) is not navigable")
        return out
    goal = np.asarray(ep.goal_position)
    if oracle.snap_point(goal[:2], max_dist=GOAL_SNAP) is None:
        out.append(
            f"{where}: field 'goal_position': {goal[:2].round(3).tolist()} is more than "
            f"{GOAL_SNAP} m from the navigable grid"
        )
        return out
    if oracle.island(goal) != oracle.island((x, y)):
        out.append(
            f"{where}: field 'goal_position': on island {oracle.island(goal)}, the start "
            f"on island {oracle.island((x, y))} (unreachable)"
        )
        return out
    d0 = oracle.geodesic_distance((x, y), goal)
    if not (d_lo <= ep.d0 <= d_hi):
        out.append(f"{where}: field 'd0': {ep.d0} m is outside the protocol range [{d_lo}, {d_hi}]")
    if not math.isfinite(d0) or abs(d0 - ep.d0) > D0_TOLERANCE:
        out.append(f"{where}: field 'd0': stored {ep.d0} m, the geodesic is {d0:.4f} m")
    return out


def _check_frames(where: str, ep, run: MapRun) -> list[str]:
    out = []
    for name, idx in (("start_frame", ep.start_frame), ("goal_frame", ep.goal_frame)):
        if not 0 <= idx < len(run):
            out.append(f"{where}: field '{name}': {idx} is outside the run's {len(run)} frames")
    if out:
        return out
    if np.abs(np.asarray(ep.start_pose) - run.states[ep.start_frame]).max() > 1e-4:
        out.append(f"{where}: field 'start_pose': not the pose of start_frame {ep.start_frame}")
    u, v = ep.goal_pixel
    if not (0 <= u < run.sensor.width and 0 <= v < run.sensor.height):
        out.append(f"{where}: field 'goal_pixel': ({u}, {v}) is outside the image")
        return out
    seen = _seen_point(run, ep.goal_frame, u, v)
    off = math.inf if seen is None else float(np.linalg.norm(seen[:2] - ep.goal_position[:2]))
    if off > GOAL_PIXEL_TOLERANCE:
        what = "sees no depth" if seen is None else f"sees a point {off:.2f} m from"
        out.append(
            f"{where}: field 'goal_pixel': ({u}, {v}) of goal_frame {ep.goal_frame} {what} "
            f"the goal_position (tolerance {GOAL_PIXEL_TOLERANCE} m)"
        )
    return out


def _seen_point(run: MapRun, frame: int, u: int, v: int) -> np.ndarray | None:
    """The world point a map frame's pixel sees (its rendered depth), None without depth."""
    depth = run.depth(frame)
    z = float(depth[v, u])
    if not math.isfinite(z) or z <= 0:
        return None
    intr = run.intrinsics
    cam = np.array([(u - intr.cx) * z / intr.fx, (v - intr.cy) * z / intr.fy, z, 1.0])
    return (run.poses[frame] @ cam)[:3]

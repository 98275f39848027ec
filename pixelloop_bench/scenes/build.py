"""Build a scene from its spec into the cache: bodies (OBJ + MTL + PNG), a manifest, the
navigation grid. Builds are deterministic and keyed by a hash of the spec and GENERATOR_VERSION;
they are written to a temporary folder and renamed into place, so a cache entry is complete
or absent."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import trimesh

from pixelloop_bench.cache_integrity import intact_folder, seal_folder
from pixelloop_bench.config import to_plain
from pixelloop_bench.scenes.building import Body, furniture_body, room_bodies, room_styles
from pixelloop_bench.scenes.furnishing import furnish
from pixelloop_bench.scenes.geometry import write_obj
from pixelloop_bench.scenes.layout import FloorPlan, generate_floorplan
from pixelloop_bench.scenes.spec import SceneSpec
from pixelloop_bench.sim.navgrid import NavGridConfig
from pixelloop_bench.sim.navgrid_build import build_navgrid

GENERATOR_VERSION = "1"
MANIFEST = "scene.json"
NAVGRID = "navgrid.npz"


def scene_dir(spec: SceneSpec, cache: Path) -> Path:
    return cache / "scenes" / f"{spec.name}-{spec.content_hash(GENERATOR_VERSION)}"


def ensure_built(spec: SceneSpec, cache: Path) -> Path:
    """The scene's cache folder, building it first if it is missing."""
    target = scene_dir(spec, cache)
    if intact_folder(target, MANIFEST):
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}-", dir=target.parent))
    try:
        write_scene(spec, tmp)
        seal_folder(tmp)
        try:
            os.replace(tmp, target)
        except OSError:  # another process built it first
            if not (target / MANIFEST).exists():
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return target


def write_scene(spec: SceneSpec, out: Path) -> None:
    """Generate (or import) the scene and write every file of it into `out`."""
    if spec.kind == "procedural":
        bodies, plan = generate_bodies(spec)
        extra = {"floorplan": floorplan_json(plan)}
    else:
        from pixelloop_bench.scenes.importer import import_bodies

        bodies = import_bodies(spec.mesh)
        extra = {}
    (out / "bodies").mkdir(parents=True, exist_ok=True)
    entries = []
    for instance_id, body in enumerate(bodies):
        write_obj(body.mesh, out / "bodies" / f"{body.name}.obj", body.name)
        entries.append(
            {
                "instance_id": instance_id,
                "name": body.name,
                "category": body.category,
                "room": body.room,
                "model_id": body.model_id,
                "position": list(body.position),
                "quarter_turns": body.quarter_turns,
                "footprint": list(body.footprint) if body.footprint else None,
                "mesh": f"bodies/{body.name}.obj",
            }
        )
    mesh = combined_mesh(bodies)
    nav = spec.nav
    config = NavGridConfig(
        cell_size=nav.cell_size,
        agent_radius=nav.agent_radius,
        agent_height=nav.agent_height,
        ground_height=spec.mesh.ground_height if spec.mesh is not None else 0.0,
    )
    try:
        grid = build_navgrid(mesh, config)
    except ValueError as exc:
        raise ValueError(f"scene {spec.name!r}: {exc}") from exc
    grid.save(out / NAVGRID)
    lo, hi = mesh.bounds
    manifest = {
        "name": spec.name,
        "split": spec.split,
        "generator_version": GENERATOR_VERSION,
        "spec_hash": spec.content_hash(GENERATOR_VERSION),
        "spec": to_plain(spec),
        "bounds": [lo.round(4).tolist(), hi.round(4).tolist()],
        "navigable_area_m2": round(grid.area(), 3),
        "bodies": entries,
        **extra,
    }
    (out / MANIFEST).write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")


def generate_bodies(spec: SceneSpec) -> tuple[list[Body], FloorPlan]:
    """All bodies of a procedural scene, deterministically from its seed."""
    rng = np.random.default_rng(spec.seed)
    plan = generate_floorplan(spec.layout, rng)
    styles = room_styles(plan, spec.appearance.shared_style_prob, rng)
    fs = spec.furniture
    pieces = furnish(plan, fs.shapes, fs.per_room, fs.min_total, fs.repeat_prob, rng)
    texel = spec.appearance.texel_size
    bodies: list[Body] = []
    for room in plan.rooms:
        bodies += room_bodies(plan, room.index, styles[room.index], texel, spec.appearance.decals)
    for k, piece in enumerate(pieces):
        bodies.append(furniture_body(piece, k, texel, spec.seed))
    return bodies, plan


def combined_mesh(bodies: list[Body]) -> trimesh.Trimesh:
    verts, faces, n = [], [], 0
    for body in bodies:
        verts.append(body.mesh.vertices)
        faces.append(body.mesh.faces + n)
        n += len(body.mesh.vertices)
    return trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=False)


def floorplan_json(plan: FloorPlan) -> dict:
    return {
        "footprint": list(plan.footprint),
        "wall_height": plan.wall_height,
        "wall_thickness": plan.wall_thickness,
        "rooms": [
            {
                "index": r.index,
                "name": r.name,
                "kind": r.kind,
                "rect": list(r.rect),
                "interior": list(plan.interior(r.index)),
            }
            for r in plan.rooms
        ],
        "doors": [
            {
                "rooms": list(d.rooms),
                "orientation": d.wall.orientation,
                "line": d.wall.line,
                "span": list(d.span),
                "height": d.height,
            }
            for d in plan.doors
        ],
        "cycle_rank": plan.cycle_rank(),
    }

"""Turn a floor plan and its furniture into textured bodies: per room a floor, its walls and a
ceiling, and one body per furniture piece."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pixelloop_bench.scenes.furniture import SHAPE_MATERIALS, BoxPart, Placement
from pixelloop_bench.scenes.geometry import Material, MeshBuilder, TexturedMesh, box, cylinder
from pixelloop_bench.scenes.layout import Door, FloorPlan
from pixelloop_bench.scenes.textures import random_palette

FLOOR_MATERIALS = ("wood_planks", "tiles", "carpet", "concrete")
CORRIDOR_FLOORS = ("tiles", "concrete")
WALL_MATERIALS = ("plaster", "wallpaper", "brick", "panels")

EX, EY, EZ = np.eye(3)


@dataclass(frozen=True)
class Body:
    name: str
    category: str  # floor, wall, ceiling, or a furniture shape
    room: int  # index into the floor plan's rooms
    mesh: TexturedMesh
    model_id: int = -1  # furniture model (equal ids share geometry and texture)
    position: tuple[float, float] = (0.0, 0.0)
    quarter_turns: int = 0
    footprint: tuple[float, float, float, float] | None = None  # furniture: x0, y0, x1, y1


@dataclass(frozen=True)
class RoomStyle:
    floor: Material
    walls: Material
    ceiling: Material


def room_styles(plan: FloorPlan, shared_prob: float, rng: np.random.Generator) -> list[RoomStyle]:
    """Materials per room; some rooms reuse an earlier room's materials (aliasing, as in real
    buildings), with their own seed so that surfaces still never repeat pixel for pixel."""
    styles: list[RoomStyle] = []
    for room in plan.rooms:
        seeds = [int(s) for s in rng.integers(0, 2**31 - 1, size=3)]
        same_kind = [s for i, s in enumerate(styles) if plan.rooms[i].kind == room.kind]
        if same_kind and rng.random() < shared_prob:
            src = same_kind[int(rng.integers(len(same_kind)))]
            styles.append(
                RoomStyle(
                    Material(src.floor.name, src.floor.palette, seeds[0]),
                    Material(src.walls.name, src.walls.palette, seeds[1], decals=src.walls.decals),
                    Material("ceiling", src.ceiling.palette, seeds[2]),
                )
            )
            continue
        floors = CORRIDOR_FLOORS if room.kind == "corridor" else FLOOR_MATERIALS
        fm = floors[int(rng.integers(len(floors)))]
        wm = WALL_MATERIALS[int(rng.integers(len(WALL_MATERIALS)))]
        styles.append(
            RoomStyle(
                Material(fm, random_palette(rng, fm), seeds[0]),
                Material(wm, random_palette(rng, wm), seeds[1], decals=True),
                Material("ceiling", random_palette(rng, "ceiling"), seeds[2]),
            )
        )
    return styles


def room_bodies(
    plan: FloorPlan, index: int, style: RoomStyle, texel: float, decals: bool
) -> list[Body]:
    """Floor, walls (with door cut-outs, jambs and lintels) and ceiling of one room."""
    x0, y0, x1, y1 = plan.interior(index)
    height = plan.wall_height
    walls_material = (
        style.walls
        if decals
        else Material(style.walls.name, style.walls.palette, style.walls.seed, decals=False)
    )
    floor, walls, ceiling = MeshBuilder(texel), MeshBuilder(texel), MeshBuilder(texel)
    floor.add_quad((x0, y0, 0.0), EX, EY, (x1 - x0, y1 - y0), style.floor)
    ceiling.add_quad((x0, y1, height), EX, -EY, (x1 - x0, y1 - y0), style.ceiling)
    sides = {
        # side: (interval along the wall, origin(a, b, z), u axis): faces point into the room
        "south": ((x0, x1), lambda a, b, z: (b, y0, z), -EX),
        "north": ((x0, x1), lambda a, b, z: (a, y1, z), EX),
        "west": ((y0, y1), lambda a, b, z: (x0, a, z), EY),
        "east": ((y0, y1), lambda a, b, z: (x1, b, z), -EY),
    }
    doors = plan.doors_of(index)
    for side, (interval, origin, u) in sides.items():
        openings = sorted(d.span for s, d in doors if s == side)
        heights = {d.span: d.height for s, d in doors if s == side}
        for a, b in _solid_parts(interval, openings):
            walls.add_quad(origin(a, b, 0.0), u, EZ, (b - a, height), walls_material)
        for span in openings:
            a, b = max(span[0], interval[0]), min(span[1], interval[1])
            if heights[span] < height - 1e-6 and b > a:
                z = heights[span]
                walls.add_quad(origin(a, b, z), u, EZ, (b - a, height - z), walls_material)
    for _, door in doors:
        if min(door.rooms) == index:  # the lower room owns the door's reveal
            _door_reveal(
                door, plan.wall_thickness, height, style, floor, walls, ceiling, walls_material
            )
    name = plan.rooms[index].name
    return [
        Body(f"{name}_floor", "floor", index, floor.build()),
        Body(f"{name}_walls", "wall", index, walls.build()),
        Body(f"{name}_ceiling", "ceiling", index, ceiling.build()),
    ]


def _solid_parts(interval: tuple[float, float], openings: list[tuple[float, float]]):
    """The pieces of a wall interval that are not door openings."""
    parts, start = [], interval[0]
    for a, b in openings:
        if a - start > 1e-6:
            parts.append((start, min(a, interval[1])))
        start = max(start, b)
    if interval[1] - start > 1e-6:
        parts.append((start, interval[1]))
    return parts


def _door_reveal(
    door: Door,
    t: float,
    height: float,
    style: RoomStyle,
    floor: MeshBuilder,
    walls: MeshBuilder,
    ceiling: MeshBuilder,
    walls_material: Material,
) -> None:
    """Threshold floor, side jambs and lintel underside across the wall's thickness."""
    a, b = door.span
    c, h = door.wall.line, door.height
    if door.wall.orientation == "x":  # opening along x, wall thickness along y
        floor.add_quad((a, c - t / 2, 0.0), EX, EY, (b - a, t), style.floor)
        walls.add_quad((a, c - t / 2, 0.0), EY, EZ, (t, h), walls_material)
        walls.add_quad((b, c + t / 2, 0.0), -EY, EZ, (t, h), walls_material)
        top = ((a, c + t / 2, h), EX, -EY, (b - a, t))
    else:  # opening along y, wall thickness along x
        floor.add_quad((c - t / 2, a, 0.0), EX, EY, (t, b - a), style.floor)
        walls.add_quad((c + t / 2, a, 0.0), -EX, EZ, (t, h), walls_material)
        walls.add_quad((c - t / 2, b, 0.0), EX, EZ, (t, h), walls_material)
        top = ((c - t / 2, b, h), EX, -EY, (t, b - a))
    if h < height - 1e-6:
        walls.add_quad(*top, walls_material)
    else:
        ceiling.add_quad(*top, style.ceiling)


def furniture_materials(model_id: int, shape: str, scene_seed: int) -> dict[str, Material]:
    """Materials of a model, from its id alone, so repeated models look exactly alike."""
    rng = np.random.default_rng([scene_seed, 7919, model_id])
    out = {}
    for role, name in zip(("main", "second", "accent"), SHAPE_MATERIALS[shape], strict=True):
        out[role] = Material(name, random_palette(rng, name), int(rng.integers(0, 2**31 - 1)))
    return out


def furniture_body(piece: Placement, index: int, texel: float, scene_seed: int) -> Body:
    model = piece.model
    materials = furniture_materials(model.model_id, model.shape, scene_seed)
    builder = MeshBuilder(texel)
    for part in piece.world_parts():
        material = materials[part.role]
        if isinstance(part, BoxPart):
            skip = ("-z",) if part.lo[2] <= 1e-6 else ()
            box(builder, part.lo, part.hi, material, skip=skip)
        else:
            segments = 20 if part.radius >= 0.2 else 12
            cylinder(
                builder,
                part.center,
                part.z0,
                part.z1,
                part.radius,
                material,
                segments=segments,
                bottom=part.z0 > 1e-6,
            )
    return Body(
        f"{model.shape}_{index}",
        model.shape,
        piece.room,
        builder.build(),
        model.model_id,
        piece.position,
        piece.quarter_turns,
        tuple(round(v, 4) for v in piece.rect),
    )

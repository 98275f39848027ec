"""Procedural floor plans: a footprint split into corridors and rooms, joined by doors.

Rooms are axis-aligned rectangles whose edges are wall centre lines. Neighbouring rooms
share walls, but only some shared walls get a door, so places that are close in space
can be far apart along any route. Extra doors are added until the room graph has the
requested number of independent cycles.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree, shortest_path

from pixelloop_bench.scenes.spec import LayoutSpec

Rect = tuple[float, float, float, float]  # x0, y0, x1, y1
Side = Literal["south", "north", "west", "east"]
_EPS = 1e-6
_DOOR_MARGIN = 0.2  # from a wall's end to a door jamb, beyond half the wall thickness


@dataclass(frozen=True)
class Room:
    index: int
    name: str
    kind: Literal["room", "corridor"]
    rect: Rect

    @property
    def area(self) -> float:
        x0, y0, x1, y1 = self.rect
        return (x1 - x0) * (y1 - y0)

    @property
    def center(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.rect
        return ((x0 + x1) / 2, (y0 + y1) / 2)


@dataclass(frozen=True)
class Wall:
    """A wall segment shared by two rooms: along x at y=line ('x') or along y at x=line ('y')."""

    rooms: tuple[int, int]
    orientation: Literal["x", "y"]
    line: float
    span: tuple[float, float]


@dataclass(frozen=True)
class Door:
    """An opening in a shared wall; an opening as high as the wall is an open passage."""

    wall: Wall
    span: tuple[float, float]
    height: float

    @property
    def rooms(self) -> tuple[int, int]:
        return self.wall.rooms

    @property
    def center(self) -> tuple[float, float]:
        mid = (self.span[0] + self.span[1]) / 2
        if self.wall.orientation == "x":
            return (mid, self.wall.line)
        return (self.wall.line, mid)

    @property
    def width(self) -> float:
        return self.span[1] - self.span[0]


@dataclass(frozen=True)
class FloorPlan:
    footprint: tuple[float, float]
    rooms: tuple[Room, ...]
    doors: tuple[Door, ...]
    wall_height: float
    wall_thickness: float

    def interior(self, index: int) -> Rect:
        """A room's floor rectangle: its rect shrunk by half a wall on every side."""
        x0, y0, x1, y1 = self.rooms[index].rect
        h = self.wall_thickness / 2
        return (x0 + h, y0 + h, x1 - h, y1 - h)

    def doors_of(self, index: int) -> list[tuple[Side, Door]]:
        """Doors of a room with the side of the room they are on."""
        out = []
        for door in self.doors:
            if index in door.rooms:
                out.append((side_of(self.rooms[index].rect, door.wall), door))
        return out

    def cycle_rank(self) -> int:
        """Independent cycles of the room graph (edges - nodes + components)."""
        n = len(self.rooms)
        edges = {tuple(sorted(d.rooms)) for d in self.doors}
        ncomp, _ = connected_components(_adjacency(n, list(edges)), directed=False)
        return len(edges) - n + ncomp

    def is_connected(self) -> bool:
        edges = [d.rooms for d in self.doors]
        return connected_components(_adjacency(len(self.rooms), edges), directed=False)[0] == 1


def side_of(rect: Rect, wall: Wall) -> Side:
    x0, y0, x1, y1 = rect
    if wall.orientation == "x":
        return "south" if abs(wall.line - y0) < _EPS else "north"
    return "west" if abs(wall.line - x0) < _EPS else "east"


def shared_wall(a: Room, b: Room) -> Wall | None:
    """The wall two rooms share, if their rectangles touch along a segment."""
    ax0, ay0, ax1, ay1 = a.rect
    bx0, by0, bx1, by1 = b.rect
    for line_a, line_b, lo, hi, orient in (
        (ax1, bx0, max(ay0, by0), min(ay1, by1), "y"),
        (bx1, ax0, max(ay0, by0), min(ay1, by1), "y"),
        (ay1, by0, max(ax0, bx0), min(ax1, bx1), "x"),
        (by1, ay0, max(ax0, bx0), min(ax1, bx1), "x"),
    ):
        if abs(line_a - line_b) < _EPS and hi - lo > _EPS:
            return Wall((a.index, b.index), orient, line_a, (lo, hi))
    return None


def generate_floorplan(spec: LayoutSpec, rng: np.random.Generator) -> FloorPlan:
    """A floor plan following `spec`; raises ValueError if the spec cannot give its cycles."""
    width, depth = spec.footprint
    corridors, regions = _corridors(spec, width, depth, rng)
    room_rects = []
    for region in regions:
        room_rects += _split(region, spec.min_room, spec.max_room, rng)
    rooms = [Room(i, f"corridor_{i}", "corridor", r) for i, r in enumerate(corridors)]
    rooms += [Room(len(corridors) + i, f"room_{i}", "room", r) for i, r in enumerate(room_rects)]
    doors = _doors(rooms, spec, rng)
    plan = FloorPlan(
        (width, depth), tuple(rooms), tuple(doors), spec.wall_height, spec.wall_thickness
    )
    if not plan.is_connected():
        raise ValueError(
            "field 'layout.footprint': the floor plan is not connected (the footprint is too "
            "small for door_width)"
        )
    return plan


def _corridors(
    spec: LayoutSpec, width: float, depth: float, rng: np.random.Generator
) -> tuple[list[Rect], list[Rect]]:
    """Corridor rectangles and the regions left for rooms."""
    cw = spec.corridor_width
    if spec.corridor == "none":
        return [], [(0.0, 0.0, width, depth)]
    if spec.corridor == "straight":
        if width >= depth:
            y = _snap(rng.uniform(0.35, 0.65) * depth - cw / 2)
            return [(0.0, y, width, y + cw)], [(0.0, 0.0, width, y), (0.0, y + cw, width, depth)]
        x = _snap(rng.uniform(0.35, 0.65) * width - cw / 2)
        return [(x, 0.0, x + cw, depth)], [(0.0, 0.0, x, depth), (x + cw, 0.0, width, depth)]
    # "L": a corridor along x from the west wall, turning north to the north wall.
    y = _snap(rng.uniform(0.3, 0.45) * depth - cw / 2)
    x = _snap(rng.uniform(0.45, 0.65) * width - cw / 2)
    corridors = [(0.0, y, x + cw, y + cw), (x, y + cw, x + cw, depth)]
    regions = [(0.0, 0.0, width, y), (0.0, y + cw, x, depth), (x + cw, y, width, depth)]
    return corridors, regions


def _split(rect: Rect, min_room: float, max_room: float, rng: np.random.Generator) -> list[Rect]:
    """Binary space partition into rooms with sides between min_room and (mostly) max_room."""
    x0, y0, x1, y1 = rect
    w, h = x1 - x0, y1 - y0
    along_x = w >= h
    length = w if along_x else h
    if length < 2 * min_room:
        return [rect]
    if length <= max_room and rng.random() < 0.4:
        return [rect]
    cut = _snap(rng.uniform(min_room, length - min_room))
    if along_x:
        parts = [(x0, y0, x0 + cut, y1), (x0 + cut, y0, x1, y1)]
    else:
        parts = [(x0, y0, x1, y0 + cut), (x0, y0 + cut, x1, y1)]
    return [r for part in parts for r in _split(part, min_room, max_room, rng)]


def _doors(rooms: list[Room], spec: LayoutSpec, rng: np.random.Generator) -> list[Door]:
    """A random spanning tree of doors (favouring corridors), then extra doors for cycles."""
    need = spec.door_width[1] + 2 * (spec.wall_thickness / 2 + _DOOR_MARGIN)
    walls: dict[tuple[int, int], Wall] = {}
    for i, a in enumerate(rooms):
        for b in rooms[i + 1 :]:
            wall = shared_wall(a, b)
            both_corridors = a.kind == b.kind == "corridor"
            if wall is not None and (both_corridors or wall.span[1] - wall.span[0] >= need):
                walls[(a.index, b.index)] = wall
    n = len(rooms)
    weights = np.zeros((n, n))
    for i, j in walls:
        kinds = {rooms[i].kind, rooms[j].kind}
        weights[i, j] = rng.uniform(0.01, 1.0) if "corridor" in kinds else rng.uniform(0.8, 2.0)
        if kinds == {"corridor"}:
            weights[i, j] = 1e-3
    tree = minimum_spanning_tree(csr_matrix(weights)).tocoo()
    chosen = {tuple(sorted((int(i), int(j)))) for i, j in zip(tree.row, tree.col, strict=True)}
    rank = len(chosen) - n + 1
    while rank < spec.min_cycles:
        hops = shortest_path(_adjacency(n, list(chosen)), unweighted=True, directed=False)
        options = [e for e in walls if e not in chosen]
        if not options:
            raise ValueError(
                f"field 'layout.min_cycles': the layout gives at most {rank} independent "
                f"cycles, the spec asks for {spec.min_cycles}; enlarge the footprint or lower "
                "min_room"
            )
        # prefer doors that close long loops: the detours that loop closures shortcut
        score = [hops[i, j] + rng.uniform(0.0, 1.0) for i, j in options]
        chosen.add(options[int(np.argmax(score))])
        rank += 1
    return [_place_door(walls[e], rooms, spec, rng) for e in sorted(chosen)]


def _place_door(wall: Wall, rooms: list[Room], spec: LayoutSpec, rng: np.random.Generator) -> Door:
    lo, hi = wall.span
    if all(rooms[i].kind == "corridor" for i in wall.rooms):
        # corridor bend: an open passage between the two corridors' inner wall faces
        half = spec.wall_thickness / 2
        return Door(wall, (lo + half, hi - half), spec.wall_height)
    margin = spec.wall_thickness / 2 + _DOOR_MARGIN
    width = min(rng.uniform(*spec.door_width), hi - lo - 2 * margin)
    start = rng.uniform(lo + margin, hi - margin - width)
    return Door(wall, (round(start, 3), round(start + width, 3)), spec.door_height)


def _adjacency(n: int, edges: list[tuple[int, int]]) -> csr_matrix:
    rows = [i for i, _ in edges]
    cols = [j for _, j in edges]
    return csr_matrix((np.ones(len(edges)), (rows, cols)), shape=(n, n))


def _snap(value: float, step: float = 0.05) -> float:
    """Room boundaries on a 5 cm raster, so that walls meet exactly."""
    return round(round(value / step) * step, 3)

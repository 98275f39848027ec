"""Placing furniture in rooms: pieces along walls and chairs around tables, keeping every
door reachable and most of each room's floor free for the agent."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from pixelloop_bench.scenes.furniture import WALL_SHAPES, FurnitureModel, Placement, make_model
from pixelloop_bench.scenes.layout import FloorPlan, Rect

_RASTER = 0.1  # metres, for the free-space check
_DOOR_CLEAR = 1.0  # depth kept free in front of a door
_FREE_SHARE = 0.55  # share of a room's floor that must stay free
_CLEARANCE = 0.3  # free space kept around pieces for the agent (radius 0.1 m plus margin)


@dataclass
class RoomFurnisher:
    """Places pieces in one room while keeping its doors connected and most floor free."""

    plan: FloorPlan
    room: int
    placed: list[Placement]

    def __post_init__(self) -> None:
        self.interior = self.plan.interior(self.room)
        x0, y0, x1, y1 = self.interior
        self._shape = (int(round((y1 - y0) / _RASTER)), int(round((x1 - x0) / _RASTER)))
        self._door_zones = self._doors()

    def _doors(self) -> list[Rect]:
        x0, y0, x1, y1 = self.interior
        zones = []
        for side, door in self.plan.doors_of(self.room):
            a, b = door.span[0] - 0.3, door.span[1] + 0.3
            zones.append(
                {
                    "south": (a, y0, b, y0 + _DOOR_CLEAR),
                    "north": (a, y1 - _DOOR_CLEAR, b, y1),
                    "west": (x0, a, x0 + _DOOR_CLEAR, b),
                    "east": (x1 - _DOOR_CLEAR, a, x1, b),
                }[side]
            )
        return zones

    def try_place(self, model: FurnitureModel, rng: np.random.Generator, tries: int = 40) -> bool:
        for _ in range(tries):
            cand = self._candidate(model, rng)
            if cand is not None and self._acceptable(cand):
                self.placed.append(cand)
                return True
        return False

    def _candidate(self, model: FurnitureModel, rng: np.random.Generator) -> Placement | None:
        x0, y0, x1, y1 = self.interior
        w, d = model.footprint
        gap = 0.02
        if model.shape in WALL_SHAPES:
            side = int(rng.integers(4))  # back against the south, east, north or west wall
            turns = (side + 2) % 4  # model back (+y) faces the wall
            along = [(x0, x1), (y0, y1), (x0, x1), (y0, y1)][side]
            if along[1] - along[0] < w + 2 * gap:
                return None
            t = rng.uniform(along[0] + w / 2 + gap, along[1] - w / 2 - gap)
            pos = [
                (t, y0 + d / 2 + gap),
                (x1 - d / 2 - gap, t),
                (t, y1 - d / 2 - gap),
                (x0 + d / 2 + gap, t),
            ][side]
            return Placement(model, self.room, pos, turns)
        margin = max(w, d) / 2 + 0.8
        if x1 - x0 < 2 * margin or y1 - y0 < 2 * margin:
            return None
        pos = (rng.uniform(x0 + margin, x1 - margin), rng.uniform(y0 + margin, y1 - margin))
        return Placement(model, self.room, pos, int(rng.integers(4)))

    def _acceptable(self, cand: Placement) -> bool:
        r = cand.rect
        x0, y0, x1, y1 = self.interior
        if r[0] < x0 - 1e-6 or r[1] < y0 - 1e-6 or r[2] > x1 + 1e-6 or r[3] > y1 + 1e-6:
            return False
        if any(_overlap(r, z) for z in self._door_zones):
            return False
        if any(_overlap(_grow(r, 0.05), p.rect) for p in self.placed):
            return False
        return self._free_space_ok(self.placed + [cand])

    def _free_space_ok(self, pieces: list[Placement]) -> bool:
        """Doors stay mutually reachable and enough of the floor stays free."""
        blocked = np.zeros(self._shape, bool)
        for p in pieces:
            self._paint(blocked, _grow(p.rect, _CLEARANCE))
        free = ~blocked
        if free.mean() < _FREE_SHARE:
            return False
        labels, _ = ndimage.label(free)
        ids = set()
        for z in self._door_zones:
            mask = np.zeros(self._shape, bool)
            self._paint(mask, z)
            zone_labels = set(np.unique(labels[mask & free])) - {0}
            if not zone_labels:
                return False
            ids |= zone_labels
        if len(ids) > 1:
            return False
        # the free floor must be one piece, so no corner is walled off
        return int(labels.max()) <= 1 or np.bincount(labels[labels > 0]).max() >= free.sum() * 0.95

    def _paint(self, mask: np.ndarray, rect: Rect) -> None:
        x0, y0, _, _ = self.interior
        c0 = max(0, int(math.floor((rect[0] - x0) / _RASTER)))
        c1 = min(mask.shape[1], int(math.ceil((rect[2] - x0) / _RASTER)))
        r0 = max(0, int(math.floor((rect[1] - y0) / _RASTER)))
        r1 = min(mask.shape[0], int(math.ceil((rect[3] - y0) / _RASTER)))
        if c1 > c0 and r1 > r0:
            mask[r0:r1, c0:c1] = True


def _overlap(a: Rect, b: Rect) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _grow(r: Rect, m: float) -> Rect:
    return (r[0] - m, r[1] - m, r[2] + m, r[3] + m)


def chairs_around(table: Placement, chair: FurnitureModel) -> list[Placement]:
    """Chairs facing a table from its two long sides."""
    x0, y0, x1, y1 = table.rect
    cx, cy = table.position
    _, d = chair.footprint
    out = []
    if x1 - x0 >= y1 - y0:
        for y, turns in ((y0 - d / 2 - 0.05, 2), (y1 + d / 2 + 0.05, 0)):
            out.append(Placement(chair, table.room, (cx, y), turns))
    else:
        for x, turns in ((x0 - d / 2 - 0.05, 1), (x1 + d / 2 + 0.05, 3)):
            out.append(Placement(chair, table.room, (x, cy), turns))
    return out


def furnish(
    plan: FloorPlan,
    shapes: tuple[str, ...],
    per_room: tuple[int, int],
    min_total: int,
    repeat_prob: float,
    rng: np.random.Generator,
) -> list[Placement]:
    """Furniture for every room (none in corridors), repeating some models across rooms."""
    models: list[FurnitureModel] = []
    placed: list[Placement] = []

    def pick_model(shape_pool: tuple[str, ...]) -> FurnitureModel:
        same = [m for m in models if m.shape in shape_pool]
        if same and rng.random() < repeat_prob:
            return same[int(rng.integers(len(same)))]
        model = make_model(shape_pool[int(rng.integers(len(shape_pool)))], rng, len(models))
        models.append(model)
        return model

    rooms = [r for r in plan.rooms if r.kind == "room"]
    furnishers = {r.index: RoomFurnisher(plan, r.index, placed) for r in rooms}
    targets = {r.index: int(rng.integers(per_room[0], per_room[1] + 1)) for r in rooms}

    def add_piece(room: int) -> bool:
        f = furnishers[room]
        model = pick_model(shapes)
        if not f.try_place(model, rng):
            return False
        if model.shape in ("table", "round_table") and "chair" in shapes:
            chair = pick_model(("chair",))
            for c in chairs_around(f.placed[-1], chair):
                if f._acceptable(c):
                    f.placed.append(c)
        return True

    for room in sorted(targets):
        for _ in range(targets[room]):
            add_piece(room)
    by_area = sorted(rooms, key=lambda r: -r.area)
    attempts = 0
    while len(placed) < min_total and attempts < 20 * max(1, min_total):
        add_piece(by_area[attempts % len(by_area)].index)
        attempts += 1
    if len(placed) < min_total:
        raise ValueError(
            f"field 'furniture.min_total': could place only {len(placed)} furniture pieces, the "
            f"spec asks for {min_total}"
        )
    return placed

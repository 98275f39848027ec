"""Furniture models built from boxes and cylinders, and their placement in rooms.

A model is a list of parts in a local frame: origin at the footprint centre on the floor,
x across the front, y towards the back (which goes against a wall), z up. Each placed piece
is its own body, so the renderer's segmentation gives one instance id per piece.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from pixelloop_bench.scenes.layout import FloorPlan, Rect

Role = str  # "main", "second" or "accent": which of the model's materials a part uses


@dataclass(frozen=True)
class BoxPart:
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    role: Role = "main"


@dataclass(frozen=True)
class CylinderPart:
    center: tuple[float, float]
    z0: float
    z1: float
    radius: float
    role: Role = "main"


Part = BoxPart | CylinderPart

# materials per shape: (main, second, accent) names from the texture library
SHAPE_MATERIALS = {
    "table": ("wood", "wood", "metal"),
    "desk": ("laminate", "wood", "metal"),
    "chair": ("wood", "fabric", "metal"),
    "armchair": ("fabric", "fabric", "wood"),
    "cabinet": ("laminate", "wood", "metal"),
    "bookshelf": ("wood", "fabric", "laminate"),
    "sofa": ("fabric", "fabric", "wood"),
    "bed": ("wood", "fabric", "fabric"),
    "round_table": ("wood", "metal", "metal"),
    "plant": ("laminate", "fabric", "wood"),
    "floor_lamp": ("metal", "fabric", "metal"),
}
WALL_SHAPES = frozenset(
    {"desk", "cabinet", "bookshelf", "sofa", "bed", "plant", "floor_lamp", "armchair", "chair"}
)


@dataclass(frozen=True)
class FurnitureModel:
    shape: str
    parts: tuple[Part, ...]
    model_id: int  # equal ids: the same model and texture (deliberate aliasing)

    @property
    def footprint(self) -> tuple[float, float]:
        """Width (x) and depth (y) of the model's bounding box."""
        xs, ys = [], []
        for p in self.parts:
            if isinstance(p, BoxPart):
                xs += [p.lo[0], p.hi[0]]
                ys += [p.lo[1], p.hi[1]]
            else:
                xs += [p.center[0] - p.radius, p.center[0] + p.radius]
                ys += [p.center[1] - p.radius, p.center[1] + p.radius]
        return (max(xs) - min(xs), max(ys) - min(ys))

    @property
    def height(self) -> float:
        return max(p.hi[2] if isinstance(p, BoxPart) else p.z1 for p in self.parts)


@dataclass(frozen=True)
class Placement:
    model: FurnitureModel
    room: int
    position: tuple[float, float]
    quarter_turns: int  # yaw = quarter_turns * 90 degrees

    @property
    def rect(self) -> Rect:
        """World-space footprint rectangle."""
        w, d = self.model.footprint
        if self.quarter_turns % 2:
            w, d = d, w
        x, y = self.position
        return (x - w / 2, y - d / 2, x + w / 2, y + d / 2)

    def world_parts(self) -> list[Part]:
        """Parts rotated and moved into the world frame (rotations are multiples of 90 deg)."""
        c, s = _quarter(self.quarter_turns)
        x, y = self.position

        def xy(px: float, py: float) -> tuple[float, float]:
            return (x + c * px - s * py, y + s * px + c * py)

        out: list[Part] = []
        for p in self.model.parts:
            if isinstance(p, BoxPart):
                (ax, ay), (bx, by) = xy(p.lo[0], p.lo[1]), xy(p.hi[0], p.hi[1])
                lo = (min(ax, bx), min(ay, by), p.lo[2])
                hi = (max(ax, bx), max(ay, by), p.hi[2])
                out.append(BoxPart(lo, hi, p.role))
            else:
                out.append(CylinderPart(xy(*p.center), p.z0, p.z1, p.radius, p.role))
        return out


def _quarter(k: int) -> tuple[int, int]:
    return [(1, 0), (0, 1), (-1, 0), (0, -1)][k % 4]


# --- models -------------------------------------------------------------------------------


def _legs(w: float, d: float, h: float, t: float, inset: float, role: Role = "main"):
    xs = (-w / 2 + inset, w / 2 - inset - t)
    ys = (-d / 2 + inset, d / 2 - inset - t)
    return [BoxPart((x, y, 0.0), (x + t, y + t, h), role) for x in xs for y in ys]


def make_model(shape: str, rng: np.random.Generator, model_id: int) -> FurnitureModel:
    """A random instance of a furniture shape."""
    u = rng.uniform
    parts: list[Part]
    if shape == "table":
        w, d, h = u(1.0, 1.6), u(0.7, 0.95), 0.75
        parts = [BoxPart((-w / 2, -d / 2, h - 0.04), (w / 2, d / 2, h))]
        parts += _legs(w, d, h - 0.04, 0.06, 0.05, "accent")
    elif shape == "desk":
        w, d, h = u(1.1, 1.5), u(0.6, 0.75), 0.75
        parts = [
            BoxPart((-w / 2, -d / 2, h - 0.03), (w / 2, d / 2, h)),
            BoxPart((-w / 2, -d / 2 + 0.05, 0.0), (-w / 2 + 0.04, d / 2, h - 0.03), "second"),
            BoxPart((w / 2 - 0.42, -d / 2 + 0.02, 0.0), (w / 2, d / 2, h - 0.03), "second"),
        ]
    elif shape == "chair":
        w, d, seat = 0.46, 0.46, 0.45
        parts = [BoxPart((-w / 2, -d / 2, seat - 0.05), (w / 2, d / 2, seat), "second")]
        parts += _legs(w, d, seat - 0.05, 0.035, 0.02)
        parts.append(BoxPart((-w / 2, d / 2 - 0.05, seat), (w / 2, d / 2, u(0.85, 0.95))))
    elif shape == "armchair":
        w, d = u(0.75, 0.9), u(0.75, 0.85)
        parts = [
            BoxPart((-w / 2 + 0.12, -d / 2, 0.0), (w / 2 - 0.12, d / 2 - 0.2, 0.42)),
            BoxPart((-w / 2, d / 2 - 0.2, 0.0), (w / 2, d / 2, 0.85), "second"),
            BoxPart((-w / 2, -d / 2, 0.0), (-w / 2 + 0.12, d / 2 - 0.2, 0.62), "accent"),
            BoxPart((w / 2 - 0.12, -d / 2, 0.0), (w / 2, d / 2 - 0.2, 0.62), "accent"),
        ]
    elif shape == "cabinet":
        w, d, h = u(0.7, 1.2), u(0.4, 0.6), u(0.85, 2.0)
        parts = [
            BoxPart((-w / 2, -d / 2 + 0.03, 0.0), (w / 2, d / 2, 0.08), "second"),
            BoxPart((-w / 2, -d / 2, 0.08), (w / 2, d / 2, h)),
            BoxPart((-0.02, -d / 2 - 0.02, h * 0.55), (0.02, -d / 2, h * 0.55 + 0.12), "accent"),
        ]
    elif shape == "bookshelf":
        parts = _bookshelf(rng)
    elif shape == "sofa":
        w, d = u(1.6, 2.2), u(0.8, 0.95)
        parts = [
            BoxPart((-w / 2 + 0.15, -d / 2, 0.0), (w / 2 - 0.15, d / 2 - 0.2, 0.42), "second"),
            BoxPart((-w / 2, d / 2 - 0.2, 0.0), (w / 2, d / 2, 0.85)),
            BoxPart((-w / 2, -d / 2, 0.0), (-w / 2 + 0.15, d / 2 - 0.2, 0.6)),
            BoxPart((w / 2 - 0.15, -d / 2, 0.0), (w / 2, d / 2 - 0.2, 0.6)),
        ]
    elif shape == "bed":
        w, d = u(1.0, 1.6), u(1.95, 2.1)
        parts = [
            BoxPart((-w / 2, -d / 2, 0.0), (w / 2, d / 2 - 0.06, 0.3)),
            BoxPart(
                (-w / 2 + 0.03, -d / 2 + 0.03, 0.3), (w / 2 - 0.03, d / 2 - 0.06, 0.5), "second"
            ),
            BoxPart((-w / 2, d / 2 - 0.06, 0.0), (w / 2, d / 2, u(0.9, 1.1))),
            BoxPart((-w / 2 + 0.1, d / 2 - 0.5, 0.5), (w / 2 - 0.1, d / 2 - 0.1, 0.62), "accent"),
        ]
    elif shape == "round_table":
        r = u(0.4, 0.6)
        parts = [
            CylinderPart((0.0, 0.0), 0.72, 0.76, r),
            CylinderPart((0.0, 0.0), 0.02, 0.72, 0.05, "second"),
            CylinderPart((0.0, 0.0), 0.0, 0.02, 0.28, "second"),
        ]
    elif shape == "plant":
        r, h = u(0.15, 0.22), u(0.3, 0.5)
        parts = [
            CylinderPart((0.0, 0.0), 0.0, h, r),
            CylinderPart((0.0, 0.0), h, h + u(0.5, 0.9), r * u(1.6, 2.0), "second"),
        ]
    elif shape == "floor_lamp":
        top = u(1.5, 1.75)
        parts = [
            CylinderPart((0.0, 0.0), 0.0, 0.03, 0.16),
            CylinderPart((0.0, 0.0), 0.03, top - 0.3, 0.02),
            CylinderPart((0.0, 0.0), top - 0.3, top, 0.2, "second"),
        ]
    else:
        raise ValueError(f"unknown furniture shape {shape!r}")
    return FurnitureModel(shape, tuple(parts), model_id)


def _bookshelf(rng: np.random.Generator) -> list[Part]:
    w, d, h = rng.uniform(0.8, 1.2), rng.uniform(0.3, 0.36), rng.uniform(1.6, 2.0)
    t = 0.025
    parts: list[Part] = [
        BoxPart((-w / 2, -d / 2, 0.0), (-w / 2 + t, d / 2, h)),
        BoxPart((w / 2 - t, -d / 2, 0.0), (w / 2, d / 2, h)),
        BoxPart((-w / 2 + t, d / 2 - t, 0.0), (w / 2 - t, d / 2, h)),
    ]
    shelves = int(rng.integers(3, 5))
    levels = np.linspace(0.0, h - t, shelves + 1)
    for z in levels:
        parts.append(BoxPart((-w / 2 + t, -d / 2, z), (w / 2 - t, d / 2 - t, z + t)))
    for z0, z1 in zip(levels[:-1], levels[1:], strict=True):
        x = -w / 2 + t
        while x < w / 2 - t - 0.05:  # a row of books of varying width and height
            bw = min(rng.uniform(0.02, 0.06), w / 2 - t - x)
            bh = rng.uniform(0.55, 0.9) * (z1 - z0 - t)
            role = "second" if rng.random() < 0.6 else "accent"
            if rng.random() < 0.85:
                parts.append(
                    BoxPart((x, -d / 2 + 0.04, z0 + t), (x + bw, d / 2 - t, z0 + t + bh), role)
                )
            x += bw
    return parts


# --- placement ----------------------------------------------------------------------------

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
            f"could place only {len(placed)} furniture pieces, spec asks for min_total={min_total}"
        )
    return placed

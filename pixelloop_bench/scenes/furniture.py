"""Furniture models built from boxes and cylinders, and a placed piece (`Placement`);
`furnishing` places them in rooms.

A model is a list of parts in a local frame: origin at the footprint centre on the floor,
x across the front, y towards the back (which goes against a wall), z up. Each placed piece
is its own body, so the renderer's segmentation gives one instance id per piece.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pixelloop_bench.scenes.layout import Rect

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

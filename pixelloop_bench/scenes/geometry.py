"""Textured meshes from planar polygons, with a texture atlas at a fixed metres-per-texel scale.

Geometry is added as convex polygons, each lying in a *chart*: a rectangle in metres whose
texture is cut out of the atlas at exactly `texel_size` metres per texel, so textures are
never stretched. Charts with the same `Material` share one generated texture region, so
different materials (a wooden frame and coloured books) can live in one body.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from pixelloop_bench.scenes.textures import Palette, make_texture

_PAD = 2  # texels of replicated border around each chart, against sampling bleed


@dataclass(frozen=True)
class Material:
    """What a chart's texture is made of; equal materials give identical texture pixels."""

    name: str
    palette: Palette
    seed: int
    decals: bool = False


@dataclass
class _Chart:
    width_m: float
    height_m: float
    material: Material
    # filled by packing: top-left texel of the chart's content inside the atlas
    x: int = 0
    y: int = 0

    def texels(self, texel: float) -> tuple[int, int]:
        return (max(1, math.ceil(self.width_m / texel)), max(1, math.ceil(self.height_m / texel)))


@dataclass
class TexturedMesh:
    vertices: np.ndarray  # (N, 3) float64
    faces: np.ndarray  # (F, 3) int64, counter-clockwise seen from the front
    uvs: np.ndarray  # (N, 2) float64 in [0, 1], v up
    texture: np.ndarray  # (H, W, 3) uint8 RGB, row 0 at v = 1

    @property
    def normals(self) -> np.ndarray:
        """Per-face unit normals."""
        a, b, c = (self.vertices[self.faces[:, k]] for k in range(3))
        n = np.cross(b - a, c - a)
        return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


@dataclass
class MeshBuilder:
    """Collects polygons in charts and packs them into one textured mesh."""

    texel_size: float
    _charts: list[_Chart] = field(default_factory=list)
    _polys: list[tuple[np.ndarray, np.ndarray, int]] = field(default_factory=list)

    def add_chart(self, width_m: float, height_m: float, material: Material) -> int:
        self._charts.append(_Chart(width_m, height_m, material))
        return len(self._charts) - 1

    def add_polygon(self, vertices: np.ndarray, chart_uv_m: np.ndarray, chart: int) -> None:
        """A convex polygon (k x 3, counter-clockwise from its front) with its chart
        coordinates in metres (k x 2, u right, v up, inside the chart rectangle)."""
        self._polys.append((np.asarray(vertices, float), np.asarray(chart_uv_m, float), chart))

    def add_quad(self, origin, u_axis, v_axis, size: tuple[float, float], material: Material):
        """A rectangle origin + [0, w] u_axis + [0, h] v_axis; its front is u_axis x v_axis."""
        w, h = size
        o, u, v = (np.asarray(a, float) for a in (origin, u_axis, v_axis))
        chart = self.add_chart(w, h, material)
        verts = np.stack([o, o + w * u, o + w * u + h * v, o + h * v])
        self.add_polygon(verts, np.array([[0, 0], [w, 0], [w, h], [0, h]], float), chart)

    @property
    def empty(self) -> bool:
        return not self._polys

    def build(self) -> TexturedMesh:
        if self.empty:
            raise ValueError("mesh has no polygons")
        texture = self._pack_and_paint()
        verts, faces, uvs = [], [], []
        atlas_h, atlas_w = texture.shape[:2]
        n = 0
        for poly, uv_m, chart_id in self._polys:
            chart = self._charts[chart_id]
            _, ch = chart.texels(self.texel_size)
            px = chart.x + uv_m[:, 0] / self.texel_size
            py = chart.y + ch - uv_m[:, 1] / self.texel_size  # chart v up -> atlas rows down
            uvs.append(np.stack([px / atlas_w, 1.0 - py / atlas_h], axis=1))
            verts.append(poly)
            k = len(poly)
            faces += [(n, n + i, n + i + 1) for i in range(1, k - 1)]
            n += k
        return TexturedMesh(
            np.concatenate(verts), np.asarray(faces, np.int64), np.concatenate(uvs), texture
        )

    def _pack_and_paint(self) -> np.ndarray:
        """Pack charts (grouped by material) into an atlas and paint each group's texture."""
        groups: dict[Material, list[_Chart]] = {}
        for chart in self._charts:
            groups.setdefault(chart.material, []).append(chart)
        blocks = []  # (material, charts, local positions, block size)
        for material, charts in groups.items():
            sizes = [tuple(s + 2 * _PAD for s in c.texels(self.texel_size)) for c in charts]
            pos, bw, bh = _shelf_pack(sizes)
            blocks.append((material, charts, pos, (bw, bh)))
        origins, atlas_w, atlas_h = _shelf_pack([b[3] for b in blocks])
        atlas = np.zeros((atlas_h, atlas_w, 3), np.uint8)
        for (material, charts, pos, (bw, bh)), (bx, by) in zip(blocks, origins, strict=True):
            paint = make_texture(
                material.name,
                bw,
                bh,
                material.palette,
                material.seed,
                self.texel_size,
                decals=material.decals,
            )
            for chart, (cx, cy) in zip(charts, pos, strict=True):
                tw, th = chart.texels(self.texel_size)
                chart.x, chart.y = bx + cx + _PAD, by + cy + _PAD
                inner = paint[cy + _PAD : cy + _PAD + th, cx + _PAD : cx + _PAD + tw]
                padded = cv2.copyMakeBorder(inner, _PAD, _PAD, _PAD, _PAD, cv2.BORDER_REPLICATE)
                atlas[by + cy : by + cy + th + 2 * _PAD, bx + cx : bx + cx + tw + 2 * _PAD] = padded
        return atlas


def _shelf_pack(sizes: list[tuple[int, int]]) -> tuple[list[tuple[int, int]], int, int]:
    """Rectangles (w, h) into rows of a near-square strip; returns positions and total size."""
    area = sum(w * h for w, h in sizes)
    width = max(max(w for w, _ in sizes), math.ceil(math.sqrt(area * 1.15)))
    order = sorted(range(len(sizes)), key=lambda i: (-sizes[i][1], -sizes[i][0], i))
    pos: list[tuple[int, int]] = [(0, 0)] * len(sizes)
    x = y = row_h = 0
    for i in order:
        w, h = sizes[i]
        if x + w > width:
            x, y, row_h = 0, y + row_h, 0
        pos[i] = (x, y)
        x += w
        row_h = max(row_h, h)
    return pos, width, y + row_h


def box(builder: MeshBuilder, lo, hi, material: Material, skip: tuple[str, ...] = ()) -> None:
    """An axis-aligned box from corner lo to corner hi, faces pointing outwards.
    `skip` drops faces by name ('-x', '+x', '-y', '+y', '-z', '+z'), e.g. a bottom on the floor."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    sx, sy, sz = x1 - x0, y1 - y0, z1 - z0
    ex, ey, ez = np.eye(3)
    faces = {
        "-y": ((x0, y0, z0), ex, ez, (sx, sz)),
        "+y": ((x1, y1, z0), -ex, ez, (sx, sz)),
        "-x": ((x0, y1, z0), -ey, ez, (sy, sz)),
        "+x": ((x1, y0, z0), ey, ez, (sy, sz)),
        "+z": ((x0, y0, z1), ex, ey, (sx, sy)),
        "-z": ((x0, y1, z0), ex, -ey, (sx, sy)),
    }
    for name, (origin, u, v, size) in faces.items():
        if name not in skip and min(size) > 1e-9:
            builder.add_quad(origin, u, v, size, material)


def cylinder(
    builder: MeshBuilder,
    center_xy,
    z0: float,
    z1: float,
    radius: float,
    material: Material,
    segments: int = 16,
    bottom: bool = False,
) -> None:
    """A vertical cylinder: side as one unrolled chart, top cap (and bottom if asked)."""
    cx, cy = center_xy
    ang = np.linspace(0.0, 2 * math.pi, segments + 1)
    ring = np.stack([cx + radius * np.cos(ang), cy + radius * np.sin(ang)], axis=1)
    step = 2 * radius * math.sin(math.pi / segments)  # chord length
    side = builder.add_chart(step * segments, z1 - z0, material)
    for i in range(segments):
        a, b = ring[i], ring[i + 1]
        verts = np.array([[a[0], a[1], z0], [b[0], b[1], z0], [b[0], b[1], z1], [a[0], a[1], z1]])
        u0, u1 = i * step, (i + 1) * step
        builder.add_polygon(verts, np.array([[u0, 0], [u1, 0], [u1, z1 - z0], [u0, z1 - z0]]), side)
    for z, up in ((z1, True), (z0, False)) if bottom else ((z1, True),):
        cap = builder.add_chart(2 * radius, 2 * radius, material)
        pts = ring[:-1] if up else ring[:-1][::-1]
        verts = np.column_stack([pts, np.full(len(pts), z)])
        uv = pts - np.array([cx - radius, cy - radius])
        builder.add_polygon(verts, uv, cap)


def write_obj(mesh: TexturedMesh, path: Path, name: str) -> None:
    """OBJ + MTL + PNG, byte-identical for identical meshes (fixed number formatting)."""
    path = Path(path)
    png, mtl = path.with_suffix(".png"), path.with_suffix(".mtl")
    if not cv2.imwrite(str(png), np.ascontiguousarray(mesh.texture[:, :, ::-1])):
        raise OSError(f"could not write texture {png}")
    mtl.write_text(f"newmtl {name}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nmap_Kd {png.name}\n")
    normals = mesh.normals
    lines = [f"mtllib {mtl.name}", f"o {name}"]
    lines += [f"v {x:.5f} {y:.5f} {z:.5f}" for x, y, z in mesh.vertices]
    lines += [f"vt {u:.6f} {v:.6f}" for u, v in mesh.uvs]
    lines += [f"vn {x:.4f} {y:.4f} {z:.4f}" for x, y, z in normals]
    lines.append(f"usemtl {name}")
    lines += [
        f"f {a + 1}/{a + 1}/{k + 1} {b + 1}/{b + 1}/{k + 1} {c + 1}/{c + 1}/{k + 1}"
        for k, (a, b, c) in enumerate(mesh.faces)
    ]
    path.write_text("\n".join(lines) + "\n")

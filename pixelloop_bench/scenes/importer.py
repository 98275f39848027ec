"""Import a user mesh (.obj, .glb/.gltf, .ply) as a scene: every mesh part becomes a body.

Units and up-axis are converted to the benchmark's metres and z-up. Textured parts keep their
texture; untextured parts get their material or face colours baked into a small texture, so
that every body renders the same way. Instance ids are per mesh part (no semantics).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from trimesh.visual import ColorVisuals, TextureVisuals

from pixelloop_bench.scenes.building import Body
from pixelloop_bench.scenes.geometry import TexturedMesh
from pixelloop_bench.scenes.spec import MeshSpec

# rotation taking each up-axis to +z (right-handed)
_UP = {
    "z": np.eye(3),
    "-z": np.diag([1.0, -1.0, -1.0]),
    "y": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
    "-y": np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),
    "x": np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]),
    "-x": np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]),
}


def load_parts(spec: MeshSpec) -> list[trimesh.Trimesh]:
    """The mesh's parts with scene-graph transforms, units and up-axis applied."""
    path = Path(spec.path)
    try:
        loaded = trimesh.load(str(path), force="scene")
    except ImportError as exc:  # trimesh guessing the encoding of a file that is no text mesh
        raise ValueError(
            f"{path}: cannot load mesh (not a readable {path.suffix} file: neither UTF-8 "
            "text nor a binary mesh format)"
        ) from exc
    except Exception as exc:  # trimesh raises many types for bad files
        raise ValueError(f"{path}: cannot load mesh ({exc})") from exc
    parts = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh) and len(g.faces)]
    if not parts:
        raise ValueError(f"{path}: mesh has no triangles")
    transform = np.eye(4)
    transform[:3, :3] = _UP[spec.up_axis] * spec.units
    for part in parts:
        part.apply_transform(transform)
    return parts


def import_bodies(spec: MeshSpec) -> list[Body]:
    """One body per part, each with a texture."""
    bodies = []
    for k, part in enumerate(load_parts(spec)):
        verts, faces, uvs, image = _textured(part)
        mesh = TexturedMesh(verts, faces, uvs, image)
        bodies.append(Body(f"part_{k:04d}", "mesh", -1, mesh))
    return bodies


def _textured(part: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    vis = part.visual
    faces = np.asarray(part.faces, np.int64)
    verts = np.asarray(part.vertices, np.float64)
    if isinstance(vis, TextureVisuals) and vis.uv is not None:
        image = getattr(vis.material, "image", None)
        if image is None:
            image = getattr(vis.material, "baseColorTexture", None)
        if image is not None:
            uv = np.mod(np.asarray(vis.uv, np.float64), 1.0)  # the renderer does not wrap
            return verts, faces, uv, np.asarray(image.convert("RGB"), np.uint8)
        colors = np.repeat(np.asarray(vis.material.main_color)[None, :3], len(faces), axis=0)
    elif isinstance(vis, ColorVisuals):
        colors = np.asarray(vis.face_colors)[:, :3]
    else:
        colors = np.full((len(faces), 3), 180)
    return _bake_colors(verts, faces, colors.astype(np.uint8))


def _bake_colors(verts: np.ndarray, faces: np.ndarray, colors: np.ndarray):
    """Face colours as a texture: one texel per distinct colour, faces un-shared."""
    palette, index = np.unique(colors, axis=0, return_inverse=True)
    n = len(palette)
    image = palette[None, :, :].astype(np.uint8)  # 1 x n texture
    u = (index.reshape(-1) + 0.5) / n
    new_verts = verts[faces.reshape(-1)]
    uvs = np.stack([np.repeat(u, 3), np.full(3 * len(faces), 0.5)], axis=1)
    new_faces = np.arange(3 * len(faces), dtype=np.int64).reshape(-1, 3)
    return new_verts, new_faces, uvs, image

"""A user's mesh as a test brings one: an L-shaped corridor of about 15 m^2 as OBJ, its walls
and floor cut into patches of random colour so that a visual matcher finds texture."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from reference_geodesic import WALL_HEIGHT, box, floor_slab


def write_corridor_obj(folder: Path, length: float = 7.0, width: float = 1.2) -> Path:
    """The corridor [0, L] x [0, w] union [L - w, L] x [0, L] (2 L w - w^2 m^2 of floor),
    written as `corridor.obj` (with its .mtl) into `folder`."""
    L, w, t = length, width, 0.1
    mesh = trimesh.util.concatenate(
        [
            floor_slab(-t, L + t, -t, w),  # the floor under the corridor only
            floor_slab(L - w, L + t, w, L + t),
            box(-t, L + t, -t, 0, 0, WALL_HEIGHT),  # outer walls
            box(L, L + t, 0, L + t, 0, WALL_HEIGHT),
            box(-t, 0, 0, w + t, 0, WALL_HEIGHT),  # the two ends
            box(L - w, L, L, L + t, 0, WALL_HEIGHT),
            box(-t, L - w, w, w + t, 0, WALL_HEIGHT),  # inner walls
            box(L - w - t, L - w, w, L + t, 0, WALL_HEIGHT),
        ]
    )
    mesh = mesh.subdivide_to_size(0.35)
    rng = np.random.default_rng(7)
    colors = rng.integers(30, 256, size=(len(mesh.faces), 4), dtype=np.uint8)
    colors[:, 3] = 255
    mesh.visual = trimesh.visual.ColorVisuals(mesh, face_colors=colors)
    path = folder / "corridor.obj"
    mesh.export(path)
    return path


def write_corridor_spec(folder: Path, name: str = "my_corridor", extra: str = "") -> Path:
    """A scene spec (split `user`) for the corridor mesh, beside it in `folder`."""
    write_corridor_obj(folder)
    spec = folder / f"{name}.yaml"
    spec.write_text(f"name: {name}\nsplit: user\nkind: mesh\nmesh:\n  path: corridor.obj\n" + extra)
    return spec

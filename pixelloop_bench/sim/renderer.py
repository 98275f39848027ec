"""Offscreen RGB-D and instance rendering of a scene with pybullet's TinyRenderer (CPU, no GUI).

The renderer is independent of episodes: give it any camera-to-world pose and it returns
what a camera there sees. The environment and the mapping recorder both use it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pixelloop_bench.sim.camera import Intrinsics
from pixelloop_bench.sim.quiet_pybullet import connect_direct, pybullet

# TinyRenderer samples pixel column u at the optical centre when u = W/2 but row v when
# v = H/2 - 1 (its read-back flips rows). These offsets, in pixels, are what the projection
# must shift so that rendered images follow Intrinsics exactly.
_NATIVE_DX = 0.0
_NATIVE_DY = -1.0

_GL_FROM_CV = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class RenderBody:
    """One renderable body: an OBJ mesh (its MTL's map_Kd texture is loaded with it)."""

    mesh_path: Path
    instance_id: int


@dataclass(frozen=True)
class Lighting:
    """Fixed, view-independent lighting (no specular term, so appearance does not change with
    the viewpoint, as for matte indoor materials)."""

    direction: tuple[float, float, float] = (0.4, 0.3, 1.0)
    ambient: float = 0.65
    diffuse: float = 0.35
    specular: float = 0.0


@dataclass(frozen=True)
class Frame:
    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32 z-depth in metres; 0 where nothing is hit
    instance: np.ndarray  # (H, W) int32 instance ids, -1 where nothing is hit


def projection_matrix(intr: Intrinsics, near: float, far: float) -> np.ndarray:
    """Row-major OpenGL projection reproducing `intr` in TinyRenderer's pixel convention."""
    w, h = intr.width, intr.height
    dx = intr.cx - (w / 2.0 + _NATIVE_DX)
    dy = intr.cy - (h / 2.0 + _NATIVE_DY)
    return np.array(
        [
            [2.0 * intr.fx / w, 0.0, -2.0 * dx / w, 0.0],
            [0.0, 2.0 * intr.fy / h, 2.0 * dy / h, 0.0],
            [0.0, 0.0, -(far + near) / (far - near), -2.0 * far * near / (far - near)],
            [0.0, 0.0, -1.0, 0.0],
        ]
    )


def view_matrix(pose: np.ndarray) -> np.ndarray:
    """Row-major OpenGL view matrix of an OpenCV camera-to-world pose."""
    return _GL_FROM_CV @ np.linalg.inv(pose)


class Renderer:
    """Owns one pybullet DIRECT client with the scene's bodies loaded."""

    def __init__(
        self,
        bodies: Sequence[RenderBody],
        intrinsics: Intrinsics,
        near: float = 0.05,
        far: float = 100.0,
        lighting: Lighting = Lighting(),
    ) -> None:
        if not 0.0 < near < far:
            raise ValueError(f"need 0 < near < far, got near={near}, far={far}")
        self.intrinsics = intrinsics
        self.near, self.far = near, far
        self.lighting = lighting
        self._client = connect_direct()
        self._proj = projection_matrix(intrinsics, near, far).T.reshape(-1).tolist()
        self._uid_to_instance = self._load(bodies)

    def _load(self, bodies: Sequence[RenderBody]) -> np.ndarray:
        uids, instance_ids = [], []
        cid = self._client
        for body in bodies:
            shape = pybullet.createVisualShape(
                pybullet.GEOM_MESH, fileName=str(body.mesh_path), physicsClientId=cid
            )
            if shape < 0:
                raise RuntimeError(f"pybullet could not load mesh {body.mesh_path}")
            uid = pybullet.createMultiBody(
                baseMass=0.0, baseVisualShapeIndex=shape, physicsClientId=cid
            )
            uids.append(uid)
            instance_ids.append(body.instance_id)
        table = np.full(max(uids, default=-1) + 2, -1, dtype=np.int32)
        table[np.asarray(uids, dtype=np.int64)] = instance_ids
        return table

    def render(self, pose: np.ndarray) -> Frame:
        """Render the view of a camera-to-world pose (OpenCV camera frame)."""
        rgb, zbuf, seg = self.render_raw(pose)
        h, w = self.intrinsics.height, self.intrinsics.width
        hit = seg >= 0
        depth = self.far * self.near / (self.far - (self.far - self.near) * zbuf)
        depth = np.where(hit, depth, 0.0).astype(np.float32)
        instance = self._uid_to_instance[np.where(hit, seg, -1)]
        return Frame(
            rgb=np.ascontiguousarray(rgb.reshape(h, w, 4)[:, :, :3]),
            depth=depth.reshape(h, w),
            instance=instance.reshape(h, w),
        )

    def render_raw(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """pybullet's getCameraImage output (rgba, z-buffer, segmentation), unconverted."""
        lt = self.lighting
        view = view_matrix(pose).T.reshape(-1).tolist()
        _, _, rgba, zbuf, seg = pybullet.getCameraImage(
            self.intrinsics.width,
            self.intrinsics.height,
            viewMatrix=view,
            projectionMatrix=self._proj,
            renderer=pybullet.ER_TINY_RENDERER,
            lightDirection=list(lt.direction),
            lightAmbientCoeff=lt.ambient,
            lightDiffuseCoeff=lt.diffuse,
            lightSpecularCoeff=lt.specular,
            shadow=0,
            physicsClientId=self._client,
        )
        return np.asarray(rgba, dtype=np.uint8), np.asarray(zbuf), np.asarray(seg)

    def close(self) -> None:
        if self._client is not None and pybullet.isConnected(self._client):
            pybullet.disconnect(self._client)
        self._client = None

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown
            pass

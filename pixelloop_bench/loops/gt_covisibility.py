"""The covisibility oracle (`gt-covisibility`): loops from ground-truth poses and rendered
depth, as the paper's oracle.

Candidates are frame pairs more than `min_gap` frames apart whose camera poses differ by at
most `max_translation` metres and `max_rotation_deg` degrees. For each, frame i is
back-projected with its rendered depth (valid `min_depth`..`max_depth`), moved into frame j and
projected; a point is common when it lands inside j and lies within `tolerance` metres (3D)
of j's own back-projected point at that pixel. The count is taken both ways and the smaller
kept; a loop needs `min_common` common points at the reference resolution (320x240), scaled
with the pixel count at other resolutions. Loops are then selected greedily by count
(`select_loops`).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np

from pixelloop_bench.loops.geometry import (
    common_points_3d,
    relative_pose,
    unit_rays,
    valid_depth,
)
from pixelloop_bench.loops.pairs import LoopPairs
from pixelloop_bench.loops.suppression import select_loops
from pixelloop_bench.mapping.maprun import MapRun

REFERENCE_PIXELS = 320 * 240


@dataclass(frozen=True)
class CovisibilityParams:
    """Settings of the oracle; defaults are the paper's."""

    min_gap: int = 3  # candidates need |i - j| > min_gap
    max_translation: float = 1.0  # metres between the two cameras
    max_rotation_deg: float = 90.0  # degrees between the two cameras
    min_depth: float = 0.1  # metres: depths used
    max_depth: float = 10.0  # metres: depths used
    tolerance: float = 0.01  # metres, 3D distance of a common point
    min_common: int = 1000  # at 320x240, scaled with the pixel count
    suppression_radius: int = 3  # frames: no two loops this near
    max_per_image: int = 3  # loops per frame at most

    def __post_init__(self) -> None:
        if self.min_gap < 0 or self.suppression_radius < 0:
            raise ValueError(f"min_gap and suppression_radius must be >= 0: {self}")
        if self.max_translation <= 0 or not 0 < self.max_rotation_deg <= 180:
            raise ValueError(f"need max_translation > 0, 0 < max_rotation_deg <= 180: {self}")
        if not 0 <= self.min_depth < self.max_depth:
            raise ValueError(f"need 0 <= min_depth < max_depth: {self}")
        if self.tolerance <= 0 or self.min_common < 1 or self.max_per_image < 1:
            raise ValueError(f"need tolerance > 0, min_common >= 1, max_per_image >= 1: {self}")

    def min_common_at(self, width: int, height: int) -> int:
        return max(1, int(round(self.min_common * width * height / REFERENCE_PIXELS)))


def pose_candidates(poses: np.ndarray, params: CovisibilityParams) -> np.ndarray:
    """(M, 2) pairs i < j, more than min_gap apart, within the translation and rotation gate."""
    n = len(poses)
    i, j = np.triu_indices(n, k=params.min_gap + 1)
    dist = np.linalg.norm(poses[i, :3, 3] - poses[j, :3, 3], axis=1)
    keep = dist <= params.max_translation
    i, j = i[keep], j[keep]
    rel = np.einsum("nki,nkj->nij", poses[i, :3, :3], poses[j, :3, :3])
    keep = np.degrees(np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    keep = keep <= params.max_rotation_deg
    return np.stack([i[keep], j[keep]], axis=1).astype(np.int64)


class _GTFrames:
    """Rendered depth, its valid mask and the poses of a run, loaded once."""

    def __init__(self, run: MapRun, params: CovisibilityParams) -> None:
        self.intr = run.intrinsics
        self.rays = unit_rays(self.intr)
        self.poses = run.poses
        self.depth = [np.nan_to_num(run.depth(k), nan=0.0) for k in range(len(run))]
        self.valid = [valid_depth(d, params.min_depth, params.max_depth) for d in self.depth]
        self.tol = params.tolerance

    def common(self, a: int, b: int) -> int:
        """Common points of a seen in b."""
        t = relative_pose(self.poses[a], self.poses[b])
        return common_points_3d(
            self.depth[a],
            self.depth[b],
            self.valid[a],
            self.valid[b],
            self.rays,
            t,
            self.intr,
            self.tol,
        )

    def overlap(self, a: int, b: int) -> float:
        """Common points of a in b as a fraction of a's valid pixels."""
        n = int(np.count_nonzero(self.valid[a]))
        return self.common(a, b) / n if n else 0.0


class GTCovisibility:
    """The oracle loop source; uses ground-truth poses and rendered depth."""

    name = "gt-covisibility"
    cacheable = True

    def __init__(self, params: CovisibilityParams | None = None) -> None:
        self.params = params or CovisibilityParams()

    def describe(self) -> dict:
        return {"name": self.name, **asdict(self.params)}

    def detect(self, run: MapRun) -> LoopPairs:
        t0 = time.perf_counter()
        p = self.params
        frames = _GTFrames(run, p)
        cand = pose_candidates(run.poses, p)
        counts = np.array(
            [min(frames.common(i, j), frames.common(j, i)) for i, j in cand], dtype=np.int64
        )
        need = p.min_common_at(run.intrinsics.width, run.intrinsics.height)
        ok = counts >= need
        cand, counts = cand[ok], counts[ok]
        keep = select_loops(cand, counts, p.suppression_radius, p.max_per_image)
        keep = keep[np.lexsort((cand[keep, 1], cand[keep, 0]))]
        return LoopPairs(
            cand[keep],
            counts[keep].astype(np.float64),
            self.name,
            self.describe(),
            run.key,
            {
                "seconds": round(time.perf_counter() - t0, 3),
                "pose_candidates": int(len(ok)),
                "covisible_candidates": int(ok.sum()),
                "min_common": need,
            },
        )


def true_overlap(
    run: MapRun, pairs: np.ndarray, params: CovisibilityParams | None = None
) -> np.ndarray:
    """(N, 2) ground-truth overlap of each pair (i, j): common points as a fraction of the
    valid pixels of i (column 0, i seen in j) and of j (column 1, j seen in i). No pose gate."""
    params = params or CovisibilityParams()
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    frames = _GTFrames(run, params)
    out = np.zeros((len(pairs), 2))
    for k, (i, j) in enumerate(pairs):
        out[k] = frames.overlap(i, j), frames.overlap(j, i)
    return out

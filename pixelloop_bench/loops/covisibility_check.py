"""Dense covisibility check of a candidate loop from RGB and sensor depth only (a classical
stand-in for UFM's dense flow + covisibility).

For a pair (a, b): RootSIFT keypoints are matched (mutual nearest neighbours passing Lowe's
ratio test); the keypoints of a with valid sensor depth give 3D points, their matches in b 2D
points, and `cv2.solvePnPRansac` the pose of a in b. Every valid pixel of a is then
reprojected into b with that pose and a's depth, and counted when it lands inside b with a
depth within `depth_tolerance` (relative) of b's measured depth there and within
`lateral_tolerance` of b's point there across b's viewing ray (the oracle's 1 cm criterion,
less the component along the ray that sensor noise hides), so that the score estimates the
overlap the oracle measures. The same is done from b to a with the inverse pose; the score is
the smaller of the two fractions. (When PnP from a's 3D points fails, the pose is the inverse
of PnP from b's.)
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pixelloop_bench.loops.features import BASE_WIDTH
from pixelloop_bench.loops.geometry import consistent_depth_fraction, unit_rays, valid_depth
from pixelloop_bench.sim.camera import Intrinsics


@dataclass(frozen=True)
class CheckParams:
    ratio: float = 0.9  # Lowe's ratio test
    min_inliers: int = 8  # PnP inliers for a pose to count
    reprojection_px: float = 2.0  # RANSAC threshold at 160 px width, scaled with the image
    ransac_iterations: int = 200  # RANSAC draws
    depth_tolerance: float = 0.02  # relative depth agreement (noise is ~1 % at 4 m)
    lateral_tolerance: float = 0.01  # metres across the viewing ray (the oracle's 1 cm); 0: off
    min_depth: float = 0.2  # metres: depths used
    max_depth: float = 8.0  # metres: depths used

    def __post_init__(self) -> None:
        if not 0 < self.ratio <= 1:
            raise ValueError(f"ratio must be in (0, 1], got {self.ratio}")
        if self.min_inliers < 4 or self.ransac_iterations < 1:
            raise ValueError(f"need min_inliers >= 4 and ransac_iterations >= 1: {self}")
        if self.lateral_tolerance < 0:
            raise ValueError(f"lateral_tolerance must be >= 0, got {self.lateral_tolerance}")
        if self.reprojection_px <= 0 or self.depth_tolerance <= 0:
            raise ValueError(f"reprojection_px and depth_tolerance must be > 0: {self}")
        if not 0 <= self.min_depth < self.max_depth:
            raise ValueError(f"need 0 <= min_depth < max_depth: {self}")


@dataclass(frozen=True)
class FrameFeatures:
    """What the check needs of one frame: keypoints, descriptors, sensor depth."""

    keypoints: np.ndarray  # (K, 2) float32 (u, v)
    descriptors: np.ndarray  # (K, 128) float32 RootSIFT
    depth: np.ndarray  # (H, W) float32 sensor depth, 0 where invalid
    valid: np.ndarray  # (H, W) bool
    sample: np.ndarray  # (H, W) bool: the valid pixels the dense check reprojects


@dataclass(frozen=True)
class CheckResult:
    score: float  # min of the two fractions, 0 when a pose could not be found
    fractions: tuple[float, float]
    inliers: tuple[int, int]


class CovisibilityChecker:
    """Scores candidate pairs of one run (one camera)."""

    def __init__(self, intr: Intrinsics, params: CheckParams | None = None) -> None:
        self.intr = intr
        self.params = params or CheckParams()
        self.rays = unit_rays(intr)
        self.K = intr.K

    def frame(self, keypoints: np.ndarray, descriptors: np.ndarray, depth: np.ndarray):
        """FrameFeatures from a frame's keypoints and sensor depth (nan = no return). Above
        160 px width the dense check samples every s-th pixel (s = width / 160) each way: the
        covisible fraction is the same estimate at the cost of the 160 px check."""
        p = self.params
        valid = valid_depth(depth, p.min_depth, p.max_depth)
        s = max(1, round(self.intr.width / BASE_WIDTH))
        sample = np.zeros_like(valid)
        sample[::s, ::s] = valid[::s, ::s]
        return FrameFeatures(
            keypoints, descriptors, np.where(valid, depth, 0).astype(np.float32), valid, sample
        )

    def matches(self, a: FrameFeatures, b: FrameFeatures) -> np.ndarray:
        """(M, 2) indices (into a, into b) of mutual nearest neighbours passing the ratio
        test. RootSIFT vectors have unit length, so one matrix product gives every distance
        (OpenCV's gemm: numpy's threaded BLAS stalls on these small products under load)."""
        if len(a.descriptors) < 2 or len(b.descriptors) < 2:
            return np.zeros((0, 2), np.int64)
        sim = cv2.gemm(a.descriptors, b.descriptors, 1.0, None, 0.0, flags=cv2.GEMM_2_T)
        dist = np.sqrt(np.maximum(2.0 - 2.0 * sim, 0.0))
        two = np.argpartition(dist, 1, axis=1)[:, :2]
        d2 = np.take_along_axis(dist, two, axis=1)
        order = np.argsort(d2, axis=1)
        best = np.take_along_axis(two, order[:, :1], axis=1)[:, 0]
        d_best, d_second = np.sort(d2, axis=1).T
        rows = np.arange(len(best))
        mutual = np.argmin(dist, axis=0)[best] == rows
        ok = mutual & (d_best < self.params.ratio * d_second)
        return np.stack([rows[ok], best[ok]], axis=1).astype(np.int64)

    def pose(
        self, a: FrameFeatures, b: FrameFeatures, pairs: np.ndarray
    ) -> tuple[np.ndarray | None, int]:
        """4x4 transform from a's camera to b's by PnP on a's 3D and b's 2D points."""
        p = self.params
        if len(pairs) < p.min_inliers:
            return None, 0
        uv = a.keypoints[pairs[:, 0]]
        ui = np.clip(np.rint(uv[:, 0]).astype(np.intp), 0, self.intr.width - 1)
        vi = np.clip(np.rint(uv[:, 1]).astype(np.intp), 0, self.intr.height - 1)
        ok = a.valid[vi, ui]
        if ok.sum() < p.min_inliers:
            return None, 0
        z = a.depth[vi, ui][ok]
        obj = np.stack(
            [
                (uv[ok, 0] - self.intr.cx) / self.intr.fx * z,
                (uv[ok, 1] - self.intr.cy) / self.intr.fy * z,
                z,
            ],
            axis=1,
        ).astype(np.float64)
        img = b.keypoints[pairs[ok, 1]].astype(np.float64)
        cv2.setRNGSeed(0)  # RANSAC draws from OpenCV's global RNG: make each call repeatable
        found, rvec, tvec, inliers = cv2.solvePnPRansac(
            obj,
            img,
            self.K,
            None,
            iterationsCount=p.ransac_iterations,
            reprojectionError=p.reprojection_px * self.intr.width / BASE_WIDTH,
            confidence=0.999,
            flags=cv2.SOLVEPNP_AP3P,  # 4-point minimal sets: fewer draws at low inlier ratios
        )
        n = 0 if inliers is None else len(inliers)
        if not found or n < p.min_inliers:
            return None, n
        t = np.eye(4)
        t[:3, :3] = cv2.Rodrigues(rvec)[0]
        t[:3, 3] = tvec.ravel()
        return t, n

    def check(self, a: FrameFeatures, b: FrameFeatures) -> CheckResult:
        """Score a pair: one relative pose (`best_pose`), then the dense check both ways."""
        t_ab, inliers = self.best_pose(a, b)
        if t_ab is None:
            return CheckResult(0.0, (0.0, 0.0), inliers)
        score, fracs = self.dense_score(a, b, t_ab)
        return CheckResult(score, fracs, inliers)

    def best_pose(
        self, a: FrameFeatures, b: FrameFeatures
    ) -> tuple[np.ndarray | None, tuple[int, int]]:
        """a-to-b transform by PnP with a's 3D points, else the inverse of b's (or None), and
        the inliers of the two tries."""
        pairs = self.matches(a, b)
        t_ab, n_ab = self.pose(a, b, pairs)
        if t_ab is not None:
            return t_ab, (n_ab, 0)
        t_ba, n_ba = self.pose(b, a, pairs[:, ::-1])  # b's depth may be valid where a's is not
        return (None if t_ba is None else np.linalg.inv(t_ba)), (n_ab, n_ba)

    def dense_score(
        self, a: FrameFeatures, b: FrameFeatures, t_ab: np.ndarray
    ) -> tuple[float, tuple[float, float]]:
        """(min fraction, (a in b, b in a)) of depth-consistent reprojected pixels."""
        fracs = tuple(
            consistent_depth_fraction(
                src.depth,
                dst.depth,
                src.sample,
                dst.valid,
                self.rays,
                t,
                self.intr,
                self.params.depth_tolerance,
                self.params.lateral_tolerance or None,
            )
            for src, dst, t in ((a, b, t_ab), (b, a, np.linalg.inv(t_ab)))
        )
        return min(fracs), (fracs[0], fracs[1])

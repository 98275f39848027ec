"""A classical RGB-D matcher: SIFT (or ORB) keypoints, Lowe ratio test, mutual nearest
neighbours, geometric verification with the intrinsics and the sensor depth, and a
densification by optical flow seeded from the verified relative pose.

It reads only what a robot has: RGB, sensor depth and intrinsics (never `pose` or `gt_depth`).

Verification ("pnp", the default): matches whose pixel a has sensor depth make a 3D-2D problem;
PnP with PROSAC sampling and MAGSAC scoring finds the relative pose of b, refined on its
inliers. A match is kept when it reprojects within `reproj_px` (on the rounded output pixels)
in every image where it has depth: a -> b with a's depth, and b -> a with b's depth, which also
rejects matches occluded in one view. "planar" finds that pose among the turns and horizontal
moves fixed by pairs of matches with depth in both views (`planar_pose`: the robot's camera
moves on a plane), which holds at the low inlier ratios of wide baselines; the same check
follows. "essential" needs no depth (MAGSAC on the essential
matrix) but only checks the epipolar line; "none" keeps every descriptor match.

Densification (`flow_densify`): textured pixels of a with sensor depth are predicted in b from
the pose and their depth and tracked there by Lucas-Kanade.

With a prior pose (`verify_features(..., prior=)`), keypoints of a with depth are also matched
among b's keypoints near where the prior puts them (`guided_matching`).

Confidence: a keypoint match gets the ratio-test margin 1 - d1/d2 (d1, d2 the descriptor
distances to the nearest and second-nearest neighbour in b): near 0 for a match that only just
passes, 1 for an unambiguous one. A densified match has no second neighbour; it gets
`densify_confidence * (1 - e)`, e the larger of its forward-backward and geometric errors, each
relative to its limit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from pixelloop_bench.perception.descriptor_matching import (
    nearest_matches,
    root_sift,
    similarities,
    unpack_bits,
)
from pixelloop_bench.perception.flow_densify import flow_matches
from pixelloop_bench.perception.guided_matching import guided_matches, predicted_pixels
from pixelloop_bench.perception.pixel_geometry import (
    inside,
    lift,
    reprojection_error,
    sample_depth,
)
from pixelloop_bench.perception.planar_pose import best_planar_pose
from pixelloop_bench.perception.types import Matches, View
from pixelloop_bench.sim.camera import Intrinsics


def _later(default: object) -> object:
    """A setting added after maps were cached: in map keys only when changed (topo.store)."""
    return field(default=default, metadata={"keyed_if_set": True})


@dataclass(frozen=True)
class ClassicalParams:
    """Settings of `ClassicalMatcher`; defaults tuned on the validation scene val_0."""

    detector: str = "sift"  # "sift" or "orb"
    max_features: int = 1000  # per image (strongest first)
    upscale: float = 1.5  # detect on an image this much larger (finer keypoints) ...
    upscale_below: int = 200  # ... when it is narrower than this (160x120: yes; 320x240: no)
    clahe_clip: float = 2.0  # CLAHE on the grey image before detection, 0 = off
    clahe_tiles: int = 4
    sift_contrast: float = 0.02  # OpenCV's default is 0.04; lower finds more on flat walls
    sift_edge: float = 10.0
    sift_sigma: float = 1.6
    orb_fast: int = 10
    ratio: float = 0.95  # Lowe ratio test; loose, the geometric check does the filtering
    mutual: bool = True  # a must be b's nearest neighbour too
    # also each keypoint's second-nearest neighbour (confidence 0): at wide baselines the
    # right match is often second; only the geometric check can tell
    second: bool = _later(False)
    # with a prior pose (`verify_features(..., prior=)`), also match each keypoint of a with
    # depth among b's keypoints within `guided_px` of where the prior puts it
    # (`guided_matching`), ratio test `guided_ratio` among those
    guided_px: float = _later(8.0)
    guided_ratio: float = _later(0.85)
    geometry: str = "pnp"  # "pnp" (needs sensor depth), "planar", "essential" or "none"
    pnp_ransac: str = "usac"  # "usac" (PROSAC + MAGSAC), or plain RANSAC: "epnp", "ap3p"
    ransac_iters: int = 300
    ransac_px: float = 1.5  # RANSAC inlier threshold
    reproj_px: float = 1.5  # final check of each match, on the rounded output pixels
    # "planar": every pair of the most distinctive `planar_candidates` matches, first among
    # the best 16, then 48, ... until a pose has `planar_enough` inliers; a match may change
    # height by `planar_height_tol` metres plus `planar_height_rel` of its depth
    planar_candidates: int = _later(120)
    planar_stages: tuple[int, ...] = _later((16, 48))
    planar_enough: int = _later(30)
    planar_height_tol: float = _later(0.03)
    planar_height_rel: float = _later(0.02)
    min_inliers: int = 8  # fewer verified keypoint matches: no matches at all
    require_depth: bool = False  # keep only keypoint matches with sensor depth at pixel a
    densify: bool = True
    densify_min_inliers: int = 12  # pose inliers needed to densify
    densify_stride: int = 1  # grid step of the tracked pixels of a
    densify_min_eig: float = 1e-3  # texture to track (smallest structure-tensor eigenvalue,
    # 3x3 blocks, grey in [0, 1]): LK is ill-conditioned on flat patches
    densify_max_points: int = 2000  # the most textured pixels first (about 250 matches per
    # adjacent pair at 160x120, the density of the paper's matcher scaled by pixel count)
    densify_confidence: float = 0.5
    lk_window: int = 7
    lk_levels: int = 1
    lk_iters: int = 10
    fb_px: float = 0.5  # forward-backward tracking error limit
    flow_geo_px: float = 1.0  # track (rounded) must agree with the pose-and-depth prediction
    occlusion_rel: float = 0.05  # b's sensor depth must agree with the predicted depth

    def __post_init__(self) -> None:
        choices = {
            "detector": ("sift", "orb"),
            "geometry": ("pnp", "planar", "essential", "none"),
            "pnp_ransac": ("usac", "epnp", "ap3p"),
        }
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")
        if not 0.0 < self.ratio <= 1.0:
            raise ValueError(f"ratio must be in (0, 1], got {self.ratio}")
        object.__setattr__(self, "planar_stages", tuple(int(k) for k in self.planar_stages))
        if any(k < 2 for k in self.planar_stages) or self.planar_enough < 0:
            raise ValueError("need planar_stages >= 2 each and planar_enough >= 0")
        if self.upscale < 1.0:
            raise ValueError(f"upscale must be >= 1, got {self.upscale}")
        if not 0.0 < self.guided_ratio <= 1.0:
            raise ValueError(f"guided_ratio must be in (0, 1], got {self.guided_ratio}")
        names = ("ransac_px", "reproj_px", "fb_px", "flow_geo_px", "occlusion_rel", "guided_px")
        for name in names:
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in (
            "max_features",
            "ransac_iters",
            "densify_stride",
            "clahe_tiles",
            "planar_candidates",
        ):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.min_inliers < 6 or self.densify_min_inliers < self.min_inliers:
            raise ValueError("need 6 <= min_inliers <= densify_min_inliers (PnP needs 6 points)")
        if not 0.0 < self.densify_confidence <= 1.0:
            raise ValueError(f"densify_confidence must be in (0, 1], got {self.densify_confidence}")
        if self.lk_window < 3 or self.lk_levels < 0 or self.lk_iters < 1:
            raise ValueError("need lk_window >= 3, lk_levels >= 0, lk_iters >= 1")


@dataclass(frozen=True)
class ViewFeatures:
    """What the matcher computes once per view (see `ClassicalMatcher.features`)."""

    keypoints: np.ndarray  # (N, 2) float64 (u, v) in the view's pixels
    descriptors: np.ndarray  # (N, D) float32: unit RootSIFT, or ORB bits as 0/1
    grey: np.ndarray  # (H, W) uint8, for optical flow
    texture: np.ndarray  # (H, W) float32 smallest eigenvalue of the gradient structure tensor


@dataclass(frozen=True)
class RelativePose:
    """x_b = R x_a + t for points in the camera frames of a and b, from `inliers` matches."""

    R: np.ndarray  # noqa: N815 - the usual name
    t: np.ndarray
    inliers: int


class ClassicalMatcher:
    """SIFT/ORB + ratio test + mutual check + RGB-D verification + flow densification.

    `match(a, b)` computes both views' features; to match a view against many, compute
    `features(view)` once and call `match_features(fa, fb, a, b)`.
    """

    name = "classical"

    def __init__(self, params: ClassicalParams | None = None, **overrides: object) -> None:
        if params is not None and overrides:
            raise ValueError("give either params or keyword overrides, not both")
        self.params = params or ClassicalParams(**overrides)
        p = self.params
        if p.detector == "sift":
            self._detector = cv2.SIFT_create(
                nfeatures=p.max_features,
                contrastThreshold=p.sift_contrast,
                edgeThreshold=p.sift_edge,
                sigma=p.sift_sigma,
            )
        else:
            self._detector = cv2.ORB_create(
                nfeatures=p.max_features, fastThreshold=p.orb_fast, edgeThreshold=15, patchSize=15
            )
        tiles = (p.clahe_tiles, p.clahe_tiles)
        self._clahe = cv2.createCLAHE(p.clahe_clip, tiles) if p.clahe_clip > 0 else None

    def __repr__(self) -> str:
        return f"ClassicalMatcher({self.params})"

    def keypoints(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Keypoints (N, 2) in the image's pixels and the detector's own descriptors (SIFT's
        whole-numbered floats, ORB's packed bits): the expensive part of `features`, which
        `agents/map_keypoints` keeps on disk for the map frames."""
        grey = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY)
        img = self._clahe.apply(grey) if self._clahe is not None else grey
        scale = self.params.upscale if grey.shape[1] < self.params.upscale_below else 1.0
        if scale != 1.0:
            img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR)
        kps, desc = self._detector.detectAndCompute(img, None)
        if desc is None or not kps:
            width = 128 if self.params.detector == "sift" else 32
            dtype = np.float32 if self.params.detector == "sift" else np.uint8
            return np.zeros((0, 2)), np.zeros((0, width), dtype)
        return (np.array([k.pt for k in kps]) + 0.5) / scale - 0.5, desc  # resize aligns centres

    def features(
        self, view: View, keypoints: tuple[np.ndarray, np.ndarray] | None = None
    ) -> ViewFeatures:
        """Keypoints, descriptors and flow inputs of one view; depends on its RGB only.
        `keypoints`: what `keypoints(view.rgb)` gives (its values; SIFT's may be bytes), when
        it was computed before."""
        pts, desc = self.keypoints(view.rgb) if keypoints is None else keypoints
        desc = root_sift(desc) if self.params.detector == "sift" else unpack_bits(desc)
        grey = cv2.cvtColor(np.ascontiguousarray(view.rgb), cv2.COLOR_RGB2GRAY)
        texture = cv2.cornerMinEigenVal(grey.astype(np.float32) / 255.0, 3, 3)
        return ViewFeatures(pts, desc, grey, texture)

    def match(self, a: View, b: View) -> Matches:
        """Pixel correspondences between views a and b."""
        return self.match_features(self.features(a), self.features(b), a, b)

    def match_features(self, fa: ViewFeatures, fb: ViewFeatures, a: View, b: View) -> Matches:
        """Matches from precomputed features; the views give sensor depth and intrinsics."""
        verified = self._verified_parts(fa, fb, a, b)
        if verified is None:
            return Matches.empty()
        parts, pose = [verified[:3]], verified[3]
        if self._densifies(pose):
            parts.append(self._densify(fa, fb, a, b, pose))
        return _unique_of(parts, a.intrinsics.width)

    def verify_features(
        self,
        fa: ViewFeatures,
        fb: ViewFeatures,
        a: View,
        b: View,
        prior: RelativePose | None = None,
    ) -> tuple[Matches, RelativePose | None]:
        """The verified keypoint matches (no densification) and the relative pose that
        verified them, so that a chosen pair can be densified later without matching it
        again (`densify_verified`). With a `prior` pose of b from a, the keypoint matches
        found where it predicts (`guided_matching`) are verified too."""
        verified = self._verified_parts(fa, fb, a, b, prior)
        if verified is None:
            return Matches.empty(), None
        return _unique(*verified[:3], a.intrinsics.width), verified[3]

    def densify_verified(
        self,
        sparse: Matches,
        pose: RelativePose | None,
        fa: ViewFeatures,
        fb: ViewFeatures,
        a: View,
        b: View,
    ) -> Matches:
        """`verify_features`' matches with this matcher's densification from their pose
        added: what `match_features` returns, without the second descriptor search and
        RANSAC."""
        if not self._densifies(pose):
            return sparse
        sparse_part = (sparse.pixels_a, sparse.pixels_b, sparse.confidence)
        return _unique_of([sparse_part, self._densify(fa, fb, a, b, pose)], a.intrinsics.width)

    def _densify(
        self, fa: ViewFeatures, fb: ViewFeatures, a: View, b: View, pose: RelativePose
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return flow_matches(fa.grey, fb.grey, fa.texture, a, b, pose.R, pose.t, self.params)

    def _densifies(self, pose: RelativePose | None) -> bool:
        p = self.params
        return p.densify and pose is not None and pose.inliers >= p.densify_min_inliers

    def _verified_parts(
        self,
        fa: ViewFeatures,
        fb: ViewFeatures,
        a: View,
        b: View,
        prior: RelativePose | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, RelativePose | None] | None:
        """Verified keypoint matches (pixels a, pixels b, confidence) and their pose (None
        when the geometry check has none), or None when fewer than `min_inliers` survive."""
        ia, ib, conf = self._candidate_matches(fa, fb, a, prior)
        p = self.params
        intr = a.intrinsics
        xa, xb = fa.keypoints[ia], fb.keypoints[ib]
        # output pixels are integers: move pixel b by a's rounding (locally a translation)
        ra = np.round(xa)
        xb = xb + (ra - xa)
        rb = np.round(xb)
        ok = inside(ra, intr) & inside(rb, intr)
        ra, rb, xb, conf = ra[ok], rb[ok], xb[ok], conf[ok]
        if len(ra) < p.min_inliers:
            return None
        pose = None
        if p.geometry in ("pnp", "planar"):
            keep, pose = self._verify_pnp(ra, rb, xb, conf, a, b)
        elif p.geometry == "essential":
            keep = _verify_essential(ra, xb, intr, p.ransac_px)
        else:
            keep = np.ones(len(ra), bool)
        if p.require_depth:
            keep &= np.isfinite(sample_depth(a.depth, ra))
        if keep.sum() < p.min_inliers:
            return None
        return ra[keep].astype(np.int32), rb[keep].astype(np.int32), conf[keep], pose

    def _candidate_matches(
        self, fa: ViewFeatures, fb: ViewFeatures, a: View, prior: RelativePose | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Descriptor matches to verify (indices into a and b, confidence): nearest
        neighbours, and with a prior pose those found where it predicts (each pair once, at
        its higher confidence)."""
        p = self.params
        if len(fa.descriptors) < 2 or len(fb.descriptors) < 2:
            return nearest_matches(fa.descriptors, fb.descriptors, p.ratio, p.mutual)
        sim, unit = similarities(fa.descriptors, fb.descriptors)
        guided = None
        if prior is not None:
            rows, uv = predicted_pixels(fa.keypoints, a.depth, prior.R, prior.t, a.intrinsics)
            ceiling = np.sqrt(2.0) if unit else float(fa.descriptors.shape[1])
            guided = guided_matches(
                sim, rows, uv, fb.keypoints, p.guided_px, p.guided_ratio, unit, ceiling
            )
        found = nearest_matches(
            fa.descriptors, fb.descriptors, p.ratio, p.mutual, p.second, sim=sim
        )
        if guided is None or len(guided[0]) == 0:
            return found
        ia, ib, conf = (np.concatenate(x) for x in zip(found, guided, strict=True))
        order = np.argsort(-conf, kind="stable")
        _, first = np.unique(ia[order] * len(fb.descriptors) + ib[order], return_index=True)
        keep = order[np.sort(first)]
        return ia[keep], ib[keep], conf[keep]

    def _verify_pnp(
        self,
        ra: np.ndarray,
        rb: np.ndarray,
        xb: np.ndarray,
        conf: np.ndarray,
        a: View,
        b: View,
    ) -> tuple[np.ndarray, RelativePose | None]:
        """Which matches agree with the relative pose found by PnP (or, with "planar", by the
        planar pair search), and that pose."""
        p = self.params
        intr = a.intrinsics
        nothing = np.zeros(len(ra), bool)
        za = sample_depth(a.depth, ra)
        has = np.isfinite(za)
        if has.sum() < p.min_inliers:
            return nothing, None
        obj, img = lift(ra[has], za[has], intr), xb[has]
        zb = sample_depth(b.depth, rb)
        if p.geometry == "planar":
            both = has & np.isfinite(zb)
            obj_b = lift(rb[both], zb[both], intr)
            ok, rvec, tvec, inl = self._planar_pose(obj, img, obj_b, both[has], conf[has], intr)
        else:
            ok, rvec, tvec, inl = self._pnp_ransac(obj, img, conf[has], intr.K)
        if not ok or inl is None or len(inl) < p.min_inliers:
            return nothing, None
        inl = inl.ravel()
        rvec, tvec = cv2.solvePnPRefineLM(obj[inl], img[inl], intr.K, None, rvec, tvec)
        R = cv2.Rodrigues(rvec)[0]  # noqa: N806
        t = tvec.ravel()
        err_ab = reprojection_error(lift(ra, za, intr), R, t, rb, intr)
        err_ba = reprojection_error(lift(rb, zb, intr), R.T, -R.T @ t, ra, intr)
        # checked a -> b where a has depth and b -> a where b has depth (nan error: rejected)
        has_b = np.isfinite(zb)
        keep = (has | has_b) & (~has | (err_ab <= p.reproj_px)) & (~has_b | (err_ba <= p.reproj_px))
        return keep, RelativePose(R, t, int(keep.sum()))

    def _pnp_ransac(
        self,
        obj: np.ndarray,
        img: np.ndarray,
        conf: np.ndarray,
        K: np.ndarray,  # noqa: N803
    ) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray | None]:
        p = self.params
        if p.pnp_ransac != "usac":
            flags = {"epnp": cv2.SOLVEPNP_EPNP, "ap3p": cv2.SOLVEPNP_AP3P}[p.pnp_ransac]
            return cv2.solvePnPRansac(
                obj,
                img,
                K,
                None,
                iterationsCount=p.ransac_iters,
                reprojectionError=p.ransac_px,
                confidence=0.9999,
                flags=flags,
            )
        order = np.argsort(-conf, kind="stable")  # PROSAC draws the most distinctive first
        usac = cv2.UsacParams()
        usac.threshold = p.ransac_px
        usac.confidence = 0.9999
        usac.maxIterations = p.ransac_iters
        usac.sampler = cv2.SAMPLING_PROSAC
        usac.score = cv2.SCORE_METHOD_MAGSAC
        usac.loMethod = cv2.LOCAL_OPTIM_INNER_LO
        ok, _, rvec, tvec, inl = cv2.solvePnPRansac(obj[order], img[order], K, None, params=usac)
        return ok, rvec, tvec, None if inl is None else order[inl.ravel()]

    def _planar_pose(
        self,
        obj: np.ndarray,
        img: np.ndarray,
        obj_b: np.ndarray,
        both: np.ndarray,
        conf: np.ndarray,
        intr: Intrinsics,
    ) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray | None]:
        """`_pnp_ransac`'s result from the best planar pair hypothesis (see `planar_pose`):
        `obj`, `img` the 3D-2D matches, `obj_b` the 3D points in b of those with depth in
        both views (`both`), tried in order of confidence."""
        p = self.params
        order = np.argsort(-conf[both], kind="stable")[: p.planar_candidates]
        found = best_planar_pose(
            obj[both][order],
            obj_b[order],
            obj,
            img,
            intr.K,
            p.ransac_px,
            p.planar_height_tol,
            p.planar_height_rel,
            tuple(p.planar_stages),
            p.planar_enough,
        )
        if found is None:
            return False, np.zeros(3), np.zeros(3), None
        R, t, _ = found  # noqa: N806
        inl = np.flatnonzero(reprojection_error(obj, R, t, img, intr) <= p.ransac_px)
        return True, cv2.Rodrigues(R)[0], t.reshape(3, 1), inl


def _verify_essential(xa: np.ndarray, xb: np.ndarray, intr: Intrinsics, px: float) -> np.ndarray:
    """Inliers of an essential matrix found by MAGSAC."""
    E, mask = cv2.findEssentialMat(  # noqa: N806
        xa, xb, intr.K, method=cv2.USAC_MAGSAC, prob=0.9999, threshold=px
    )
    if E is None or mask is None:
        return np.zeros(len(xa), bool)
    return mask.ravel().astype(bool)


def _unique_of(parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]], width: int) -> Matches:
    """`_unique` of several (pixels a, pixels b, confidence) parts joined."""
    return _unique(*(np.concatenate(x) for x in zip(*parts, strict=True)), width)


def _unique(pa: np.ndarray, pb: np.ndarray, conf: np.ndarray, width: int) -> Matches:
    """At most one match per pixel in each image, the most confident one."""
    order = np.argsort(-conf, kind="stable")
    pa, pb, conf = pa[order], pb[order], conf[order]
    for side in (0, 1):
        pix = pa if side == 0 else pb
        _, first = np.unique(pix[:, 1].astype(np.int64) * width + pix[:, 0], return_index=True)
        first = np.sort(first)  # keep the confidence order
        pa, pb, conf = pa[first], pb[first], conf[first]
    return Matches(pa.astype(np.int32), pb.astype(np.int32), conf.astype(np.float32))

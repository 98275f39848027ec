"""The `detected` loop source: loop closures from what a real robot has (RGB, sensor depth,
intrinsics), with no poses, no rendered depth and no instance ids.

It is an honest classical equivalent of the paper's SeqVLAD + UFM pipeline, named for what it
is: "seq-VLAD (dense RootSIFT, 5 frames, 64 words) + PnP-dense-covisibility + RGB-D odometry
(gaps <= 8)".

1. Place recognition (`sequence_vlad`): a VLAD vector per frame pooling the dense RootSIFT of
   the `window` frames centred on it, over a vocabulary learned on the validation and train
   scenes only (`vocabulary`). Pairs with cosine similarity >= `similarity_threshold` and
   more than `exclusion_radius` frames apart are candidates (at most `max_candidates`, most
   similar first).
2. Verification (`covisibility_check`): PnP-RANSAC on matched keypoints with sensor depth,
   then a dense reprojection check both ways (depth within `depth_tolerance`, and within
   `lateral_tolerance` across the viewing ray, so that the score estimates the oracle's
   overlap); the score is the smaller covisible fraction and a loop needs score >
   `covisibility_threshold`. Pairs at most `odometry_gap` frames apart
   are verified too, also with the pose chained from consecutive frames (`odometry`): direct
   matching fails at the wide baselines of a turn, and the frame order is something a robot
   knows.
3. Selection (`suppression.select_loops`): best score first, at most `max_per_image` loops per
   frame, none within +-`suppression_radius` frames of a kept one on both sides.

Structurally blind to ground truth: `detect` builds `View`s with `ground_truth=False` and
`detect_views` refuses any view that carries a pose or rendered depth. A learned detector
(a SeqVLAD network, a dense matcher) fits the same interface: a class with `name`,
`cacheable`, `describe()` and `detect(run)`, working from such views (see `base`).
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from pixelloop_bench.loops.covisibility_check import (
    CheckParams,
    CovisibilityChecker,
    FrameFeatures,
)
from pixelloop_bench.loops.features import DenseSift, SiftKeypoints, to_gray
from pixelloop_bench.loops.odometry import odometry_scores
from pixelloop_bench.loops.pairs import LoopPairs
from pixelloop_bench.loops.sequence_vlad import (
    frame_residuals,
    sequence_descriptors,
    similarity_candidates,
)
from pixelloop_bench.loops.suppression import select_loops
from pixelloop_bench.loops.vocabulary import Vocabulary, load_vocabulary
from pixelloop_bench.mapping.maprun import MapRun
from pixelloop_bench.perception.types import View
from pixelloop_bench.perception.views import map_view
from pixelloop_bench.sim.camera import Intrinsics

# Chosen on val_0 only with `tuning.tune_thresholds` (noisy depth, 160x120): the highest recall
# of the oracle's loops at precision >= 0.9 (val_0: precision 0.93, recall 0.64, 43 pairs).
SIMILARITY_THRESHOLD = 0.3
COVISIBILITY_THRESHOLD = 0.1


@dataclass(frozen=True)
class DetectedParams:
    """Knobs of the detector (all recorded in the sidecar and the cache key)."""

    similarity_threshold: float = SIMILARITY_THRESHOLD  # sequence-descriptor cosine to verify
    covisibility_threshold: float = COVISIBILITY_THRESHOLD  # covisible share kept, both ways
    window: int = 5  # frames pooled into one sequence descriptor (odd)
    exclusion_radius: int = 3  # candidates need |i - j| > exclusion_radius
    suppression_radius: int = 3  # frames: no two loops this near each other
    max_per_image: int = 3  # loops per frame at most
    max_candidates: int = 1500  # most similar candidates verified per run
    odometry_gap: int = 8  # also verify j - i <= odometry_gap by chained odometry (0: off)
    depth: str = "noisy"  # sensor-depth model (perception registry name)
    max_keypoints: int = 800  # SIFT keypoints per frame
    contrast_threshold: float = 0.01  # SIFT contrast threshold
    ratio: float = 0.9  # nearest-neighbour ratio test
    min_inliers: int = 8  # RANSAC inliers to accept a pair
    reprojection_px: float = 2.0  # RANSAC inlier threshold
    ransac_iterations: int = 200  # RANSAC draws
    depth_tolerance: float = 0.02  # relative depth agreement of a point
    lateral_tolerance: float = 0.01  # the oracle's 1 cm, across the viewing ray
    min_depth: float = 0.2  # metres: depths used
    max_depth: float = 8.0  # metres: depths used

    def __post_init__(self) -> None:
        if not -1.0 <= self.similarity_threshold <= 1.0:
            raise ValueError(f"similarity_threshold must be in [-1, 1]: {self}")
        if not 0.0 <= self.covisibility_threshold < 1.0:
            raise ValueError(f"covisibility_threshold must be in [0, 1): {self}")
        if self.window < 1 or self.window % 2 == 0:
            raise ValueError(f"window must be an odd number >= 1, got {self.window}")
        if self.exclusion_radius < 0 or self.suppression_radius < 0:
            raise ValueError(f"exclusion_radius and suppression_radius must be >= 0: {self}")
        if self.odometry_gap < 0:
            raise ValueError(f"odometry_gap must be >= 0, got {self.odometry_gap}")
        if self.max_keypoints < 1 or self.contrast_threshold <= 0:
            raise ValueError(f"need max_keypoints >= 1 and contrast_threshold > 0: {self}")
        if self.max_per_image < 1 or self.max_candidates < 1:
            raise ValueError(f"max_per_image and max_candidates must be >= 1: {self}")
        self.check_params()  # validates the verification fields

    def check_params(self) -> CheckParams:
        names = {f.name for f in fields(CheckParams)}
        return CheckParams(**{k: v for k, v in asdict(self).items() if k in names})


@dataclass
class RunFeatures:
    """Per-frame features of a run, as the detector computes them from views."""

    intrinsics: Intrinsics
    frames: list[FrameFeatures]  # keypoints, descriptors, sensor depth
    residuals: np.ndarray  # (N, K, 128) VLAD residual sums per frame
    seconds: float


def extract_features(
    views: Iterable[View], vocabulary: Vocabulary, params: DetectedParams
) -> RunFeatures:
    """Features of every view; refuses views that carry ground truth."""
    t0 = time.perf_counter()
    dense = DenseSift(vocabulary.dense)
    keypoints = SiftKeypoints(params.max_keypoints, params.contrast_threshold)
    checker: CovisibilityChecker | None = None
    frames, residuals = [], []
    for k, view in enumerate(views):
        if view.pose is not None or view.gt_depth is not None:
            raise ValueError(
                f"view {k} ({view.frame_id}) carries ground truth; the detector must be given "
                "views built with ground_truth=False"
            )
        if checker is None:
            checker = CovisibilityChecker(view.intrinsics, params.check_params())
        gray = to_gray(view.rgb)
        frames.append(checker.frame(*keypoints(gray), view.depth))
        residuals.append(frame_residuals(dense(gray), vocabulary.words))
    if checker is None:
        raise ValueError("no views to detect loops in")
    return RunFeatures(
        checker.intr, frames, np.stack(residuals), round(time.perf_counter() - t0, 3)
    )


def verify_candidates(
    feats: RunFeatures,
    params: DetectedParams,
    memo: dict | None = None,
) -> tuple[np.ndarray, np.ndarray, dict]:
    """(candidates (M, 2), check scores (M,), stats): the place-recognition candidates and
    the near-sequential pairs, each scored by the dense check (the better of the direct and
    the odometry pose). `memo` reuses check results across calls (tuning); it is valid only
    for the same check parameters."""
    t0 = time.perf_counter()
    desc = sequence_descriptors(feats.residuals, params.window)
    cand, _ = similarity_candidates(desc, params.similarity_threshold, params.exclusion_radius)
    cand = cand[: params.max_candidates]
    checker = CovisibilityChecker(feats.intrinsics, params.check_params())
    memo = {} if memo is None else memo
    direct = memo.setdefault("direct", {})
    scores: dict[tuple[int, int], float] = {}
    for i, j in cand.tolist():
        if (i, j) not in direct:
            direct[(i, j)] = checker.check(feats.frames[i], feats.frames[j]).score
        scores[(i, j)] = direct[(i, j)]
    n_similar = len(scores)
    if params.odometry_gap > params.exclusion_radius:
        key = ("odometry", params.exclusion_radius, params.odometry_gap)
        if key not in memo:
            memo[key] = odometry_scores(
                feats.frames, checker, params.exclusion_radius, params.odometry_gap
            )
        for (i, j), s in zip(memo[key][0].tolist(), memo[key][1], strict=True):
            scores[(i, j)] = max(scores.get((i, j), 0.0), float(s))
    pairs = np.asarray(list(scores), np.int64).reshape(-1, 2)
    values = np.asarray(list(scores.values()), np.float64)
    stats = {
        "similar_candidates": n_similar,
        "candidates": int(len(pairs)),
        "verify_seconds": round(time.perf_counter() - t0, 3),
    }
    return pairs, values, stats


def select_detected(
    cand: np.ndarray, scores: np.ndarray, params: DetectedParams
) -> tuple[np.ndarray, np.ndarray]:
    """Verified loops after the covisibility threshold, suppression and the per-image cap,
    sorted by (i, j)."""
    ok = scores > params.covisibility_threshold
    cand, scores = cand[ok], scores[ok]
    keep = select_loops(cand, scores, params.suppression_radius, params.max_per_image)
    keep = keep[np.lexsort((cand[keep, 1], cand[keep, 0]))]
    return cand[keep], scores[keep]


class DetectedLoops:
    """The detected loop source (see the module docstring)."""

    name = "detected"
    cacheable = True

    def __init__(
        self, params: DetectedParams | None = None, vocabulary: str | Path | None = None
    ) -> None:
        self.params = params or DetectedParams()
        self.vocabulary = load_vocabulary(vocabulary)

    @property
    def label(self) -> str:
        p = self.params
        label = (
            f"seq-VLAD (dense RootSIFT, {p.window} frames, {self.vocabulary.size} words)"
            " + PnP-dense-covisibility"
        )
        if p.odometry_gap > p.exclusion_radius:
            label += f" + RGB-D odometry (gaps <= {p.odometry_gap})"
        return label

    def describe(self) -> dict:
        return {
            "name": self.name,
            "label": self.label,
            "vocabulary": self.vocabulary.digest,
            **asdict(self.params),
        }

    def detect(self, run: MapRun) -> LoopPairs:
        from pixelloop_bench.perception.registry import get_depth_model

        depth_model = get_depth_model(self.params.depth)
        views = (map_view(run, i, depth_model, ground_truth=False) for i in range(len(run)))
        return self.detect_views(views, run.key)

    def detect_views(self, views: Iterable[View], run_key: str = "") -> LoopPairs:
        """Loops among `views` (frames of one run, in order), from RGB and sensor depth."""
        t0 = time.perf_counter()
        feats = extract_features(views, self.vocabulary, self.params)
        cand, scores, stats = verify_candidates(feats, self.params)
        pairs, kept = select_detected(cand, scores, self.params)
        stats.update(
            feature_seconds=feats.seconds,
            seconds=round(time.perf_counter() - t0, 3),
            verified=int((scores > self.params.covisibility_threshold).sum()),
        )
        return LoopPairs(pairs, kept, self.name, self.describe(), run_key, stats)

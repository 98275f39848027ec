"""Threshold tuning of the detector on the validation scene (never a benchmark scene).

Features are computed once and PnP-dense checks memoised per pair, so a grid over the
similarity and covisibility thresholds costs little more than one detection. The chosen
setting is the one with the highest recall of the oracle's loops among those with precision
>= `min_precision` (the 0.9 target), ties going to the higher precision, then the stricter
similarity threshold.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from pixelloop_bench.loops.detected import (
    DetectedLoops,
    DetectedParams,
    RunFeatures,
    extract_features,
    select_detected,
    verify_candidates,
)
from pixelloop_bench.loops.gt_covisibility import GTCovisibility, true_overlap
from pixelloop_bench.loops.quality import MIN_OVERLAP, recalled_pairs
from pixelloop_bench.mapping.maprun import MapRun, load_map_run
from pixelloop_bench.perception.registry import get_depth_model
from pixelloop_bench.perception.views import map_view
from pixelloop_bench.scenes.scene import load_scene
from pixelloop_bench.sim.camera import SensorSettings

VALIDATION_SPLIT = "validation"


@dataclass
class TuneRow:
    similarity_threshold: float
    covisibility_threshold: float
    check: dict
    pairs: int
    precision: float
    recall: float


class _Evaluator:
    def __init__(self, run: MapRun, feats: RunFeatures) -> None:
        self.run = run
        self.feats = feats
        self.oracle = GTCovisibility().detect(run).pairs
        self.memos: dict[tuple, dict] = {}
        self.overlap: dict[tuple[int, int], bool] = {}

    def correct(self, pairs: np.ndarray) -> np.ndarray:
        todo = [tuple(p) for p in pairs.tolist() if tuple(p) not in self.overlap]
        if todo:
            ov = true_overlap(self.run, np.asarray(todo))
            for p, o in zip(todo, ov, strict=True):
                self.overlap[p] = bool((o >= MIN_OVERLAP).all())
        return np.array([self.overlap[tuple(p)] for p in pairs.tolist()], bool)

    def evaluate(self, params: DetectedParams) -> tuple[int, float, float]:
        memo = self.memos.setdefault(tuple(sorted(vars(params.check_params()).items())), {})
        cand, scores, _ = verify_candidates(self.feats, params, memo)
        pairs, _ = select_detected(cand, scores, params)
        ok = self.correct(pairs)
        rec = recalled_pairs(self.oracle, pairs)
        prec = float(ok.mean()) if len(ok) else 1.0
        return len(pairs), prec, float(rec.mean()) if len(rec) else 0.0


def tune_thresholds(
    scene_name: str = "val_0",
    sensor: SensorSettings | None = None,
    depth_name: str = "noisy",
    similarity: tuple[float, ...] = (0.2, 0.25, 0.3, 0.35, 0.4, 0.45),
    covisibility: tuple[float, ...] = (0.06, 0.08, 0.1, 0.12, 0.15, 0.2),
    checks: tuple[dict, ...] = ({},),
    min_precision: float = 0.9,
    cache_dir: str | Path | None = None,
) -> tuple[list[TuneRow], TuneRow]:
    """Every grid setting's (pairs, precision, recall) on a validation scene, and the chosen
    one. `checks` are overrides of the verification parameters (e.g. min_inliers)."""
    scene = load_scene(scene_name, cache_dir)
    if scene.split != VALIDATION_SPLIT:
        raise ValueError(f"tune on a validation scene only; {scene_name} is {scene.split}")
    run = load_map_run(scene, sensor or SensorSettings(160, 120), cache_dir=cache_dir)
    base = DetectedParams(depth=depth_name)
    vocab = DetectedLoops(base).vocabulary
    depth = get_depth_model(depth_name)
    views = (map_view(run, i, depth, ground_truth=False) for i in range(len(run)))
    ev = _Evaluator(run, extract_features(views, vocab, base))
    rows = []
    for check, sim, cov in itertools.product(checks, similarity, covisibility):
        params = replace(base, similarity_threshold=sim, covisibility_threshold=cov, **check)
        n, prec, rec = ev.evaluate(params)
        rows.append(TuneRow(sim, cov, check, n, round(prec, 3), round(rec, 3)))
    ok = [r for r in rows if r.precision >= min_precision] or rows
    best = max(ok, key=lambda r: (r.recall, r.precision, r.similarity_threshold))
    return rows, best


def tuning_markdown(rows: list[TuneRow], best: TuneRow, scene_name: str) -> str:
    lines = [
        f"# Detector thresholds tuned on {scene_name}",
        "",
        f"Chosen: similarity {best.similarity_threshold}, covisibility "
        f"{best.covisibility_threshold}, check {best.check} (precision {best.precision}, "
        f"recall {best.recall}, {best.pairs} pairs).",
        "",
        "| check | similarity | covisibility | pairs | precision | recall |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.check or 'default'} | {r.similarity_threshold} | {r.covisibility_threshold} "
            f"| {r.pairs} | {r.precision} | {r.recall} |"
        )
    return "\n".join(lines) + "\n"

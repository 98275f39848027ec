"""How correct a matcher's correspondences are, judged by ground-truth reprojection.

For a match (pixel a, pixel b) between frames i and j of a mapping run, pixel a is lifted to
3D with the rendered depth and the true pose of frame i, and projected into frame j; the error
is the distance from there to the claimed pixel b. A match is correct within `threshold_px`
(2 px). Matches whose pixel a has no rendered depth cannot be judged: they are left out of the
precision and counted separately.

Pairs: every frame with the next `max_gap` frames ("window", what a map builder links), a
few "loop" pairs: frames far apart along the route that look at the same place again, and
optionally "viewpoint" pairs binned by the distance and heading difference of their cameras
(how far from a map pose a live robot can be and still be matched: the localizer's range).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Sequence
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

from pixelloop_bench.io import atomic_write_text
from pixelloop_bench.mapping.maprun import MapRun, load_map_run
from pixelloop_bench.perception.registry import get_depth_model, get_matcher
from pixelloop_bench.perception.types import DepthModel, Matcher, Matches, uses_ground_truth
from pixelloop_bench.perception.views import map_view
from pixelloop_bench.scenes.scene import load_scene
from pixelloop_bench.sim.camera import Intrinsics, SensorSettings, pose_yaw, project, transform

THRESHOLD_PX = 2.0
SUMMARY_COLUMNS = [
    "scene",
    "kind",
    "pairs",
    "matches_median",
    "matches_mean",
    "empty_pairs",
    "precision",
    "judged",
    "no_gt_depth",
    "ms_median",
    "ms_p90",
]


def reprojection_errors(
    matches: Matches,
    pose_a: np.ndarray,
    pose_b: np.ndarray,
    gt_depth_a: np.ndarray,
    intr: Intrinsics,
) -> np.ndarray:
    """(N,) pixel distance from each pixel a's true image in b to the claimed pixel b; nan where
    pixel a has no rendered depth (or its point lies behind camera b)."""
    if len(matches) == 0:
        return np.zeros(0)
    u, v = matches.pixels_a[:, 0], matches.pixels_a[:, 1]
    z = gt_depth_a[v, u].astype(np.float64)
    z = np.where(np.isfinite(z) & (z > 0), z, np.nan)
    pts = np.stack([(u - intr.cx) / intr.fx * z, (v - intr.cy) / intr.fy * z, z], axis=-1)
    pts_b = transform(np.linalg.inv(pose_b) @ pose_a, pts)
    ub, vb = project(pts_b, intr)
    return np.hypot(ub - matches.pixels_b[:, 0], vb - matches.pixels_b[:, 1])


def window_pairs(n_frames: int, max_gap: int = 3, stride: int = 1) -> list[tuple[int, int]]:
    """(i, i + g) for every `stride`-th frame i and g = 1..max_gap."""
    return [
        (i, i + g)
        for i in range(0, n_frames, stride)
        for g in range(1, max_gap + 1)
        if i + g < n_frames
    ]


def camera_separation(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, N) distances between the camera centres and heading differences in radians."""
    pos = poses[:, :3, 3]
    yaw = np.array([pose_yaw(p) for p in poses])
    dist = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    dyaw = np.abs((yaw[:, None] - yaw[None] + math.pi) % (2 * math.pi) - math.pi)
    return dist, dyaw


def loop_pairs(
    run: MapRun,
    max_pairs: int = 50,
    min_route_distance: float = 5.0,
    max_distance: float = 1.0,
    max_yaw_deg: float = 30.0,
) -> list[tuple[int, int]]:
    """Revisits: frames at least `min_route_distance` apart along the route whose cameras are
    within `max_distance` metres and `max_yaw_deg` of heading; up to `max_pairs`, spread evenly
    over the candidates (deterministic)."""
    dist, dyaw = camera_separation(run.poses)
    route = np.abs(run.arclength[:, None] - run.arclength[None])
    ok = (dist <= max_distance) & (np.degrees(dyaw) <= max_yaw_deg) & (route >= min_route_distance)
    i, j = np.nonzero(np.triu(ok, 1))
    if len(i) > max_pairs:
        keep = np.linspace(0, len(i) - 1, max_pairs).round().astype(int)
        i, j = i[keep], j[keep]
    return [(int(a), int(b)) for a, b in zip(i, j, strict=True)]


def evaluate_pairs(
    matcher: Matcher,
    run: MapRun,
    pairs: Iterable[tuple[int, int]],
    depth_model: DepthModel,
    kind: str = "window",
    threshold_px: float = THRESHOLD_PX,
) -> pd.DataFrame:
    """One row per pair: matches, how many can be judged, how many are correct, time of the
    `match` call in milliseconds (features included: nothing is cached between calls)."""
    gt = uses_ground_truth(matcher)
    view = lru_cache(maxsize=8)(lambda i: map_view(run, i, depth_model, ground_truth=gt))
    gt_depth = lru_cache(maxsize=8)(run.depth)
    rows = []
    for i, j in pairs:
        a, b = view(i), view(j)
        t0 = time.perf_counter()
        m = matcher.match(a, b)
        ms = 1e3 * (time.perf_counter() - t0)
        err = reprojection_errors(m, run.poses[i], run.poses[j], gt_depth(i), run.intrinsics)
        judged = np.isfinite(err)
        rows.append(
            {
                "scene": run.scene_name,
                "kind": kind,
                "i": i,
                "j": j,
                "matches": len(m),
                "judged": int(judged.sum()),
                "correct": int((err[judged] <= threshold_px).sum()),
                "no_gt_depth": int((~judged).sum()),
                "ms": ms,
            }
        )
    return pd.DataFrame(
        rows,
        columns=["scene", "kind", "i", "j", "matches", "judged", "correct", "no_gt_depth", "ms"],
    )


VIEW_DISTANCES = ((0.0, 0.5), (0.5, 1.0), (1.0, 1.5), (1.5, 2.5))  # metres between cameras
VIEW_TURNS = ((0.0, 20.0), (20.0, 40.0), (40.0, 60.0))  # degrees of heading difference


def viewpoint_pairs(
    run: MapRun,
    per_bin: int = 25,
    min_gap: int = 5,
    distances: Sequence[tuple[float, float]] = VIEW_DISTANCES,
    turns_deg: Sequence[tuple[float, float]] = VIEW_TURNS,
) -> dict[str, list[tuple[int, int]]]:
    """Per bin (named "view <d0>-<d1> m <t0>-<t1> deg"): up to `per_bin` frame pairs i < j at
    least `min_gap` frames apart whose camera centres are d0 <= distance < d1 metres apart and whose
    headings differ by t0 <= turn < t1 degrees, spread evenly over the candidates."""
    dist, dyaw = camera_separation(run.poses)
    turn = np.degrees(dyaw)
    n = len(dist)
    apart = np.triu(np.ones((n, n), bool), min_gap)
    bins = {}
    for d0, d1 in distances:
        for t0, t1 in turns_deg:
            ok = apart & (dist >= d0) & (dist < d1) & (turn >= t0) & (turn < t1)
            i, j = np.nonzero(ok)
            if len(i) > per_bin:
                keep = np.linspace(0, len(i) - 1, per_bin).round().astype(int)
                i, j = i[keep], j[keep]
            bins[f"view {d0:g}-{d1:g} m {t0:g}-{t1:g} deg"] = [
                (int(a), int(b)) for a, b in zip(i, j, strict=True)
            ]
    return bins


def summarize(per_pair: pd.DataFrame) -> pd.DataFrame:
    """Rows per (scene, kind) and an overall row per kind (scene "all"): precision over all
    judged matches, median and mean matches per pair, share of pairs without matches, timing."""

    def row(scene: str, kind: str, df: pd.DataFrame) -> dict:
        judged = int(df["judged"].sum())
        return {
            "scene": scene,
            "kind": kind,
            "pairs": len(df),
            "matches_median": float(df["matches"].median()),
            "matches_mean": float(df["matches"].mean()),
            "empty_pairs": float((df["matches"] == 0).mean()),
            "precision": float(df["correct"].sum() / judged) if judged else math.nan,
            "judged": judged,
            "no_gt_depth": int(df["no_gt_depth"].sum()),
            "ms_median": float(df["ms"].median()),
            "ms_p90": float(df["ms"].quantile(0.9)),
        }

    rows = [row(s, k, g) for (s, k), g in per_pair.groupby(["scene", "kind"], sort=False)]
    rows += [row("all", k, g) for k, g in per_pair.groupby("kind", sort=False)]
    return pd.DataFrame(rows, columns=SUMMARY_COLUMNS)


def evaluate_scenes(
    scenes: Sequence[str],
    sensor: SensorSettings,
    matcher_name: str = "classical",
    depth_name: str = "noisy",
    max_gap: int = 3,
    loops_per_scene: int = 50,
    cache_dir: str | Path | None = None,
    matcher_params: dict | None = None,
    stride: int = 1,
    viewpoint_per_bin: int = 0,
) -> pd.DataFrame:
    """Per-pair results (see `evaluate_pairs`) on each scene: window pairs from every
    `stride`-th frame to its next `max_gap` frames, up to `loops_per_scene` loop pairs and
    up to `viewpoint_per_bin` pairs per viewpoint bin (see `viewpoint_pairs`)."""
    matcher = get_matcher(matcher_name, **(matcher_params or {}))
    depth_model = get_depth_model(depth_name)
    frames = []
    for name in scenes:
        run = load_map_run(load_scene(name, cache_dir), sensor, cache_dir=cache_dir)
        frames.append(
            evaluate_pairs(matcher, run, window_pairs(len(run), max_gap, stride), depth_model)
        )
        if loops_per_scene > 0:
            loops = loop_pairs(run, loops_per_scene)
            frames.append(evaluate_pairs(matcher, run, loops, depth_model, kind="loop"))
        if viewpoint_per_bin > 0:
            for kind, pairs in viewpoint_pairs(run, viewpoint_per_bin).items():
                frames.append(evaluate_pairs(matcher, run, pairs, depth_model, kind=kind))
    return pd.concat(frames, ignore_index=True)


def matching_table(
    scenes: Sequence[str],
    sensor: SensorSettings,
    matcher_name: str = "classical",
    depth_name: str = "noisy",
    **kwargs: object,
) -> pd.DataFrame:
    """Summary DataFrame: one row per scene and pair kind, plus overall rows (scene "all")."""
    return summarize(evaluate_scenes(scenes, sensor, matcher_name, depth_name, **kwargs))


def markdown_table(df: pd.DataFrame, digits: dict[str, int] | None = None) -> str:
    """A GitHub-flavoured markdown table (no extra dependency); floats get `digits[column]`
    decimals (default 1)."""
    digits = digits or {}

    def cell(x: object, column: str) -> str:
        if isinstance(x, float):
            return "nan" if math.isnan(x) else f"{x:.{digits.get(column, 1)}f}"
        return str(x)

    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in df.itertuples(index=False):
        lines.append("| " + " | ".join(cell(x, c) for x, c in zip(r, cols, strict=True)) + " |")
    return "\n".join(lines) + "\n"


def _every(stride: object) -> str:
    return "each frame" if stride == 1 else f"every {stride}th frame"


def write_matching_report(
    run_id: str,
    scenes: list[str],
    sensor: SensorSettings,
    matcher_name: str = "classical",
    depth_name: str = "noisy",
    out_root: str | Path = "results",
    **kwargs: object,
) -> pd.DataFrame:
    """Evaluate and write `<out_root>/<run_id>/matching.csv` and `matching.md` (atomically);
    returns the summary."""
    summary = matching_table(scenes, sensor, matcher_name, depth_name, **kwargs)
    out = Path(out_root) / run_id
    settings = kwargs.get("matcher_params") or {}
    named = ", ".join(f"{k}={v}" for k, v in sorted(settings.items()))
    atomic_write_text(out / "matching.csv", summary.to_csv(index=False))
    header = (
        f"# Matching precision: {matcher_name} matcher, {depth_name} depth, {sensor.tag}\n\n"
        + (f"Matcher settings: {named} (the others at their defaults).\n\n" if named else "")
        + f"Scenes: {', '.join(scenes)}. Precision = share of matches whose pixel a, lifted with "
        f"rendered depth and true poses, reprojects within {THRESHOLD_PX:g} px of pixel b "
        "(matches without rendered depth at pixel a are not judged: `no_gt_depth`). Window "
        f"pairs: {_every(kwargs.get('stride', 1))} with its next "
        f"{kwargs.get('max_gap', 3)} frames; loop pairs: "
        "revisits far apart along the route; view pairs (with `--viewpoint`): frames at least 5 "
        "apart binned by camera distance and heading difference; `empty_pairs` there is the "
        "share the matcher cannot verify. `ms`: wall time of one `match` call, features "
        "of both views included.\n\n"
    )
    table = markdown_table(summary, {"precision": 4, "empty_pairs": 3})
    atomic_write_text(out / "matching.md", header + table)
    return summary

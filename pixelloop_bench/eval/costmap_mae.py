"""Costmap MAE, as the paper's Table I: how well the lowest-cost parts of predicted costmaps
agree with reference costmaps.

For one map frame and goal, over the pixels finite in both maps (n of them), the mask of the
lowest k % of a map holds every pixel whose cost is at most the ceil(k n / 100)-th smallest cost
of that map, ties at that threshold included (so a mask can exceed k % when costs tie, as the
geodesic reference does on pixels that snap to one cell). MAE = mean |mask_pred - mask_ref|
over the n pixels (the share of pixels where the masks disagree); IoU = |both| / |either|.
Frames with no pixel finite in both maps are skipped (and counted). Scores are aggregated
(mean and median) over all map frames of all goals of all scenes.

Rows are loop sources, column groups the two references: the geodesic costmap and the costmap
of the GT-correspondence map (`gt` matcher and `gt` depth) built with the reference loops
(`reference_loops`: by default the "GT-Covisibility" source when given, so that every row is
compared with one and the same reference; otherwise each row's own loops).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from pixelloop_bench.io import atomic_write_text
from pixelloop_bench.mapping.maprun import load_map_run
from pixelloop_bench.sim.camera import SensorSettings

KS = (5, 15, 30, 50)
DEFAULT_REFERENCE_LOOPS = "GT-Covisibility"


def lowest_mask(costs: np.ndarray, k: float) -> np.ndarray:
    """Mask of the lowest k % of `costs` (1-D, finite), ties at the threshold included."""
    n = len(costs)
    if n == 0:
        return np.zeros(0, bool)
    m = max(1, math.ceil(k * n / 100))
    threshold = np.partition(costs, m - 1)[m - 1]
    return costs <= threshold


def frame_scores(
    pred: np.ndarray, ref: np.ndarray, ks: Sequence[float] = KS
) -> dict[float, tuple[float, float]] | None:
    """{k: (MAE, IoU)} of one frame, None when no pixel is finite in both maps."""
    valid = np.isfinite(pred) & np.isfinite(ref)
    if not valid.any():
        return None
    p, r = pred[valid].astype(np.float64), ref[valid].astype(np.float64)
    out = {}
    for k in ks:
        a, b = lowest_mask(p, k), lowest_mask(r, k)
        union = np.count_nonzero(a | b)
        out[k] = (float(np.mean(a != b)), float(np.count_nonzero(a & b) / union))
    return out


def scene_goals(protocol, scene: str, src: SensorSettings, dst: SensorSettings) -> list[dict]:
    """Unique goals of a scene's episodes (frame, pixel scaled to `dst`, position)."""
    from pixelloop_bench.topo.plan import Goal

    seen = {}
    for e in protocol.episodes:
        if e.scene != scene:
            continue
        key = (e.goal_frame, tuple(e.goal_pixel))
        if key not in seen:
            goal = Goal.scaled(e.goal_frame, e.goal_pixel, src.intrinsics, dst.intrinsics)
            seen[key] = {"goal": goal, "position": e.goal_position, "episode": e.id}
    return list(seen.values())


def _protocol(name: str, cache_dir=None):
    """A protocol by file path, or by name (its file in episodes/, else regenerated)."""
    from pixelloop_bench.protocol.catalog import build_protocol, protocol_path
    from pixelloop_bench.protocol.schema import load_protocol

    if name.endswith(".json") and Path(name).is_file():
        return load_protocol(name)
    try:
        path = protocol_path(name)
    except (ValueError, FileNotFoundError):
        path = None
    if path is not None and path.exists():
        return load_protocol(path)
    return build_protocol(name, cache_dir)


def costmap_mae(
    scenes: Iterable[str],
    sensor: SensorSettings,
    matcher_name: str,
    depth_name: str,
    loop_sources: Mapping[str, Mapping[str, Sequence[Sequence[int]]]],
    protocol_name: str = "pixelloop-73",
    reference_loops: str | None = DEFAULT_REFERENCE_LOOPS,
    ks: Sequence[float] = KS,
    cache_dir=None,
    log=print,
    pictures: str | Path | None = None,
    map_sizes: list[dict] | None = None,
    workers: int = 1,
    object_map: Mapping | None = None,
) -> pd.DataFrame:
    """Per-frame scores: one row per (loop source, reference, scene, goal, frame, k). With
    `pictures`, the costmaps of each scene's first goal are drawn there (`costmap_picture`);
    `map_sizes` receives the sizes of every predicted map (`TopoGraph.sizes`). With
    `object_map` ({"segmenter": {...}, "min_shared": n}, the object-graph agent's settings),
    each loop source also gets a row for the object-level map built from its pixel map
    (`topo/object_graph.py`). Scenes are independent: with `workers` > 1 they are scored in a
    process pool (same rows, in scene order)."""
    args = [
        (name, sensor, matcher_name, depth_name, loop_sources, protocol_name, reference_loops)
        for name in scenes
    ]
    extra = {"ks": tuple(ks), "cache_dir": cache_dir, "pictures": pictures}
    if object_map is not None:
        extra["object_map"] = dict(object_map)
    rows: list[dict] = []

    def collect(result: tuple[list[dict], list[dict], list[str]]) -> None:
        scene_rows, sizes, messages = result
        rows.extend(scene_rows)
        if map_sizes is not None:
            map_sizes.extend(sizes)
        for message in messages:
            log(message)

    from pixelloop_bench.eval.workers import map_in_workers

    for result in map_in_workers(scene_scores, args, min(workers, len(args)), **extra):
        collect(result)
    return pd.DataFrame(rows)


def scene_scores(
    name: str,
    sensor: SensorSettings,
    matcher_name: str,
    depth_name: str,
    loop_sources: Mapping[str, Mapping[str, Sequence[Sequence[int]]]],
    protocol_name: str,
    reference_loops: str | None,
    ks: Sequence[float] = KS,
    cache_dir=None,
    pictures: str | Path | None = None,
    object_map: Mapping | None = None,
) -> tuple[list[dict], list[dict], list[str]]:
    """One scene's rows of `costmap_mae`, the sizes of its predicted maps and its log lines."""
    from pixelloop_bench.perception.registry import get_depth_model, get_matcher
    from pixelloop_bench.scenes.scene import load_scene
    from pixelloop_bench.topo.reference import GeodesicSnap, geodesic_costmaps, gt_graph
    from pixelloop_bench.topo.store import ensure_graph

    protocol = _protocol(protocol_name, cache_dir)
    matcher, depth = get_matcher(matcher_name), get_depth_model(depth_name)
    rows: list[dict] = []
    sizes: list[dict] = []
    messages: list[str] = []
    t0 = time.perf_counter()
    scene = load_scene(protocol.scene_source(name), cache_dir)
    run = load_map_run(scene, sensor, cache_dir=cache_dir)
    goals = scene_goals(protocol, name, protocol.sensor, sensor)
    if not goals:
        return rows, sizes, messages
    snap = GeodesicSnap.build(scene, run)
    geo = {g["goal"]: geodesic_costmaps(scene, snap, g["position"]) for g in goals}
    ref_cache: dict[tuple, object] = {}
    shown = {"geodesic": geo[goals[0]["goal"]]}  # costmaps of the first goal, for pictures
    for label, per_scene in loop_sources.items():
        loops = [tuple(p) for p in per_scene.get(name, [])]
        if reference_loops in loop_sources:
            ref_loops = [tuple(p) for p in loop_sources[reference_loops].get(name, [])]
        else:
            ref_loops = loops
        key = tuple(sorted(ref_loops))
        if key not in ref_cache:
            ref_cache[key] = _planner(gt_graph(run, ref_loops, cache_dir=cache_dir), cache_dir)
        ref_planner = ref_cache[key]
        pred_graph = ensure_graph(run, matcher, depth, loops, cache_dir=cache_dir)
        pred_planner = _planner(pred_graph, cache_dir)
        sizes.append({"scene": name, "loops": label, **pred_graph.sizes()})
        objects = None if object_map is None else _object_graph(run, pred_graph, object_map)
        for g in goals:
            pred = pred_planner.plan(g["goal"]).all_costmaps()
            refs = {"geodesic": geo[g["goal"]], "gt-correspondence": None}
            if ref_planner.graph.meta.get("key") == pred_planner.graph.meta.get("key"):
                refs["gt-correspondence"] = pred
            else:
                refs["gt-correspondence"] = ref_planner.plan(g["goal"]).all_costmaps()
            if g is goals[0]:
                shown.setdefault("gt-correspondence", refs["gt-correspondence"])
                shown[label] = pred
            preds = {label: pred}
            if objects is not None:
                preds[f"{label}, object map"] = _object_costmaps(objects, g["goal"])
            for row_label, costmaps in preds.items():
                for ref_name, ref in refs.items():
                    for f in range(len(costmaps)):
                        scores = frame_scores(costmaps[f], ref[f], ks)
                        if scores is None:
                            rows.append(_row(row_label, ref_name, name, g, f, None, None, None))
                            continue
                        for k, (mae, iou) in scores.items():
                            rows.append(_row(row_label, ref_name, name, g, f, k, mae, iou))
        messages.append(
            f"{name} [{label}]: {len(loops)} loops, {len(goals)} goals "
            f"({time.perf_counter() - t0:.0f} s)"
        )
    if pictures is not None:
        path = Path(pictures) / f"{name}-{goals[0]['goal'].key}.png"
        costmap_picture(run, goals[0]["goal"], shown, path)
        messages.append(f"{name}: costmaps of goal {goals[0]['goal'].key} drawn in {path}")
    return rows, sizes, messages


def costmap_picture(run, goal, costmaps: Mapping[str, np.ndarray], path: str | Path) -> None:
    """The paper's Figure 2 (middle) for one goal: map frames (rows) with the RGB image and
    each costmap as a colour overlay (columns: the references, then each loop source's
    prediction; one colour scale), written as PNG."""
    from pixelloop_bench.io import write_image
    from pixelloop_bench.topo.pictures import goal_picture

    write_image(path, goal_picture(run, goal, costmaps))


def _object_graph(run, graph, settings: Mapping):
    """The object-level map of a pixel map, as the object-graph agent builds it."""
    from pixelloop_bench.agents.object_graph_agent import build_object_map

    return build_object_map(graph, run.rgb, **settings)


def _object_costmaps(objects, goal) -> np.ndarray:
    """(F, H, W) painted costmaps of the object map towards a goal."""
    from pixelloop_bench.topo.object_graph import ObjectPlan

    plan = ObjectPlan(objects, goal)
    return np.stack([plan.costmap(f) for f in range(objects.num_frames)])


def _planner(graph, cache_dir):
    """A planner whose goal plans are cached on disk next to the map (shared with agents)."""
    from pixelloop_bench.topo.plan import Planner
    from pixelloop_bench.topo.store import map_dir

    return Planner(graph, 1, cache_dir=map_dir(graph.meta["key"], cache_dir) / "goals")


def _row(label, ref, scene, g, frame, k, mae, iou) -> dict:
    return {
        "loops": label,
        "reference": ref,
        "scene": scene,
        "goal": g["goal"].key,
        "frame": frame,
        "k": k,
        "mae": mae,
        "iou": iou,
    }


def summarise(frames: pd.DataFrame) -> pd.DataFrame:
    """Mean and median MAE and IoU per (loop source, reference, k), with frame counts."""
    scored = frames.dropna(subset=["k"])
    order = list(dict.fromkeys(frames["loops"]))
    out = (
        scored.groupby(["loops", "reference", "k"], sort=False)
        .agg(
            mae_mean=("mae", "mean"),
            mae_median=("mae", "median"),
            iou_mean=("iou", "mean"),
            iou_median=("iou", "median"),
            frames=("mae", "size"),
        )
        .reset_index()
    )
    skipped = frames[frames["k"].isna()].groupby(["loops", "reference"]).size()
    out["skipped_frames"] = [skipped.get((r.loops, r.reference), 0) for r in out.itertuples()]
    out["loops"] = pd.Categorical(out["loops"], order, ordered=True)
    return out.sort_values(["loops", "reference", "k"]).reset_index(drop=True)


def markdown_table(summary: pd.DataFrame, title: str, metric: str = "mae") -> str:
    """Table I layout: rows = loop sources, column groups = references, per k mean / median."""
    refs = ["geodesic", "gt-correspondence"]
    ks = sorted(summary["k"].unique())
    head = ["Loop closures"] + [f"{r} {int(k)}%" for r in refs for k in ks]
    lines = [f"### {title}", "", "| " + " | ".join(head) + " |"]
    lines.append("|" + "---|" * len(head))
    for label in summary["loops"].cat.categories:
        cells = [str(label)]
        for r in refs:
            for k in ks:
                sel = summary[(summary["loops"] == label) & (summary["reference"] == r)]
                sel = sel[sel["k"] == k]
                if len(sel):
                    row = sel.iloc[0]
                    cells.append(f"{row[metric + '_mean']:.3f} / {row[metric + '_median']:.3f}")
                else:
                    cells.append("-")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_costmap_mae(
    run_id: str,
    scenes: Iterable[str],
    sensor: SensorSettings,
    matcher_name: str,
    depth_name: str,
    loop_sources: Mapping[str, Mapping[str, Sequence[Sequence[int]]]],
    protocol_name: str = "pixelloop-73",
    out_root: str | Path = "results",
    reference_loops: str | None = DEFAULT_REFERENCE_LOOPS,
    cache_dir=None,
    log=print,
    workers: int = 1,
    object_map: Mapping | None = None,
) -> pd.DataFrame:
    """Compute the table and write results/<run-id>/costmap_mae.csv and .md; returns the
    summary (`workers`, `object_map`: see `costmap_mae`)."""
    scenes = list(scenes)
    t0 = time.perf_counter()
    out = Path(out_root) / run_id
    sizes: list[dict] = []
    frames = costmap_mae(
        scenes,
        sensor,
        matcher_name,
        depth_name,
        loop_sources,
        protocol_name,
        reference_loops,
        cache_dir=cache_dir,
        log=log,
        pictures=out / "costmaps",
        map_sizes=sizes,
        workers=workers,
        object_map=object_map,
    )
    summary = summarise(frames)
    atomic_write_text(out / "costmap_mae.csv", summary.to_csv(index=False, float_format="%.5f"))
    backend = f"matcher `{matcher_name}` + depth `{depth_name}`"
    ref_note = (
        f"GT-correspondence reference built with the `{reference_loops}` loops"
        if reference_loops in loop_sources
        else "GT-correspondence reference built with each row's own loops"
    )
    n_goals = frames.groupby("scene")["goal"].nunique().sum() if len(frames) else 0
    protocol_label = _protocol(protocol_name, cache_dir).name
    text = [
        f"# Costmap MAE (Table I): {backend}",
        "",
        f"Protocol `{protocol_label}`, {len(scenes)} scenes ({', '.join(scenes)}), "
        f"{n_goals} goals, sensor {sensor.width}x{sensor.height}; every map frame of every "
        f"goal. Cells are mean / median over frames of the share of valid pixels where the "
        f"lowest-k% masks disagree (lower is better). {ref_note}. "
        f"Computed in {time.perf_counter() - t0:.0f} s. Pictures of the costmaps of each "
        f"scene's first goal (references, then each loop source): `costmaps/`.",
        "",
        markdown_table(summary, f"MAE ({backend})", "mae"),
        markdown_table(summary, f"IoU of the lowest-k% masks ({backend})", "iou"),
        f"### Map sizes ({backend})",
        "",
        pd.DataFrame(sizes).to_markdown(index=False, floatfmt=".1f") if sizes else "(none)",
        "",
    ]
    atomic_write_text(out / "costmap_mae.md", "\n".join(text))
    return summary

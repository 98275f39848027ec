"""Loop quality: how many pairs each source gives, the precision of the detector against the
ground truth, and its recall of the oracle's loops; per scene and overall.

A pair is correct when its true overlap (common points as in the oracle, as a fraction of the
valid pixels) is >= `min_overlap` in both directions. An oracle pair is recalled when a
detected pair lies within +-`radius` frames of it on both sides.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pixelloop_bench.io import atomic_write_text
from pixelloop_bench.loops.cache import loops_for_run
from pixelloop_bench.loops.gt_covisibility import CovisibilityParams, true_overlap
from pixelloop_bench.loops.pairs import LoopPairs
from pixelloop_bench.loops.registry import get_loop_source
from pixelloop_bench.mapping.maprun import MapRun, load_map_run
from pixelloop_bench.scenes.scene import load_scene
from pixelloop_bench.sim.camera import SensorSettings

MIN_OVERLAP = 0.1
RECALL_RADIUS = 3
SOURCES = ("none", "gt-covisibility", "detected")


def correct_pairs(run: MapRun, pairs: np.ndarray, min_overlap: float = MIN_OVERLAP) -> np.ndarray:
    """(N,) bool: true overlap >= min_overlap both ways."""
    if len(pairs) == 0:
        return np.zeros(0, bool)
    return (true_overlap(run, pairs, CovisibilityParams()) >= min_overlap).all(axis=1)


def recalled_pairs(
    oracle: np.ndarray, detected: np.ndarray, radius: int = RECALL_RADIUS
) -> np.ndarray:
    """(M,) bool per oracle pair: some detected pair within +-radius frames on both sides."""
    oracle = np.asarray(oracle).reshape(-1, 2)
    detected = np.asarray(detected).reshape(-1, 2)
    if len(oracle) == 0 or len(detected) == 0:
        return np.zeros(len(oracle), bool)
    di = np.abs(oracle[:, None, 0] - detected[None, :, 0]) <= radius
    dj = np.abs(oracle[:, None, 1] - detected[None, :, 1]) <= radius
    return (di & dj).any(axis=1)


@dataclass
class QualityRow:
    scene: str
    source: str
    depth: str
    frames: int
    pairs: int
    correct: int
    precision: float | None
    oracle_pairs: int
    recalled: int
    recall: float | None
    seconds: float | None


def _ratio(a: int, b: int) -> float | None:
    return round(a / b, 3) if b else None


def scene_quality(
    scene_name: str, run: MapRun, loops: dict[str, LoopPairs], depth_name: str
) -> tuple[list[QualityRow], dict[str, np.ndarray]]:
    """A row per source and the correct-masks of each source's pairs."""
    oracle = loops["gt-covisibility"].pairs
    rows, masks = [], {}
    for name, lp in loops.items():
        ok = correct_pairs(run, lp.pairs)
        rec = recalled_pairs(oracle, lp.pairs)
        masks[name] = ok
        rows.append(
            QualityRow(
                scene_name,
                name,
                depth_name if name == "detected" else "-",
                len(run),
                len(lp),
                int(ok.sum()),
                _ratio(int(ok.sum()), len(lp)),
                len(oracle),
                int(rec.sum()),
                _ratio(int(rec.sum()), len(oracle)),
                lp.stats.get("seconds"),
            )
        )
    return rows, masks


def overall(rows: list[QualityRow]) -> list[QualityRow]:
    """Micro-averaged rows (sums over scenes) per source."""
    out = []
    for name in dict.fromkeys(r.source for r in rows):
        rs = [r for r in rows if r.source == name]
        pairs, correct = sum(r.pairs for r in rs), sum(r.correct for r in rs)
        oracle, recalled = sum(r.oracle_pairs for r in rs), sum(r.recalled for r in rs)
        secs = [r.seconds for r in rs if r.seconds is not None]
        out.append(
            QualityRow(
                "overall",
                name,
                rs[0].depth,
                sum(r.frames for r in rs),
                pairs,
                correct,
                _ratio(correct, pairs),
                oracle,
                recalled,
                _ratio(recalled, oracle),
                round(sum(secs) / len(secs), 2) if secs else None,
            )
        )
    return out


def to_markdown(rows: list[QualityRow], title: str, notes: list[str]) -> str:
    cols = list(asdict(rows[0])) if rows else []
    lines = [f"# {title}", "", *notes, ""]
    lines.append("| " + " | ".join(cols) + " |")
    lines.append("|" + "---|" * len(cols))
    for r in rows:
        vals = ["-" if v is None else str(v) for v in asdict(r).values()]
        lines.append("| " + " | ".join(vals) + " |")
    return "\n".join(lines) + "\n"


def to_csv(rows: list[QualityRow]) -> str:
    cols = list(asdict(rows[0])) if rows else []
    lines = [",".join(cols)]
    lines += [",".join("" if v is None else str(v) for v in asdict(r).values()) for r in rows]
    return "\n".join(lines) + "\n"


def write_loop_report(
    run_id: str,
    scenes: list[str],
    sensor: SensorSettings,
    depth_name: str = "noisy",
    out_root: str | Path = "results",
    cache_dir: str | Path | None = None,
    detected_params: dict | None = None,
    scene_sources: dict[str, str] | None = None,
) -> Path:
    """Loop quality of every source on `scenes`: results/<run_id>/loops.csv, loops.md and a
    picture per scene in loops/<scene>.png (`scene_sources`: spec files of scenes outside
    envs/). Returns the run's result folder."""
    from pixelloop_bench.loops.pictures import loop_picture

    out = Path(out_root) / run_id
    sources = {
        "none": get_loop_source("none"),
        "gt-covisibility": get_loop_source("gt-covisibility"),
        "detected": get_loop_source("detected", depth=depth_name, **(detected_params or {})),
    }
    rows: list[QualityRow] = []
    for name in scenes:
        scene = load_scene((scene_sources or {}).get(name, name), cache_dir)
        run = load_map_run(scene, sensor, cache_dir=cache_dir)
        loops = {k: loops_for_run(s, run, cache_dir) for k, s in sources.items()}
        scene_rows, masks = scene_quality(name, run, loops, depth_name)
        rows += scene_rows
        det = loops["detected"]
        missed = ~recalled_pairs(loops["gt-covisibility"].pairs, det.pairs)
        loop_picture(
            scene,
            run,
            det.pairs,
            masks["detected"],
            loops["gt-covisibility"].pairs[missed],
            title=f"{name} detected ({depth_name} depth)",
        ).save(out / "loops" / f"{name}.png")
    rows += overall(rows)
    label = sources["detected"].label  # type: ignore[attr-defined]
    notes = [
        f"Sensor {sensor.tag}; detected = {label} with {depth_name} sensor depth.",
        f"A pair is correct when its true overlap is >= {MIN_OVERLAP:.0%} both ways; an oracle "
        f"pair is recalled when a detected pair lies within +-{RECALL_RADIUS} frames of it on "
        "both sides. `seconds` is the detection time when the pairs were computed (cached "
        "pairs keep their original time). Overall rows sum pairs over scenes; their `seconds` is "
        "the mean per scene.",
        f"Detector parameters: {sources['detected'].describe()}",
    ]
    atomic_write_text(out / "loops.csv", to_csv(rows))
    atomic_write_text(out / "loops.md", to_markdown(rows, f"Loop quality ({run_id})", notes))
    return out

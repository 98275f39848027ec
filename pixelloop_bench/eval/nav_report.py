"""The navigation tables as files: results/<run-id>/nav.md (all episodes, shortcut episodes,
loops against no loops, over seeds, speed, and the paper's Table II in a separate, labelled
reference block), nav.csv and nav_gains.csv, written from the tables of `nav_tables`."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pandas as pd

from pixelloop_bench.eval.nav_tables import (
    loop_gains,
    nav_table,
    seed_gains,
    seed_spread,
    speed_table,
)
from pixelloop_bench.io import atomic_write_text

# Paper Table II on HM3D (PixelLoop: MASt3R matches, estimated depth; the others in their
# published configurations, GNM with a learnt HM3D controller): reference only.
PAPER_TABLE_II = (
    ("PixelLoop", "GT-Covisibility", 54.79, 91.70, 50.25, 58.39),
    ("PixelLoop", "None", 35.62, 80.45, 28.65, 40.70),
    ("PixelLoop", "SeqVLAD + UFM", 68.49, 91.15, 62.43, 73.97),
    ("GNM", "GT-Covisibility", 24.66, 70.50, 17.38, 18.40),
    ("GNM", "None", 20.55, 64.80, 13.32, 15.95),
    ("GNM", "SeqVLAD + UFM", 27.40, 76.97, 21.09, 22.44),
    ("GNM-Adapted", "GT-Covisibility", 32.88, 83.56, 27.47, 28.01),
    ("GNM-Adapted", "None", 17.81, 75.28, 13.41, 16.95),
    ("GNM-Adapted", "SeqVLAD + UFM", 32.88, 83.97, 27.61, 28.56),
    ("ObjectReact", "GT-Covisibility", 63.01, 65.21, 41.09, 65.91),
    ("ObjectReact", "None", 58.90, 63.21, 37.23, 38.77),
    ("ObjectReact", "SeqVLAD + UFM", 67.12, 69.37, 46.82, 68.35),
)


def _with_intervals(df: pd.DataFrame) -> pd.DataFrame:
    """Each `X_low`, `X_high` pair of columns shown as one `X 95% CI` text column."""
    out = df.copy()
    for col in [c for c in df.columns if f"{c}_low" in df.columns]:
        text = [
            f"{lo:+.1f} to {hi:+.1f}" if col.startswith("d") else f"{lo:.1f}-{hi:.1f}"
            for lo, hi in zip(df[f"{col}_low"], df[f"{col}_high"], strict=True)
        ]
        out = out.drop(columns=[f"{col}_low", f"{col}_high"])
        out.insert(out.columns.get_loc(col) + 1, f"{col} 95% CI", text)
    return out


def _markdown(df: pd.DataFrame) -> str:
    if df.empty:
        return "(no episodes)\n"
    df = _with_intervals(df)
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in df.iterrows():
        cells = []
        for c in cols:
            v = r[c]
            if isinstance(v, float):
                cells.append(f"{v:+.1f}" if c.startswith("d") else f"{v:.1f}")
            else:
                cells.append(str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def records_title(records: list[dict]) -> str:
    """`protocol P, N scenes, sensor S` from the records' configuration keys (which start
    with the protocol name and the sensor tag)."""
    protocols = sorted({r["config_key"].split("/")[0] for r in records})
    sensors = sorted({r["config_key"].split("/")[1] for r in records})
    scenes = {r["scene"] for r in records}
    return f"protocol {', '.join(protocols)}, {len(scenes)} scenes, sensor {', '.join(sensors)}"


def _seed_block(records: list[dict]) -> list[str]:
    spread = seed_spread(records)
    if spread.empty:
        return []
    return [
        "## Over seeds (reruns with new draws of the live depth noise and RANSAC)",
        "",
        "The same configuration and episodes run with each seed (`eval --seed N`); SR and "
        "SPL-A: the mean over seeds; episodes that flip: succeed with some seeds, fail with "
        "others.",
        "",
        _markdown(spread),
        "Loops against no loops over the seeds both ran: each episode's success and SPL "
        "averaged over the seeds, their difference averaged over the episodes, with paired "
        "bootstrap 95 % intervals over episodes (10,000 resamples).",
        "",
        *_all_and_shortcut(seed_gains, records),
    ]


def _all_and_shortcut(table: Callable[..., pd.DataFrame], records: list[dict]) -> list[str]:
    """A table over all episodes, then over the shortcut episodes, as nav.md lines."""
    return [
        "All episodes:",
        "",
        _markdown(table(records)),
        "Shortcut episodes:",
        "",
        _markdown(table(records, shortcut_only=True)),
    ]


def write_nav_tables(records: list[dict], out_dir: str | Path, title: str) -> pd.DataFrame:
    """results/<run-id>/nav.csv, nav_gains.csv (loops against no loops) and nav.md;
    returns the all-episodes table."""
    out = Path(out_dir)
    full = nav_table(records)
    short = nav_table(records, shortcut_only=True)
    both = pd.concat([full.assign(episodes_set="all"), short.assign(episodes_set="shortcut")])
    atomic_write_text(out / "nav.csv", both.to_csv(index=False, float_format="%.2f"))
    gains = pd.concat(
        [
            loop_gains(records).assign(episodes_set="all"),
            loop_gains(records, shortcut_only=True).assign(episodes_set="shortcut"),
        ]
    )
    atomic_write_text(out / "nav_gains.csv", gains.to_csv(index=False, float_format="%.2f"))
    n_short = sum(bool(r["shortcut"]) for r in {r["episode"]: r for r in records}.values())
    paper = pd.DataFrame(
        PAPER_TABLE_II, columns=["system", "loops", "SR", "SPL-S", "SPL-A", "SSPL"]
    )
    text = [
        f"# Navigation ({title})",
        "",
        "Metrics x 100. SR: success (geodesic distance to the goal <= 0.5 m, checked every "
        "step); SPL-A: mean over all episodes of S d0 / max(d0, p); SPL-S: the same over "
        "successes only; SSPL (paper): 1 on success, else SoftSPL; SoftSPL (Habitat): "
        "max(0, 1 - dT/d0) d0 / max(d0, p). p is the summed displacement. Each row names its "
        "perception backends (matcher, depth), its localization mode and whether it used "
        "ground truth (`privileged`).",
        "",
        "## All episodes",
        "",
        _markdown(full),
        f"## Shortcut episodes (detour ratio >= 2, {n_short} episodes)",
        "",
        _markdown(short),
        "## Loops against no loops (the same configuration and episodes)",
        "",
        "dSR, dSPL-A: the loop source's value minus the no-loop value, x 100, with 95 % "
        "intervals from a paired bootstrap over episodes (10,000 resamples); gained / lost: "
        "episodes that only the loop source / only the no-loop agent succeeds on. SR 95% CI "
        "in the tables above: the Wilson score interval. Both intervals cover the choice of "
        "episodes, not sensor noise.",
        "",
        *_all_and_shortcut(loop_gains, records),
        *_seed_block(records),
        "## Speed (one worker process per core; all stages of every step)",
        "",
        _markdown(speed_table(records)),
        "## Reference: the paper's Table II on HM3D (not our numbers)",
        "",
        "HM3D scenes, 73 episodes: PixelLoop with MASt3R matches and estimated depth, GNM "
        "and GNM-Adapted with a learnt HM3D controller, ObjectReact in its published "
        "configuration. Our image-graph agent is GNM-Adapted's planning with classical "
        "perception and control, not its network; our object-graph agent is ObjectReact's "
        "object-level map with classical regions in place of SAM's masks and PixelLoop's "
        "analytic controller in place of its learnt one. Quoted for comparison only, never "
        "mixed with the rows above.",
        "",
        _markdown(paper),
    ]
    atomic_write_text(out / "nav.md", "\n".join(text))
    return full

"""A run's report: results/<run-id>/report.md with its figures in plots/, built from the
episode records alone (so `pixelloop-bench report RUN_DIR` rebuilds it at any time): the
headline table, SR and SPL-A with intervals, the loop gains, SR per scene, success against
the detour ratio, and the trajectory pictures `eval` drew."""

from __future__ import annotations

import json
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

import pandas as pd

from pixelloop_bench.eval.nav_report import _markdown
from pixelloop_bench.eval.nav_tables import _in_order, loop_gains, nav_table, seed_gains
from pixelloop_bench.io import atomic_write_text
from pixelloop_bench.paths import repo_root
from pixelloop_bench.viz import report_plots

PROVENANCE = "provenance.json"
HEADLINE = ["agent", "loops", "matcher", "depth", "privileged", "seed", "episodes"]
HEADLINE += ["SR", "SPL-A", "SPL-S", "SSPL", "errors"]


def provenance(argv: list[str] | None = None) -> dict:
    """What produced a run: the command line, the commit (or package version) and the date."""
    from pixelloop_bench import __version__

    commit = None
    root = repo_root()
    if root is not None:
        try:
            commit = subprocess.run(
                ["git", "-C", str(root), "rev-parse", "HEAD"],
                capture_output=True,
                text=True,
                check=True,
            ).stdout.strip()
            dirty = subprocess.run(
                ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                capture_output=True,
                text=True,
                check=True,
            ).stdout.strip()
            commit += " (with uncommitted changes)" if dirty else ""
        except (OSError, subprocess.CalledProcessError):
            commit = None
    return {
        "command": " ".join(["pixelloop-bench", *(sys.argv[1:] if argv is None else argv)]),
        "commit": commit,
        "version": __version__,
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
    }


def headline_table(records: list[dict]) -> pd.DataFrame:
    """The all-episodes rows with the headline columns."""
    table = nav_table(records)
    return table[[c for c in HEADLINE if c in table.columns]] if not table.empty else table


def _config(df: pd.DataFrame) -> pd.Series:
    agent = df["agent"].str.replace(r", no loops \(MASt3R-Nav style\)", "", regex=True)
    loops = df["loop_source"].map(lambda s: _loop_label(s))
    return agent + " [" + loops + "]"


def _loop_label(source: str) -> str:
    from pixelloop_bench.eval.maps import loop_label

    return loop_label(source)


def per_scene_success(records: list[dict]) -> pd.DataFrame:
    """SR x 100 per scene (rows) and configuration (columns), pooled over seeds."""
    df = _in_order(pd.DataFrame(records))
    df["config"] = _config(df)
    table = df.pivot_table(index="scene", columns="config", values="success", aggfunc="mean")
    return 100.0 * table[list(dict.fromkeys(df["config"]))]


def detour_success(records: list[dict]) -> tuple[pd.DataFrame, pd.Series]:
    """SR x 100 per detour-ratio bin (rows) and configuration (columns), pooled over seeds,
    and the protocol's episodes per bin."""
    df = _in_order(pd.DataFrame(records))
    df["config"] = _config(df)
    labels = report_plots.detour_bin_labels()
    df["bin"] = pd.cut(df["detour_ratio"], report_plots.DETOUR_BINS, right=False, labels=labels)
    curves = df.pivot_table(
        index="bin", columns="config", values="success", aggfunc="mean", observed=False
    ).reindex(labels)
    counts = df.drop_duplicates("episode").groupby("bin", observed=False).size()
    return 100.0 * curves[list(dict.fromkeys(df["config"]))], counts.reindex(labels, fill_value=0)


def write_report(run_dir: str | Path, records: list[dict], title: str) -> Path:
    """report.md and plots/*.png in `run_dir`; returns the report's path."""
    run = Path(run_dir)
    plots = run / "plots"
    table = nav_table(records)
    figures = [
        (
            "SR and SPL-A per configuration",
            report_plots.metrics_plot(table, plots / "metrics.png", f"All episodes ({title})"),
        ),
    ]
    gains = seed_gains(records)
    gains_note = "each episode's outcome averaged over the seeds"
    if gains.empty:
        gains = loop_gains(records)
        gains_note = "one row per seed"
    if not gains.empty:
        figures.append(
            (
                "What loops add over no loops",
                report_plots.gains_plot(
                    gains, plots / "loop_gains.png", "Loop gains, all episodes"
                ),
            )
        )
    figures.append(
        (
            "SR per scene",
            report_plots.per_scene_plot(
                per_scene_success(records), plots / "sr_per_scene.png", "SR per scene"
            ),
        )
    )
    curves, counts = detour_success(records)
    figures.append(
        (
            "Success against the detour ratio",
            report_plots.detour_plot(
                curves, counts, plots / "sr_by_detour.png", "SR by the episode's detour ratio"
            ),
        )
    )
    text = [f"# Run report ({title})", ""]
    prov_path = run / PROVENANCE
    if prov_path.is_file():
        prov = json.loads(prov_path.read_text())
        text += [
            f"Command `{prov.get('command')}`, commit `{prov.get('commit')}`, {prov.get('date')}.",
            "",
        ]
    text += [
        "Metrics x 100 over all episodes (SR: success within 0.5 m of the goal; SPL-A over "
        "all episodes; SPL-S over successes; SSPL as in the paper). `privileged`: the row "
        "used ground truth. Full tables with intervals, the shortcut block and speed: "
        "[nav.md](nav.md).",
        "",
        _markdown(headline_table(records)),
    ]
    for heading, path in figures:
        text += [f"## {heading}", "", f"![{heading}]({path.relative_to(run)})", ""]
        if heading.startswith("What loops"):
            text += [
                f"Paired bootstrap 95 % intervals over episodes ({gains_note}); green bars: "
                "the interval lies above zero.",
                "",
            ]
        if heading.startswith("Success against"):
            text += [
                "Detour ratio: the mapping route's length from the start frame to the goal "
                "over the shortest path; episodes at 2 or more are the shortcut block, where "
                "a map without loops leads at least twice the shortest way.",
                "",
            ]
    pictures = sorted((run / "trajectories").glob("*.png"))
    if pictures:
        text += [
            "## Trajectories with and without loops",
            "",
            "Shortcut episodes whose loop sources differ most in path length; every "
            "configuration of the run drawn over the scene's map.",
            "",
            *[f"![{p.stem}]({p.relative_to(run)})" for p in pictures],
            "",
        ]
    others = [n for n in ("loops.md", "costmap_mae.md") if (run / n).exists()]
    if others:
        text += ["## More tables", "", *[f"- [{n}]({n})" for n in others], ""]
    path = run / "report.md"
    atomic_write_text(path, "\n".join(text))
    return path

"""The run report's figures (matplotlib, written as PNG): success and SPL-A per configuration,
the loop gains, SR per scene and success against the detour ratio. Each function takes the
tables of `eval.nav_tables` or the records and writes one file."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no screen
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

DETOUR_BINS = (1.0, 1.5, 2.0, 3.0, 5.0, np.inf)
DPI = 110


def row_label(row: pd.Series) -> str:
    """`agent [loops]`, with the seed where a table holds several."""
    agent = str(row["agent"]).replace(" (MASt3R-Nav style)", "")
    label = f"{agent} [{row['loops']}]"
    return f"{label} s{int(row['seed'])}" if "seed" in row and row.get("_seeds", 1) > 1 else label


def _labels(table: pd.DataFrame) -> list[str]:
    seeds = table["seed"].nunique() if "seed" in table else 1
    return [row_label(r) for _, r in table.assign(_seeds=seeds).iterrows()]


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def metrics_plot(table: pd.DataFrame, path: Path, title: str) -> Path:
    """SR (Wilson 95 % interval) and SPL-A (bootstrap 95 % interval) per configuration;
    `table` has SR, SR_low, SR_high, SPL-A, SPL-A_low, SPL-A_high columns."""
    labels = _labels(table)
    y = np.arange(len(table))
    fig, axes = plt.subplots(1, 2, figsize=(10, 1.2 + 0.45 * len(table)), sharey=True)
    for ax, metric, color in zip(axes, ("SR", "SPL-A"), ("tab:blue", "tab:green"), strict=True):
        value = table[metric].to_numpy(float)
        err = np.stack([value - table[f"{metric}_low"], table[f"{metric}_high"] - value])
        ax.barh(y, value, xerr=err, color=color, alpha=0.8, capsize=3)
        for yi, v in zip(y, value, strict=True):
            ax.text(1, yi, f"{v:.1f}", va="center", fontsize=8, color="white")
        ax.set_xlim(0, 100)
        ax.set_xlabel(f"{metric} (x 100, 95 % interval)")
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(y, labels)
    axes[0].invert_yaxis()
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def gains_plot(gains: pd.DataFrame, path: Path, title: str) -> Path:
    """dSR and dSPL-A of every loop source over no loops, with paired-bootstrap intervals."""
    labels = _labels(gains)
    y = np.arange(len(gains))
    fig, axes = plt.subplots(1, 2, figsize=(10, 1.2 + 0.45 * len(gains)), sharey=True)
    for ax, metric in zip(axes, ("dSR", "dSPL-A"), strict=True):
        value = gains[metric].to_numpy(float)
        err = np.stack([value - gains[f"{metric}_low"], gains[f"{metric}_high"] - value])
        colors = ["tab:green" if lo > 0 else "tab:gray" for lo in gains[f"{metric}_low"]]
        ax.barh(y, value, xerr=err, color=colors, alpha=0.85, capsize=3)
        ax.axvline(0, color="black", lw=0.8)
        ax.set_xlabel(f"{metric} over no loops (x 100, paired 95 % interval)")
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(y, labels)
    axes[0].invert_yaxis()
    fig.suptitle(title + " (green: interval above 0)", fontsize=10)
    return _save(fig, path)


def per_scene_plot(success: pd.DataFrame, path: Path, title: str) -> Path:
    """SR per scene (rows: scenes, columns: configurations, values x 100)."""
    scenes, configs = list(success.index), list(success.columns)
    x = np.arange(len(scenes))
    width = 0.8 / max(1, len(configs))
    fig, ax = plt.subplots(figsize=(max(6, 1.3 * len(scenes) + 2), 4))
    for k, config in enumerate(configs):
        ax.bar(x + (k - (len(configs) - 1) / 2) * width, success[config], width, label=config)
    ax.set_xticks(x, scenes)
    ax.set_ylim(0, 105)
    ax.set_ylabel("SR (x 100)")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def detour_plot(curves: pd.DataFrame, counts: pd.Series, path: Path, title: str) -> Path:
    """Success rate per detour-ratio bin (rows: bins, columns: configurations); `counts`:
    episodes per bin, shown under the axis."""
    x = np.arange(len(curves))
    fig, ax = plt.subplots(figsize=(8, 4))
    for config in curves.columns:
        ax.plot(x, curves[config], marker="o", label=config)
    ticks = [f"{b}\n({n} ep.)" for b, n in zip(curves.index, counts, strict=True)]
    ax.set_xticks(x, ticks, fontsize=8)
    ax.set_xlabel("detour ratio of the episode (route without loops / shortest path)")
    ax.set_ylim(-2, 102)
    ax.set_ylabel("SR (x 100)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def detour_bin_labels() -> list[str]:
    """`1.0-1.5`, ..., `>= 5.0` for DETOUR_BINS."""
    edges = DETOUR_BINS
    return [
        f">= {lo:g}" if np.isinf(hi) else f"{lo:g}-{hi:g}"
        for lo, hi in zip(edges[:-1], edges[1:], strict=True)
    ]

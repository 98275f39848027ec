"""The navigation tables (paper Table II) from episode records, as data frames: rows agent x
loop source, columns SR, SPL-S, SPL-A, SSPL (x 100), for all episodes and for the shortcut
episodes (detour ratio >= 2), each success rate with its 95 % Wilson interval and SPL-A with
its bootstrap interval; the gain of every loop source over no loops, paired by episode; the
spread over seeds; the speed per stage. `nav_report` writes them to nav.md and csv files."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import pandas as pd

from pixelloop_bench.eval import metrics
from pixelloop_bench.eval.intervals import paired_difference, success_interval
from pixelloop_bench.eval.maps import loop_label

GROUP = ("agent", "loop_source", "matcher", "depth", "localization", "privileged", "seed")
_LOOP_ORDER = {"none": 0, "gt-covisibility": 1, "detected": 2}


def agent_label(agent: str, loop_source: str) -> str:
    """The no-loop PixelLoop is the MASt3R-Nav-style system of the paper."""
    if agent == "PixelLoop" and loop_source == "none":
        return "PixelLoop, no loops (MASt3R-Nav style)"
    return agent


def _in_order(df: pd.DataFrame) -> pd.DataFrame:
    """The records in a fixed order whatever order they were written in (a resumed or
    parallel run writes them as episodes finish): by agent name, then loop sources none,
    gt-covisibility, detected and any other, seed, episode id. So the tables, and the
    bootstrap over episodes, depend on the records alone."""
    if df.empty:
        return df
    df["seed"] = df["seed"].fillna(0).astype(int) if "seed" in df else 0
    rank = df["loop_source"].map(lambda s: _LOOP_ORDER.get(s, len(_LOOP_ORDER)))
    keys = ["agent", "_rank", "loop_source", "seed", "episode"]
    df = df.assign(_rank=rank).sort_values(keys, kind="stable").drop(columns="_rank")
    return df.reset_index(drop=True)


def _frame(records: Iterable[dict], shortcut_only: bool) -> pd.DataFrame:
    """The records as a table, with every use of ground truth flagged as `privileged`: the
    privileged option, oracle localization, a ground-truth matcher (which sees the live
    pose and rendered depth) or the rendered depth as the sensor's (depth model `gt`);
    records from before seeds existed ran seed 0."""
    df = _in_order(pd.DataFrame(list(records)))
    if df.empty:
        return df
    if shortcut_only:
        df = df[df["shortcut"]].copy()
    df["privileged"] = (
        df["privileged"].astype(bool)
        | (df["localization"] == "oracle")
        | (df["depth"] == "gt")
        | df["matcher"].map(_ground_truth_matcher).astype(bool)  # bool even when empty
    )
    return df


def _configuration(opts: dict) -> dict:
    """The columns that name a configuration: agent, loops, perception, ground truth."""
    return {
        "agent": agent_label(opts["agent"], opts["loop_source"]),
        "loops": loop_label(opts["loop_source"]),
        "matcher": opts["matcher"],
        "depth": opts["depth"],
        "localization": opts["localization"],
        "privileged": bool(opts["privileged"]),
    }


def nav_table(records: Iterable[dict], shortcut_only: bool = False) -> pd.DataFrame:
    """One row per configuration: the options that shape it and the metrics."""
    rows = []
    df = _frame(records, shortcut_only)
    if df.empty:
        return pd.DataFrame()
    for key, group in df.groupby(list(GROUP), sort=False):
        opts = dict(zip(GROUP, key, strict=True))
        agg = metrics.aggregate(group.to_dict("records"))
        low, high = success_interval(int(group["success"].sum()), len(group))
        spl = 100.0 * group["spl"].to_numpy(float)
        _, spl_low, spl_high = paired_difference(spl, np.zeros_like(spl))
        rows.append(
            {
                **_configuration(opts),
                "seed": int(opts["seed"]),
                **agg,
                "SR_low": 100.0 * low,
                "SR_high": 100.0 * high,
                "SPL-A_low": spl_low,
                "SPL-A_high": spl_high,
                "errors": int(group["error"].notna().sum()),
                "steps_median": float(group["steps"].median()),
            }
        )
    return pd.DataFrame(rows)


def loop_gains(records: Iterable[dict], shortcut_only: bool = False) -> pd.DataFrame:
    """Per configuration with loops: SR and SPL-A minus those of the same configuration
    without loops (loop source `none`) on the same episodes, with paired bootstrap 95 %
    intervals, and the episodes only one of the two succeeds on."""
    df = _frame(records, shortcut_only)
    if df.empty:
        return pd.DataFrame()
    same = [g for g in GROUP if g != "loop_source"]
    rows = []
    for key, group in df.groupby(same, sort=False):
        by_loops = {
            src: g.set_index("episode") for src, g in group.groupby("loop_source", sort=False)
        }
        for src, runs in by_loops.items():
            if runs.index.has_duplicates:
                raise ValueError(
                    f"{key[0]} with loops {src}: episode "
                    f"{runs.index[runs.index.duplicated()][0]!r} recorded by more than one "
                    "configuration; give the agent files different names"
                )
        base = by_loops.get("none")
        if base is None:
            continue
        for src, runs in by_loops.items():
            if src == "none":
                continue
            common = runs.index.intersection(base.index)
            if common.empty:
                continue
            with_l, without = runs.loc[common], base.loc[common]
            row = dict(zip(same, key, strict=True))
            row["agent"] = agent_label(row["agent"], src)
            row.update({"loops": loop_label(src), "episodes": len(common)})
            for name, col in (("SR", "success"), ("SPL-A", "spl")):
                mean, low, high = paired_difference(
                    100.0 * with_l[col].astype(float).to_numpy(),
                    100.0 * without[col].astype(float).to_numpy(),
                )
                row.update({f"d{name}": mean, f"d{name}_low": low, f"d{name}_high": high})
            row["gained"] = int((with_l["success"] & ~without["success"]).sum())
            row["lost"] = int((~with_l["success"] & without["success"]).sum())
            rows.append(row)
    return pd.DataFrame(rows)


def seed_spread(records: Iterable[dict]) -> pd.DataFrame:
    """Per configuration run with several seeds (new draws of live depth noise and RANSAC),
    on the episodes every seed ran: SR and SPL-A of each seed, their mean, and how many
    episodes succeed with some seeds and fail with others."""
    df = _frame(records, shortcut_only=False)
    if df.empty:
        return pd.DataFrame()
    same = [g for g in GROUP if g != "seed"]
    rows = []
    for key, group in df.groupby(same, sort=False):
        if group["seed"].nunique() < 2:
            continue
        outcome = group.pivot_table(index="episode", columns="seed", values="success")
        spl = group.pivot_table(index="episode", columns="seed", values="spl")
        common = outcome.dropna().index
        outcome, spl = outcome.loc[common].astype(bool), spl.loc[common]
        opts = dict(zip(same, key, strict=True))
        sr, spla = 100.0 * outcome.mean(), 100.0 * spl.mean()
        rows.append(
            {
                **_configuration(opts),
                "seeds": " / ".join(str(c) for c in outcome.columns),
                "episodes": len(common),
                "SR per seed": " / ".join(f"{v:.1f}" for v in sr),
                "SR": float(sr.mean()),
                "SPL-A per seed": " / ".join(f"{v:.1f}" for v in spla),
                "SPL-A": float(spla.mean()),
                "episodes that flip": int((outcome.any(axis=1) & ~outcome.all(axis=1)).sum()),
            }
        )
    return pd.DataFrame(rows)


def seed_gains(records: Iterable[dict], shortcut_only: bool = False) -> pd.DataFrame:
    """Per configuration with loops run with several seeds, against the same configuration
    without loops: SR and SPL-A gained, each episode's outcome averaged over the seeds both
    ran, with paired bootstrap 95 % intervals over the episodes every one of them ran (the
    interval covers the choice of episodes; the seeds average out part of the noise)."""
    df = _frame(records, shortcut_only)
    if df.empty:
        return pd.DataFrame()
    same = [g for g in GROUP if g not in ("loop_source", "seed")]
    rows = []
    for key, group in df.groupby(same, sort=False):
        runs = {
            src: (
                g.pivot_table(index="episode", columns="seed", values="success"),
                g.pivot_table(index="episode", columns="seed", values="spl"),
            )
            for src, g in group.groupby("loop_source", sort=False)
        }
        if "none" not in runs:
            continue
        base_sr, base_spl = runs["none"]
        for src, (sr, spl) in runs.items():
            seeds = sorted(set(sr.columns) & set(base_sr.columns))
            if src == "none" or len(seeds) < 2:
                continue
            common = sr[seeds].dropna().index.intersection(base_sr[seeds].dropna().index)
            if common.empty:
                continue
            opts = {**dict(zip(same, key, strict=True)), "loop_source": src}
            row = {
                **_configuration(opts),
                "seeds": " / ".join(str(s) for s in seeds),
                "episodes": len(common),
            }
            per_seed = (
                100.0
                * (
                    sr.loc[common, seeds].astype(float) - base_sr.loc[common, seeds].astype(float)
                ).mean()
            )
            row["dSR per seed"] = " / ".join(f"{v:+.1f}" for v in per_seed)
            for name, with_l, without in (("SR", sr, base_sr), ("SPL-A", spl, base_spl)):
                mean, low, high = paired_difference(
                    100.0 * with_l.loc[common, seeds].astype(float).mean(axis=1).to_numpy(),
                    100.0 * without.loc[common, seeds].astype(float).mean(axis=1).to_numpy(),
                )
                row.update({f"d{name}": mean, f"d{name}_low": low, f"d{name}_high": high})
            rows.append(row)
    return pd.DataFrame(rows)


def _ground_truth_matcher(name: str) -> bool:
    from pixelloop_bench.perception.registry import matcher_uses_ground_truth

    try:
        return bool(matcher_uses_ground_truth(name))
    except (ValueError, ImportError, TypeError):
        return False  # a matcher this process cannot build: its records say what it was


def speed_table(records: Iterable[dict]) -> pd.DataFrame:
    """Per configuration: steps per second of the whole loop (agent + simulator) and the
    milliseconds per step of each stage, over all steps of all episodes; peak memory."""
    rows = []
    df = _in_order(pd.DataFrame(list(records)))
    if df.empty or "timings" not in df:
        return pd.DataFrame()
    for key, group in df.groupby(["agent", "loop_source"], sort=False):
        steps = int(group["steps"].sum())
        stages: dict[str, float] = {}
        for t in group["timings"]:
            for k, v in t.items():
                stages[k] = stages.get(k, 0.0) + v
        total = sum(stages.values())
        row = {"agent": agent_label(*key), "loops": loop_label(key[1]), "steps": steps}
        row["steps_per_s"] = steps / total if total else float("nan")
        row.update({f"{k}_ms": 1e3 * v / max(1, steps) for k, v in stages.items()})
        if "peak_rss_mb" in group:
            row["peak_rss_mb"] = float(group["peak_rss_mb"].max())
        rows.append(row)
    return pd.DataFrame(rows)

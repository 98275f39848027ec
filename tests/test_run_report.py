"""The run report: report.md and its plots, rebuilt from the records alone."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from pixelloop_bench.cli import main
from pixelloop_bench.eval import metrics
from pixelloop_bench.eval.run_report import detour_success, per_scene_success, provenance


def _records() -> list[dict]:
    """Two scenes, four episodes, loop sources none and detected; detected solves the two
    shortcut episodes that none fails."""
    rows = []
    for k, (scene, ratio) in enumerate([("s0", 1.2), ("s0", 3.5), ("s1", 1.7), ("s1", 6.0)]):
        for loops in ("none", "detected"):
            success = ratio < 2.0 or loops == "detected"
            p = 5.0 if success else 12.0
            rows.append(
                {
                    "episode": f"e{k}",
                    "scene": scene,
                    "agent": "PixelLoop",
                    "config_key": f"tiny/160x120/{loops}",
                    "loop_source": loops,
                    "matcher": "classical",
                    "depth": "noisy",
                    "localization": "visual",
                    "privileged": False,
                    "seed": 0,
                    "detour_ratio": ratio,
                    "shortcut": ratio >= 2.0,
                    "success": success,
                    "spl": metrics.spl(success, 4.0, p),
                    "sspl": metrics.sspl(success, 4.0, p, 0.2 if success else 3.0),
                    "soft_spl": metrics.soft_spl(4.0, p, 0.2 if success else 3.0),
                    "steps": 40,
                    "error": None,
                }
            )
    return rows


def test_per_scene_and_detour_tables_pool_the_records():
    recs = _records()
    scenes = per_scene_success(recs)
    assert scenes.loc["s0", "PixelLoop [None]"] == pytest.approx(50.0)
    assert scenes.loc["s1", "PixelLoop [Detected]"] == pytest.approx(100.0)
    curves, counts = detour_success(recs)
    assert counts.to_dict() == {"1-1.5": 1, "1.5-2": 1, "2-3": 0, "3-5": 1, ">= 5": 1}
    assert curves.loc["3-5", "PixelLoop [None]"] == 0.0
    assert curves.loc[">= 5", "PixelLoop [Detected]"] == 100.0
    assert np.isnan(curves.loc["2-3", "PixelLoop [None]"])  # no episode there: no point


def test_report_command_rebuilds_report_and_plots(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    with open(run / "episodes.jsonl", "w") as f:
        for r in _records():
            f.write(json.dumps(r) + "\n")
    (run / "provenance.json").write_text(json.dumps(provenance(["eval", "--scenes", "s0"])))
    assert main(["report", str(run)]) == 0
    assert "report:" in capsys.readouterr().out
    text = (run / "report.md").read_text()
    assert "pixelloop-bench eval --scenes s0" in text
    for name in ("metrics", "loop_gains", "sr_per_scene", "sr_by_detour"):
        assert f"(plots/{name}.png)" in text
        image = np.asarray(Image.open(run / "plots" / f"{name}.png").convert("L"))
        assert image.shape[0] > 100 and image.std() > 5  # a drawn figure, not a blank
    # the headline table's rows are the records' numbers
    assert "| PixelLoop | Detected | classical | noisy | False | 0 | 4 | 100.0 |" in text
    assert (
        "| PixelLoop, no loops (MASt3R-Nav style) | None | classical | noisy | False | 0 | 4 "
        "| 50.0 |" in text
    )


def test_report_without_records_is_one_line(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "episodes.jsonl: no episode records" in err


def test_nav_table_gives_spl_a_a_bootstrap_interval():
    from pixelloop_bench.eval.nav_tables import nav_table

    table = nav_table(_records()).set_index("loops")
    row = table.loc["None"]
    assert row["SPL-A_low"] < row["SPL-A"] < row["SPL-A_high"]
    assert pd.notna(table.loc["Detected", "SPL-A_low"])

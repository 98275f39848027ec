"""The PixelLoop agent's reference score, the navigation tables, the speed figures and the
sweep's worker processes (smoke episodes: test_smoke_episodes.py)."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pixelloop_bench.agents.pixelloop import reference_score
from pixelloop_bench.agents.registry import load_agent_spec
from pixelloop_bench.eval.nav_report import write_nav_tables
from pixelloop_bench.eval.nav_tables import loop_gains, nav_table, seed_gains, seed_spread
from pixelloop_bench.eval.runner import SensorDepth, draw_name
from pixelloop_bench.paths import repo_root

ROOT = repo_root()


def test_reference_score_is_the_median_of_the_lowest_share():
    costs = np.array([9.0, 1.0, np.inf, 3.0, 2.0, 8.0, 7.0, 6.0, 5.0, 4.0, np.nan])
    # 10 finite costs, lowest 15 % -> ceil(1.5) = 2 of them: 1 and 2
    assert reference_score(costs, 0.15) == pytest.approx(1.5)
    assert reference_score(costs, 0.5) == pytest.approx(3.0)
    assert math.isinf(reference_score(np.array([np.inf, np.nan])))


def _record(eid, agent, loops, success, d0, p, d_t, shortcut):
    from pixelloop_bench.eval import metrics

    return {
        "episode": eid,
        "agent": agent,
        "loop_source": loops,
        "matcher": "classical",
        "depth": "noisy",
        "localization": "visual",
        "privileged": False,
        "success": success,
        "spl": metrics.spl(success, d0, p),
        "sspl": metrics.sspl(success, d0, p, d_t),
        "soft_spl": metrics.soft_spl(d0, p, d_t),
        "shortcut": shortcut,
        "steps": 10,
        "error": None,
    }


def test_nav_table_rows_and_shortcut_block(tmp_path):
    recs = [
        _record("a", "PixelLoop", "detected", True, 4.0, 5.0, 0.2, True),
        _record("b", "PixelLoop", "detected", False, 4.0, 8.0, 2.0, False),
        _record("a", "PixelLoop", "none", False, 4.0, 10.0, 4.0, True),
        _record("b", "PixelLoop", "none", True, 4.0, 4.0, 0.1, False),
    ]
    full = nav_table(recs).set_index("loops")
    assert full.loc["Detected", "SR"] == 50.0
    assert full.loc["Detected", "SPL-A"] == pytest.approx(100 * (0.8 + 0.0) / 2)
    assert full.loc["Detected", "SPL-S"] == pytest.approx(80.0)
    # SSPL: 1 on success, else progress * d0 / max(d0, p) = 0.5 * 0.5
    assert full.loc["Detected", "SSPL"] == pytest.approx(100 * (1.0 + 0.25) / 2)
    assert full.loc["None", "agent"].startswith("PixelLoop, no loops")
    short = nav_table(recs, shortcut_only=True).set_index("loops")
    assert short.loc["Detected", "SR"] == 100.0 and short.loc["None", "SR"] == 0.0
    write_nav_tables(recs, tmp_path, "test")
    text = (tmp_path / "nav.md").read_text()
    ours, paper = text.split("## Reference")
    assert "68.5" in paper and "68.5" not in ours  # the paper's numbers stay in their block
    assert "| GNM-Adapted | SeqVLAD + UFM | 32.9 |" in paper and "ObjectReact" in paper
    assert "Shortcut episodes" in ours and "(detour ratio >= 2, 1 episodes)" in ours
    # SR of 1 in 2 with its Wilson interval; the gain over no loops, signed
    assert "| 50.0 | 9.5-90.5 |" in ours and "| +0.0 |" in ours
    gains = (tmp_path / "nav_gains.csv").read_text().splitlines()
    assert len(gains) == 3 and gains[1].startswith("PixelLoop,classical,noisy,visual")


def test_loop_gains_pair_episodes_with_the_no_loop_run():
    rec = _record
    recs = [
        rec("a", "PixelLoop", "detected", True, 4.0, 5.0, 0.2, True),
        rec("b", "PixelLoop", "detected", True, 4.0, 4.0, 0.2, False),
        rec("c", "PixelLoop", "detected", False, 4.0, 8.0, 2.0, False),
        rec("a", "PixelLoop", "none", False, 4.0, 10.0, 4.0, True),
        rec("b", "PixelLoop", "none", True, 4.0, 8.0, 0.1, False),
        rec("c", "PixelLoop", "none", True, 4.0, 4.0, 0.1, False),
        rec("d", "PixelLoop", "none", True, 4.0, 4.0, 0.1, False),  # no detected record: unpaired
    ]
    gains = loop_gains(recs).set_index("loops")
    row = gains.loc["Detected"]
    assert row["episodes"] == 3 and (row["gained"], row["lost"]) == (1, 1)  # a; c
    assert row["dSR"] == pytest.approx(0.0)
    # SPL with loops 0.8, 1.0, 0; without 0, 0.5, 1.0: mean difference 0.3 / 3
    assert row["dSPL-A"] == pytest.approx(100 * 0.3 / 3)
    assert row["dSPL-A_low"] <= row["dSPL-A"] <= row["dSPL-A_high"]
    assert row["dSR_low"] < 0 < row["dSR_high"]
    short = loop_gains(recs, shortcut_only=True).set_index("loops")
    assert short.loc["Detected", "dSR"] == 100.0 and short.loc["Detected", "episodes"] == 1
    # two agent files with one name: their records cannot be told apart
    twin = {**recs[0], "episode": "b"}
    with pytest.raises(ValueError, match="recorded by more than one configuration"):
        loop_gains([*recs, twin])


def test_tables_do_not_depend_on_the_order_records_were_written_in(tmp_path):
    """A resumed or parallel run writes records as episodes finish: the rows, and the
    bootstrap intervals over episodes, must come out the same in any order."""
    import random

    rng = random.Random(3)
    recs = []
    for i in range(12):
        eid, d0, short = f"e{i:02d}", 3.0 + i % 4, i % 2 == 0
        recs.append(_record(eid, "PixelLoop", "detected", i % 3 != 0, d0, d0 + i, 0.3, short))
        recs.append(_record(eid, "PixelLoop", "gt-covisibility", i % 4 != 0, d0, d0, 0.3, short))
        recs.append(_record(eid, "PixelLoop", "none", i % 2 == 0, d0, 2 * d0, 1.0, short))
    shuffled = recs[:]
    rng.shuffle(shuffled)
    for shortcut_only in (False, True):
        a, b = nav_table(recs, shortcut_only), nav_table(shuffled, shortcut_only)
        pd.testing.assert_frame_equal(a, b)
        assert list(a["loops"]) == ["None", "GT-Covisibility", "Detected"]
        ga, gb = loop_gains(recs, shortcut_only), loop_gains(shuffled, shortcut_only)
        pd.testing.assert_frame_equal(ga, gb)
        assert ga["dSR_low"].lt(ga["dSR_high"]).all()  # a real interval, not a constant


def test_seeds_are_rows_of_their_own_and_spread_over_seeds(tmp_path):
    rec = _record
    seed0 = [
        rec("a", "PixelLoop", "detected", True, 4.0, 5.0, 0.2, True),
        rec("b", "PixelLoop", "detected", True, 4.0, 4.0, 0.2, False),
        rec("c", "PixelLoop", "detected", False, 4.0, 8.0, 2.0, False),
    ]
    seed1 = [
        {**seed0[0], "seed": 1},
        {**seed0[1], "seed": 1, "success": False, "spl": 0.0},
        {**seed0[2], "seed": 1, "success": True, "spl": 0.5},
    ]
    table = nav_table(seed0 + seed1).set_index("seed")  # seed 0 records carry no seed field
    assert list(table.index) == [0, 1] and table.loc[1, "SR"] == pytest.approx(200 / 3)
    spread = seed_spread(seed0 + seed1).iloc[0]
    assert spread["seeds"] == "0 / 1" and spread["episodes"] == 3
    assert spread["SR per seed"] == "66.7 / 66.7" and spread["episodes that flip"] == 2
    assert spread["SPL-A"] == pytest.approx(100 * ((0.8 + 1.0) / 3 + (0.8 + 0.5) / 3) / 2)
    assert seed_spread(seed0).empty
    write_nav_tables(seed0 + seed1, tmp_path, "test")
    assert "## Over seeds" in (tmp_path / "nav.md").read_text()


def test_gains_over_seeds_average_each_episode_over_the_seeds_both_ran(tmp_path):
    rec = _record
    runs = {  # (loops, seed) -> successes on episodes a, b, c, d
        ("detected", 0): (True, True, False, True),
        ("detected", 1): (True, False, True, True),
        ("none", 0): (False, True, False, False),
        ("none", 1): (False, False, False, True),
        ("none", 2): (True, True, True, True),  # no detected run with seed 2: left out
    }
    recs = []
    for (loops, seed), outcome in runs.items():
        for eid, ok in zip("abcd", outcome, strict=True):
            if (loops, seed, eid) == ("none", 1, "d"):
                continue  # not run: episode d is left out of the paired gain
            p = 4.0 if loops == "detected" else 8.0
            recs.append({**rec(eid, "PixelLoop", loops, ok, 4.0, p, 0.2, eid == "a"), "seed": seed})
    row = seed_gains(recs).iloc[0]
    assert (row["loops"], row["seeds"], row["episodes"]) == ("Detected", "0 / 1", 3)
    # per seed on a, b, c: +1 / 3 (a) and +2 / 3 (a, c); their mean
    assert row["dSR per seed"] == "+33.3 / +66.7"
    assert row["dSR"] == pytest.approx(50.0)
    # SPL: 1.0 with loops (p = d0), 0.5 without (p = 2 d0), on successes only
    with_loops, without = (1.0 + 0.5 + 0.5) / 3, (0.0 + 0.25 + 0.0) / 3
    assert row["dSPL-A"] == pytest.approx(100 * (with_loops - without))
    assert row["dSR_low"] < row["dSR"] < row["dSR_high"]
    # the same as the per-seed gains of loop_gains, averaged, on the same episodes
    paired = [r for r in recs if r["episode"] != "d" and r["seed"] < 2]
    per_seed = loop_gains(paired)
    assert row["dSR"] == pytest.approx(per_seed["dSR"].mean())
    short = seed_gains(recs, shortcut_only=True).iloc[0]
    assert short["episodes"] == 1 and short["dSR"] == pytest.approx(100.0)
    assert seed_gains([r for r in recs if r["seed"] == 0]).empty
    write_nav_tables(recs, tmp_path, "test")
    row_text = "| Detected | classical | noisy | visual | False | 0 / 1 | 3 | +33.3 / +66.7 | +50.0"
    assert row_text in (tmp_path / "nav.md").read_text()


def test_seed_zero_keeps_its_draws_and_other_seeds_draw_anew():
    spec = load_agent_spec(ROOT / "baselines" / "pixelloop.yaml")
    assert "seed" not in str(spec.key()) and spec.with_options(seed=1).key() != spec.key()
    assert spec.with_options(seed=0).key() == spec.key()
    assert draw_name("bench_0-g0-s0", 0) == "bench_0-g0-s0"  # as recorded before seeds
    depth = np.full((12, 16), 2.5, np.float32)
    depth[:, 8:] = 5.0  # an edge, where the noise model drops pixels at random
    obs = {"depth": depth, "rgb": np.zeros((12, 16, 3), np.uint8)}

    def sensed(seed):
        return SensorDepth("noisy", draw_name("bench_0-g0-s0", seed))(obs, 3)["depth"]

    assert np.array_equal(sensed(0), sensed(0), equal_nan=True)
    assert not np.array_equal(sensed(0), sensed(1), equal_nan=True)
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        spec.with_options(seed=-1)


def test_nav_table_marks_every_use_of_ground_truth():
    """A gt matcher, oracle localization or the rendered depth used ground truth, whatever
    the record's flag."""
    recs = [_record("a", "PixelLoop", "none", True, 4.0, 5.0, 0.2, False) for _ in range(4)]
    recs[1]["matcher"], recs[2]["localization"], recs[3]["depth"] = "gt", "oracle", "gt"
    table = nav_table(recs)
    by = {(r.matcher, r.depth, r.localization): r.privileged for r in table.itertuples()}
    assert by == {
        ("classical", "noisy", "visual"): False,
        ("gt", "noisy", "visual"): True,
        ("classical", "noisy", "oracle"): True,
        ("classical", "gt", "visual"): True,
    }


def test_speed_table_sums_stages_over_all_steps():
    from pixelloop_bench.eval.nav_tables import speed_table

    recs = [
        {**_record("a", "PixelLoop", "none", True, 4.0, 5.0, 0.2, True), "peak_rss_mb": 300.0},
        {**_record("b", "PixelLoop", "none", True, 4.0, 5.0, 0.2, True), "peak_rss_mb": 500.0},
    ]
    recs[0]["timings"] = {"render": 0.1, "localize": 0.3}
    recs[1]["timings"] = {"render": 0.1, "localize": 0.5}
    row = speed_table(recs).iloc[0]
    assert row["steps_per_s"] == pytest.approx(20 / 1.0)
    assert row["localize_ms"] == pytest.approx(1e3 * 0.8 / 20)
    assert row["peak_rss_mb"] == 500.0


def test_agent_bench_separates_the_agent_from_the_simulator():
    from pixelloop_bench.bench.agent_bench import repeat_figures

    recs = [
        {"steps": 10, "success": True, "timings": {"render": 0.2, "features": 0.1}},
        {
            "steps": 30,
            "success": False,
            "timings": {"render": 0.2, "localize": 0.3, "control": 0.05},
            "agent_stats": {"perceived": 10},
        },
    ]
    f = repeat_figures(recs)
    assert (f["steps"], f["successes"]) == (40, 1)
    assert f["agent_steps_per_s"] == pytest.approx(40 / 0.45)
    assert f["loop_steps_per_s"] == pytest.approx(40 / 0.85)
    assert f["render_ms"] == pytest.approx(10.0)
    assert f["control_ms"] == pytest.approx(1e3 * 0.05 / 40)
    assert f["perceptions_per_step"] == pytest.approx(10 / 40)
    assert f["perception_ms"] == pytest.approx(1e3 * 0.4 / 10)  # control is not perception


def test_agent_bench_calibration_image_gives_the_live_matcher_full_work():
    """The machine-speed figure times the live feature extraction on a fixed image: it must be
    the same image every time and give the detector as many keypoints as a live view."""
    from pixelloop_bench.bench.agent_bench import calibration_image, calibration_view

    image = calibration_image()
    assert image.shape == (120, 160, 3) and image.dtype == np.uint8
    assert np.array_equal(image, calibration_image())
    view, matcher = calibration_view()
    assert np.array_equal(view.rgb, image)
    assert len(matcher.features(view).keypoints) == 700


PARENT = """
import multiprocessing, sys, time
from pixelloop_bench.eval.workers import exit_with_parent

def sleep_forever():
    exit_with_parent(interval=0.1)
    time.sleep(120)

if __name__ == "__main__":
    child = multiprocessing.get_context("spawn").Process(target=sleep_forever)
    child.start()
    print(child.pid, flush=True)
    time.sleep(120)
"""


def _running(pid: int) -> bool:
    """Whether a process runs (a zombie, dead but not yet reaped by its new parent, does not)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


def test_a_worker_ends_when_the_sweep_that_started_it_is_killed(tmp_path):
    """A sweep killed by SIGKILL (or SIGTERM) must not leave its workers running."""
    import signal
    import subprocess
    import sys
    import time

    if not Path("/proc/self/stat").exists():
        pytest.skip("needs /proc to tell a running process from a zombie")
    script = tmp_path / "parent.py"
    script.write_text(PARENT)
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    time.sleep(1.0)
    assert _running(child)  # alive while its parent is
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 30
    while _running(child):
        if time.monotonic() > deadline:
            os.kill(child, signal.SIGKILL)
            raise AssertionError("the worker outlived its parent by 30 s")
        time.sleep(0.1)


def test_workers_run_every_thread_pool_with_one_thread():
    """Two workers on two cores: a worker's BLAS (or OpenCV, torch) threads would compete with
    the other worker; OpenBLAS's idle threads even spin. Measured on val_0: 1.9x the episodes
    per hour with the limit, same trajectories."""
    from concurrent.futures import ProcessPoolExecutor

    import cv2
    from threadpoolctl import threadpool_info

    from pixelloop_bench.eval.workers import init_worker_process, worker_context

    with ProcessPoolExecutor(1, worker_context(), initializer=init_worker_process) as pool:
        pools = pool.submit(threadpool_info).result()
        opencv = pool.submit(cv2.getNumThreads).result()
    assert any(p["internal_api"] == "openblas" for p in pools)  # numpy's BLAS was seen
    assert {p["num_threads"] for p in pools} == {1}
    assert opencv == 1

"""Depth models, the backend registry and the precision measurement (the classical matcher
itself: test_classical.py)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from pixelloop_bench.perception.classical import ClassicalMatcher
from pixelloop_bench.perception.depth import (
    GTDepth,
    NoisyDepth,
    NoisyDepthParams,
    depth_edges,
    depth_model,
)
from pixelloop_bench.perception.precision import (
    evaluate_pairs,
    reprojection_errors,
    summarize,
    viewpoint_pairs,
    window_pairs,
    write_matching_report,
)
from pixelloop_bench.perception.registry import (
    DEPTH_MODELS,
    MATCHERS,
    get_depth_model,
    get_matcher,
    register_matcher,
)
from pixelloop_bench.perception.types import Matches
from pixelloop_bench.sim.camera import SensorSettings, backproject, project, transform

ADJACENT = [(i, i + 1) for i in range(0, 60, 6)]


# depth models ---------------------------------------------------------------------------------


def test_gt_depth_is_an_identity_copy():
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.5, 5.0, (12, 16)).astype(np.float32)
    depth[3, 4] = np.nan
    out = GTDepth()(depth, "x/0")
    np.testing.assert_array_equal(out, depth)
    out[0, 0] = -1.0
    assert depth[0, 0] != -1.0


def test_noisy_depth_is_deterministic_per_frame_id():
    depth = np.full((60, 80), 2.0, np.float32)
    model = NoisyDepth()
    a, b = model(depth, "run/3"), model(depth.copy(), "run/3")
    np.testing.assert_array_equal(a, b)
    other = model(depth, "run/4")
    both = np.isfinite(a) & np.isfinite(other)
    assert not np.allclose(a[both], other[both])
    assert not np.array_equal(np.isnan(a), np.isnan(NoisyDepth(seed=1)(depth, "run/3")))


def test_noisy_depth_is_the_same_in_another_process():
    code = (
        "import numpy as np; from pixelloop_bench.perception.depth import NoisyDepth; "
        "d = NoisyDepth()(np.full((30, 40), 3.0, np.float32), 'run/7'); "
        "print(repr(float(np.nansum(d))), int(np.isnan(d).sum()))"
    )
    here = NoisyDepth()(np.full((30, 40), 3.0, np.float32), "run/7")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    total, holes = out.stdout.split()
    assert float(total) == float(np.nansum(here)) and int(holes) == int(np.isnan(here).sum())


def test_noisy_depth_std_grows_with_the_square_of_depth():
    p = NoisyDepthParams()
    stds = {}
    for z in (1.0, 4.0):
        out = NoisyDepth(p)(np.full((200, 200), z, np.float32), f"flat/{z}")
        stds[z] = float(np.nanstd(out))
        expected = p.sigma_base + p.sigma_quadratic * z * z
        assert abs(stds[z] - expected) < 0.1 * expected
        assert abs(float(np.nanmean(out)) - z) < 0.01 * expected * 10
    assert stds[4.0] > 8 * stds[1.0]


def test_noisy_depth_drops_edges_and_out_of_range():
    depth = np.full((40, 60), 1.5, np.float32)
    depth[:, 30:] = 3.0  # a step: columns 29 and 30 are the edge
    depth[:5, :10] = 9.0  # beyond the far range
    depth[35:, :10] = 0.1  # nearer than the minimum range
    depth[20, 20] = np.nan  # no return stays no return
    out = NoisyDepth(speckle_prob=0.0)(depth, "edges/0")
    assert np.isnan(out[5:35, 29:31]).all()
    assert np.isnan(out[:5, :10]).all() and np.isnan(out[35:, :10]).all()
    assert np.isnan(out[20, 20])
    interior = out[8:32, 12:26]  # away from edges and out-of-range blocks
    assert np.isfinite(interior).sum() >= interior.size - 1
    near_edge = out[5:35, [28, 31]]  # dilation: some, not all, of the next columns drop out
    assert 0 < np.isnan(near_edge).mean() < 1


def test_depth_edges_ignore_a_floor_at_a_grazing_angle():
    rows = np.arange(120, dtype=np.float64)[:, None]
    floor = np.where(rows > 70, 0.9 * 80 / np.maximum(rows - 60, 1e-9), np.nan)
    floor = np.broadcast_to(floor, (120, 160)).astype(np.float32)  # z = h f / (v - cy)
    assert not depth_edges(floor, NoisyDepthParams().edge_threshold).any()


def test_noisy_params_are_validated():
    with pytest.raises(ValueError, match="min_range"):
        NoisyDepthParams(min_range=5.0, max_range=2.0)
    with pytest.raises(ValueError, match="speckle_prob"):
        NoisyDepthParams(speckle_prob=2.0)
    with pytest.raises(ValueError):
        NoisyDepth(NoisyDepthParams(), seed=3)


def test_depth_model_factory():
    assert isinstance(depth_model("gt"), GTDepth)
    noisy = depth_model("noisy", max_range=5.0, seed=2)
    assert noisy.name == "noisy" and noisy.params.max_range == 5.0 and noisy.params.seed == 2
    with pytest.raises(ValueError, match="gt, noisy"):
        depth_model("kinect")


# registry -------------------------------------------------------------------------------------


def test_registry_unknown_names_list_the_known_ones():
    with pytest.raises(ValueError, match="classical, gt"):
        get_matcher("superglue")
    with pytest.raises(ValueError, match="gt, noisy"):
        get_depth_model("lidar")


def test_registry_builds_and_registers(monkeypatch):
    monkeypatch.setattr(MATCHERS, "entries", dict(MATCHERS.entries))
    monkeypatch.setattr(DEPTH_MODELS, "entries", dict(DEPTH_MODELS.entries))
    m = get_matcher("classical", densify=False)
    assert isinstance(m, ClassicalMatcher) and m.params.densify is False
    assert get_matcher("gt").name == "gt"
    assert isinstance(get_depth_model("noisy", seed=4), NoisyDepth)
    register_matcher("sparse", "pixelloop_bench.perception.classical:ClassicalMatcher")
    assert get_matcher("sparse", detector="orb").params.detector == "orb"
    with pytest.raises(ValueError, match="module:Class"):
        register_matcher("bad", "no_colon_here")
    with pytest.raises(ValueError, match="already registered"):
        register_matcher("sparse", "pixelloop_bench.perception.depth:GTDepth")
    register_matcher("missing", "pixelloop_bench.perception.nowhere:Nothing")
    with pytest.raises(ImportError, match="missing"):
        get_matcher("missing")
    # a "module:Class" path needs no registration (worker processes see it too)
    path = "pixelloop_bench.perception.classical:ClassicalMatcher"
    assert get_matcher(path, detector="orb").params.detector == "orb"
    with pytest.raises(ImportError, match="nowhere"):
        get_matcher("pixelloop_bench.nowhere:Matcher")


def test_a_match_only_matcher_gets_the_two_stage_interface():
    from pixelloop_bench.perception.gt_matcher import GTMatcher
    from pixelloop_bench.perception.stages import Pairwise, two_stage

    classical = get_matcher("classical")
    assert two_stage(classical) is classical  # has features + match_features
    staged = two_stage(GTMatcher())
    assert isinstance(staged, Pairwise) and staged.uses_ground_truth and staged.name == "gt"
    seen = []

    class Mine:
        name = "mine"

        def match(self, a, b):
            seen.append((a, b))
            return Matches.empty()

    mine = two_stage(Mine())
    assert not mine.uses_ground_truth
    assert mine.features("view a") == "view a"
    assert len(mine.match_features("fa", "fb", "a", "b")) == 0 and seen == [("a", "b")]


# precision ------------------------------------------------------------------------------------


def test_reprojection_errors_measure_pixel_offsets(tiny_run):
    i, j = 10, 11
    intr = tiny_run.intrinsics
    pts = transform(
        np.linalg.inv(tiny_run.poses[j]) @ tiny_run.poses[i], backproject(tiny_run.depth(i), intr)
    )
    u, v = project(pts, intr)
    rows, cols = np.nonzero(
        np.isfinite(u) & (u > 5) & (u < intr.width - 6) & (v > 5) & (v < intr.height - 6)
    )
    pix_a = np.stack([cols, rows], 1).astype(np.int32)
    exact = np.stack([u[rows, cols], v[rows, cols]], 1)
    args = (tiny_run.poses[i], tiny_run.poses[j], tiny_run.depth(i), intr)
    rounded = Matches(pix_a, np.round(exact).astype(np.int32), np.ones(len(pix_a), np.float32))
    assert len(rounded) > 1000
    assert np.nanmax(reprojection_errors(rounded, *args)) <= 0.75
    shifted = Matches(pix_a, rounded.pixels_b + np.array([3, 4], np.int32), rounded.confidence)
    err = reprojection_errors(shifted, *args)
    assert np.nanmin(err) > 4.2 and np.nanmax(err) < 5.8
    no_depth = tiny_run.depth(i).copy()
    no_depth[rows[:7], cols[:7]] = np.nan
    assert np.isnan(reprojection_errors(rounded, *args[:2], no_depth, intr)).sum() == 7


def test_window_pairs():
    assert window_pairs(5, 3) == [
        (0, 1),
        (0, 2),
        (0, 3),
        (1, 2),
        (1, 3),
        (1, 4),
        (2, 3),
        (2, 4),
        (3, 4),
    ]
    assert window_pairs(7, 1, stride=3) == [(0, 1), (3, 4)]


def test_viewpoint_pairs_fall_in_their_bins():
    from types import SimpleNamespace

    from pixelloop_bench.sim.camera import camera_pose

    # 40 cameras 0.1 m apart along x, turning 3 degrees per frame
    poses = np.stack([camera_pose(0.1 * k, 0.0, math.radians(3 * k), 0.9) for k in range(40)])
    bins = viewpoint_pairs(SimpleNamespace(poses=poses), per_bin=4, min_gap=5)
    assert len(bins) == 12 and all(len(p) <= 4 for p in bins.values())
    # frame gap g: 0.1 g metres and 3 g degrees apart
    assert {j - i for i, j in bins["view 0.5-1 m 0-20 deg"]} <= {5, 6}
    assert {j - i for i, j in bins["view 1-1.5 m 20-40 deg"]} <= {10, 11, 12, 13}
    assert bins["view 0-0.5 m 0-20 deg"] == []  # closer than 0.5 m is closer than 5 frames
    assert bins["view 1.5-2.5 m 0-20 deg"] == []  # 15 frames apart is 45 degrees
    assert len(bins["view 1.5-2.5 m 40-60 deg"]) == 4
    for name, pairs in bins.items():
        for i, j in pairs:
            assert j - i >= 5, name


def test_evaluate_and_summarize(tiny_run):
    per = evaluate_pairs(ClassicalMatcher(), tiny_run, [(0, 1), (20, 22)], NoisyDepth())
    assert list(per["i"]) == [0, 20] and (per["ms"] > 0).all()
    assert (per["judged"] + per["no_gt_depth"] == per["matches"]).all()
    s = summarize(per)
    assert list(s["scene"]) == [tiny_run.scene_name, "all"]
    assert 0.9 <= s["precision"].iloc[0] <= 1.0


def test_write_matching_report(tmp_path, cache_dir, tiny_run):
    summary = write_matching_report(
        "r1",
        [tiny_run.scene_name],
        SensorSettings(),
        out_root=tmp_path,
        cache_dir=cache_dir,
        stride=30,
        max_gap=1,
        loops_per_scene=2,
        matcher_params={"ratio": 0.9},
    )
    out = tmp_path / "r1"
    assert sorted(p.name for p in out.iterdir()) == ["matching.csv", "matching.md"]
    assert tiny_run.scene_name in (out / "matching.csv").read_text()
    report = (out / "matching.md").read_text()
    assert "| scene | kind |" in report
    assert (
        "Matcher settings: ratio=0.9 (" in report and "every 30th frame with its next 1" in report
    )
    window = summary[(summary["scene"] == "all") & (summary["kind"] == "window")]
    assert window["precision"].iloc[0] >= 0.9

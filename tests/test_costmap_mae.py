"""Costmap MAE and IoU of the lowest-k% masks, the table and the geodesic reference."""

from __future__ import annotations

import cv2
import numpy as np
import pandas as pd
import pytest

from pixelloop_bench.eval.costmap_mae import (
    frame_scores,
    lowest_mask,
    markdown_table,
    summarise,
)


def test_lowest_mask_threshold_and_ties():
    costs = np.array([5.0, 1.0, 3.0, 2.0, 4.0, 6.0, 7.0, 8.0, 9.0, 10.0])
    assert lowest_mask(costs, 30).tolist() == [c <= 3 for c in costs]  # ceil(3) = 3 pixels
    assert lowest_mask(costs, 5).sum() == 1  # ceil(0.5) = 1 pixel
    assert lowest_mask(costs, 15).sum() == 2  # ceil(1.5) = 2 pixels
    tied = np.array([1.0, 1.0, 1.0, 2.0])
    assert lowest_mask(tied, 25).tolist() == [True, True, True, False]  # ties included
    assert lowest_mask(np.zeros(0), 50).shape == (0,)


def test_mae_and_iou_on_hand_computed_masks():
    pred = np.array([[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, np.inf, np.nan]])
    ref = np.array([[2.0, 1.0, 6.0, 5.0], [3.0, 4.0, 1.0, 1.0]])
    # Valid: the 6 finite-in-both pixels. 50%: 3 lowest of each.
    # pred mask: 1, 2, 3 -> [T T T F F F]; ref (2 1 6 5 3 4) -> [T T F F T F]
    scores = frame_scores(pred, ref, ks=(50, 15))
    mae, iou = scores[50]
    assert mae == pytest.approx(2 / 6)  # they disagree on pixels 3 and 5
    assert iou == pytest.approx(2 / 4)
    # 15%: ceil(0.9) = 1 pixel each: pred -> pixel 1, ref -> pixel 2.
    assert scores[15] == (pytest.approx(2 / 6), pytest.approx(0.0))
    assert frame_scores(np.full((2, 2), np.inf), ref[:, :2]) is None
    same = frame_scores(ref, ref)
    assert all(m == 0 and i == 1 for m, i in same.values())


def test_summary_and_table_layout():
    rows = []
    for loops, base in (("None", 0.3), ("GT-Covisibility", 0.1)):
        for ref in ("geodesic", "gt-correspondence"):
            for frame, extra in enumerate((0.0, 0.2, 0.1)):
                for k in (5, 50):
                    rows.append(
                        dict(
                            loops=loops,
                            reference=ref,
                            scene="s",
                            goal="g",
                            frame=frame,
                            k=k,
                            mae=base + extra,
                            iou=1 - base,
                        )
                    )
    rows.append(
        dict(
            loops="None",
            reference="geodesic",
            scene="s",
            goal="g",
            frame=3,
            k=None,
            mae=None,
            iou=None,
        )
    )
    summary = summarise(pd.DataFrame(rows))
    first = summary.iloc[0]
    assert (first["loops"], first["reference"], first["k"]) == ("None", "geodesic", 5)
    assert first["mae_mean"] == pytest.approx(0.4) and first["mae_median"] == pytest.approx(0.4)
    assert first["frames"] == 3 and first["skipped_frames"] == 1
    text = markdown_table(summary, "t")
    lines = text.splitlines()
    assert lines[2].startswith("| Loop closures | geodesic 5% | geodesic 50% |")
    assert lines[4].startswith("| None | 0.400 / 0.400")
    assert lines[5].startswith("| GT-Covisibility | 0.200 / 0.200")


def test_geodesic_reference_on_tiny_scene(tiny_scene, cache_dir):
    from pixelloop_bench.mapping.maprun import load_map_run
    from pixelloop_bench.sim.camera import SensorSettings
    from pixelloop_bench.topo.reference import GeodesicSnap, geodesic_costmaps

    run = load_map_run(tiny_scene, SensorSettings(80, 60), cache_dir=cache_dir)
    snap = GeodesicSnap.build(tiny_scene, run)
    x, y = run.states[5, :2]
    costs = geodesic_costmaps(tiny_scene, snap, (x, y, 0.0))
    assert costs.shape == (len(run), 60, 80)
    floor = costs[5][-1]  # bottom row: the floor just in front of the camera
    assert np.isfinite(floor).all() and floor.max() < 2.0
    assert np.isnan(costs[5][np.isnan(run.depth(5))]).all()
    # Farther along the route is farther away.
    assert np.nanmedian(costs[len(run) // 2]) > np.nanmedian(costs[5])


def test_costmap_mae_table_and_pictures_on_a_tiny_scene(tiny_scene, cache_dir, tmp_path):
    """End to end with the GT-correspondence backend: the GT-Covisibility row is its own
    GT-correspondence reference (MAE 0), the no-loop map differs from it, and the picture has
    one column per costmap."""
    from pixelloop_bench.eval.costmap_mae import write_costmap_mae
    from pixelloop_bench.eval.maps import run_loops
    from pixelloop_bench.mapping.maprun import load_map_run
    from pixelloop_bench.sim.camera import SensorSettings

    sensor = SensorSettings(160, 120)
    run = load_map_run(tiny_scene, sensor, cache_dir=cache_dir)
    loops = run_loops("gt-covisibility", run, "gt", cache_dir).as_tuples()
    assert loops
    sets = {"None": {"tiny_ring": []}, "GT-Covisibility": {"tiny_ring": loops}}
    summary = write_costmap_mae(
        "t",
        ["tiny_ring"],
        sensor,
        "gt",
        "gt",
        sets,
        "smoke",
        tmp_path,
        cache_dir=cache_dir,
        log=lambda *_: None,
    )
    mae = summary.set_index(["loops", "reference", "k"])["mae_mean"]
    for k in (5, 15, 30, 50):
        assert mae["GT-Covisibility", "gt-correspondence", k] == 0.0
    assert mae["None", "gt-correspondence", 50] > 0.0
    text = (tmp_path / "t" / "costmap_mae.md").read_text()
    assert "### Map sizes" in text and "| tiny_ring | GT-Covisibility |" in text
    (picture,) = (tmp_path / "t" / "costmaps").glob("tiny_ring-*.png")
    img = cv2.imread(str(picture))
    assert img.shape[1] == 5 * (sensor.width + 2)  # rgb, geodesic, gt-correspondence, 2 maps


def test_scenes_scored_in_workers_give_the_same_rows(cache_dir):
    """Two tiny scenes, in one process and in two workers: the same rows in scene order."""
    import pandas as pd

    from pixelloop_bench.eval.costmap_mae import costmap_mae
    from pixelloop_bench.sim.camera import SensorSettings

    scenes = ["tiny_ring", "tiny_corridor"]
    sets = {"None": {name: [] for name in scenes}}
    args = (scenes, SensorSettings(160, 120), "gt", "gt", sets, "smoke")
    lines: list[str] = []
    serial = costmap_mae(*args, cache_dir=cache_dir, log=lambda *_: None)
    pooled = costmap_mae(*args, cache_dir=cache_dir, log=lines.append, workers=2)
    assert list(pd.unique(serial["scene"])) == scenes
    pd.testing.assert_frame_equal(serial, pooled)
    assert [line.split(" ")[0] for line in lines] == scenes  # the workers' log, in order


def test_the_object_map_gets_its_own_rows(tiny_scene, cache_dir, tmp_path):
    """With `object_map`, each loop source also scores the object-level map built from its
    pixel map: one painted cost per region, so it agrees less with the geodesic reference
    than the pixel map does, and it is not its own GT-correspondence reference."""
    from pixelloop_bench.eval.costmap_mae import costmap_mae, summarise
    from pixelloop_bench.eval.maps import run_loops
    from pixelloop_bench.mapping.maprun import load_map_run
    from pixelloop_bench.sim.camera import SensorSettings

    sensor = SensorSettings(160, 120)
    run = load_map_run(tiny_scene, sensor, cache_dir=cache_dir)
    loops = run_loops("gt-covisibility", run, "gt", cache_dir).as_tuples()
    sets = {"GT-Covisibility": {"tiny_ring": loops}}
    args = (["tiny_ring"], sensor, "gt", "gt", sets, "smoke")
    frames = costmap_mae(*args, cache_dir=cache_dir, log=lambda *_: None, object_map={})
    summary = summarise(frames)
    assert list(summary["loops"].cat.categories) == [
        "GT-Covisibility",
        "GT-Covisibility, object map",
    ]
    mae = summary.set_index(["loops", "reference", "k"])["mae_mean"]
    counts = summary.set_index(["loops", "reference", "k"])["frames"]
    for ref in ("geodesic", "gt-correspondence"):
        for k in (5, 15, 30, 50):
            assert (
                counts["GT-Covisibility, object map", ref, k] == counts["GT-Covisibility", ref, k]
            )
    for k in (5, 15, 30, 50):  # 0.26 against 0.08 at 5 %, 0.44 against 0.30 at 50 % (written)
        assert (
            mae["GT-Covisibility, object map", "geodesic", k]
            > mae["GT-Covisibility", "geodesic", k]
        )
        assert mae["GT-Covisibility, object map", "gt-correspondence", k] > 0.1

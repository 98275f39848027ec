"""Loop sources: the oracle and the detector on the tiny ring scene, the file source's errors,
selection rules, knobs, caching and the quality report."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from pixelloop_bench.loops import (
    LoopFileError,
    LoopPairs,
    get_loop_source,
    load_loop_pairs,
    loops_for_run,
    read_pairs_file,
    save_loop_pairs,
    select_loops,
)
from pixelloop_bench.loops.cache import cache_key, cache_path
from pixelloop_bench.loops.detected import (
    DetectedLoops,
    DetectedParams,
    extract_features,
    select_detected,
    verify_candidates,
)
from pixelloop_bench.loops.gt_covisibility import (
    CovisibilityParams,
    _GTFrames,
    pose_candidates,
)
from pixelloop_bench.loops.quality import recalled_pairs, write_loop_report
from pixelloop_bench.loops.vocabulary import check_training_scene, load_vocabulary
from pixelloop_bench.mapping.maprun import load_map_run
from pixelloop_bench.perception.registry import get_depth_model
from pixelloop_bench.perception.views import map_view
from pixelloop_bench.sim.camera import SensorSettings

SENSOR = SensorSettings(160, 120)
FAST = {"max_candidates": 200}  # the ring's return loop is among its most similar pairs


@pytest.fixture(scope="module")
def ring_run(tiny_scene, cache_dir):
    return load_map_run(tiny_scene, SENSOR, cache_dir=cache_dir)


@pytest.fixture(scope="module")
def oracle(ring_run, cache_dir) -> LoopPairs:
    return loops_for_run(get_loop_source("gt-covisibility"), ring_run, cache_dir)


@pytest.fixture(scope="module")
def detected(ring_run, cache_dir) -> LoopPairs:
    return loops_for_run(get_loop_source("detected", **FAST), ring_run, cache_dir)


@pytest.fixture(scope="module")
def ring_features(ring_run):
    params = DetectedParams(**FAST)
    depth = get_depth_model("noisy")
    views = (map_view(ring_run, i, depth) for i in range(len(ring_run)))
    return extract_features(views, load_vocabulary(), params)


def return_pairs(run) -> list[tuple[int, int]]:
    """Frames where the route comes back to an earlier place with the same heading, at least
    20 frames later (a revisit, not a look-around)."""
    st = run.states
    out = []
    for j in range(len(st)):
        for i in range(j - 20):
            dyaw = abs((st[i, 2] - st[j, 2] + np.pi) % (2 * np.pi) - np.pi)
            if np.hypot(*(st[i, :2] - st[j, :2])) < 0.3 and dyaw < np.radians(20):
                out.append((i, j))
    return out


def room_shares(scene, run) -> np.ndarray:
    """(N, rooms) share of each frame's pixels showing each room's bodies."""
    rooms = np.array([b["room"] for b in scene.bodies])
    n_rooms = rooms.max() + 1
    out = []
    for i in range(len(run)):
        inst = run.instance(i)
        seen = rooms[inst[inst >= 0]]
        out.append(np.bincount(seen, minlength=n_rooms) / inst.size)
    return np.array(out)


def assert_selection_rules(pairs: np.ndarray, radius: int = 3, cap: int = 3) -> None:
    assert (pairs[:, 0] < pairs[:, 1]).all()
    for a in range(len(pairs)):
        for b in range(a + 1, len(pairs)):
            near = np.abs(pairs[a] - pairs[b]) <= radius
            assert not near.all(), f"{pairs[a]} and {pairs[b]} are within +-{radius}"
    counts = np.bincount(pairs.ravel())
    assert counts.max() <= cap


# --- the oracle ---


def test_oracle_finds_the_return_to_the_start(ring_run, oracle):
    returns = return_pairs(ring_run)
    assert returns, "the tiny ring's route should come back to an earlier place"
    assert recalled_pairs(np.array(returns), oracle.pairs).any()
    assert (np.diff(oracle.pairs, axis=1) > 20).any()  # a loop that is not a look-around
    assert (np.diff(oracle.pairs, axis=1) > 3).all()


def test_oracle_has_no_loop_between_frames_seeing_different_rooms(tiny_scene, ring_run, oracle):
    shares = room_shares(tiny_scene, ring_run)
    for i, j in oracle.pairs:
        assert np.minimum(shares[i], shares[j]).sum() > 0.2, (i, j)
    params = CovisibilityParams()
    frames = _GTFrames(ring_run, params)
    need = params.min_common_at(SENSOR.width, SENSOR.height)
    cross = [
        (i, j)
        for i, j in pose_candidates(ring_run.poses, params)
        if np.minimum(shares[i], shares[j]).sum() < 0.02
    ]
    assert cross, "the pose gate alone should pass some pairs that see different rooms"
    for i, j in cross:
        assert min(frames.common(i, j), frames.common(j, i)) < need, (i, j)
        assert (i, j) not in oracle.as_tuples()


def test_oracle_selection_rules_and_scaling(oracle):
    assert_selection_rules(oracle.pairs)
    assert oracle.stats["min_common"] == 250  # 1,000 at 320x240, scaled with pixel count
    assert (oracle.scores >= 250).all()
    assert CovisibilityParams().min_common_at(640, 480) == 4000


# --- the detector ---


def test_detected_finds_the_return_loop(ring_run, oracle, detected):
    assert len(detected) > 0
    assert recalled_pairs(np.array(return_pairs(ring_run)), detected.pairs).any()
    assert recalled_pairs(oracle.pairs, detected.pairs).sum() >= 3
    assert_selection_rules(detected.pairs)
    assert (detected.scores > detected.params["covisibility_threshold"]).all()
    assert "seq-VLAD" in detected.params["label"]


def test_detector_refuses_ground_truth_views(ring_run):
    view = map_view(ring_run, 0, get_depth_model("noisy"), ground_truth=True)
    with pytest.raises(ValueError, match="ground truth"):
        DetectedLoops(DetectedParams(**FAST)).detect_views([view])


def test_knobs_take_effect(ring_features):
    memo: dict = {}
    base = DetectedParams(max_candidates=100, odometry_gap=0)  # place recognition alone

    def run(**changes):
        params = replace(base, **changes)
        cand, scores, stats = verify_candidates(ring_features, params, memo)
        return cand, scores, select_detected(cand, scores, params)[0], stats

    cand, scores, pairs, stats = run()
    assert len(pairs) > 0
    strict_sim = run(similarity_threshold=0.9)[3]
    assert strict_sim["similar_candidates"] < stats["similar_candidates"]
    assert len(run(covisibility_threshold=0.6)[2]) < len(pairs)
    wide = run(exclusion_radius=15)[0]
    assert (np.diff(wide, axis=1) > 15).all() and (np.diff(cand, axis=1) <= 15).any()
    one = run(window=1)[0]
    assert {tuple(p) for p in one.tolist()} != {tuple(p) for p in cand.tolist()}
    assert len(run(max_per_image=1)[2]) <= len(pairs)
    assert np.bincount(run(max_per_image=1)[2].ravel()).max() == 1


def test_knobs_are_validated_recorded_and_keyed():
    for bad in (
        {"window": 4},
        {"window": 0},
        {"similarity_threshold": 1.5},
        {"covisibility_threshold": -0.1},
        {"exclusion_radius": -1},
    ):
        with pytest.raises(ValueError):
            DetectedParams(**bad)
    with pytest.raises(ValueError, match="allowed: similarity_threshold"):
        get_loop_source("detected", similarity=0.5)
    default = get_loop_source("detected")
    other = get_loop_source("detected", window=3, similarity_threshold=0.5)
    assert other.describe()["window"] == 3 and other.describe()["similarity_threshold"] == 0.5
    assert cache_key(default) != cache_key(other)
    assert cache_key(get_loop_source("gt-covisibility")) != cache_key(
        get_loop_source("gt-covisibility", tolerance=0.02)
    )


# --- selection ---


def test_suppression_keeps_the_best_and_rejects_near_pairs():
    pairs = np.array([[10, 50], [12, 52], [13, 60], [10, 54], [14, 47]])
    scores = np.array([5.0, 9.0, 1.0, 3.0, 2.0])
    kept = pairs[select_loops(pairs, scores, radius=3, max_per_image=3)]
    # (12, 52) is best; (10, 50) and (10, 54) are within 3 of it on both sides, (14, 47) is 5
    # away on one side and (13, 60) 8 away
    assert kept.tolist() == [[12, 52], [14, 47], [13, 60]]


def test_suppression_per_image_cap():
    pairs = np.array([[10, 30], [10, 40], [10, 50], [10, 60], [10, 70], [20, 70]])
    scores = np.array([6.0, 5.0, 4.0, 3.0, 2.0, 1.0])
    kept = pairs[select_loops(pairs, scores, radius=3, max_per_image=3)]
    assert kept.tolist() == [[10, 30], [10, 40], [10, 50], [20, 70]]
    kept = pairs[select_loops(pairs, scores, radius=3, max_per_image=1)]
    assert kept.tolist() == [[10, 30], [20, 70]]


# --- files, registry, cache ---


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("1 2\n3\n", r":2: expected two frame indices"),
        ("1 2 3\n", r":1: expected two frame indices"),
        ("1 x\n", r":1: frame indices must be integers"),
        ("1 2.5\n", r":1: frame indices must be integers"),
        ("# c\n1 64\n", r":2: frame index 64 out of range \(0\.\.63\)"),
        ("-1 5\n", r":1: frame index -1 out of range"),
        ("7 7\n", r":1: self-pair 7 7"),
        ("1 9\n\n9 1\n", r":3: duplicate pair 1 9 \(first on line 1\)"),
    ],
)
def test_file_source_rejects_malformed_input(tmp_path, text, message):
    path = tmp_path / "pairs.txt"
    path.write_text(text)
    with pytest.raises(LoopFileError, match=message) as err:
        read_pairs_file(path, n_frames=64)
    assert str(path) in str(err.value)


def test_file_source_reads_a_valid_file(tmp_path, ring_run):
    path = tmp_path / "mine.txt"
    path.write_text("# my loops\n3 40  # a comment\n\n50 2\n")
    loops = get_loop_source("file", path=path).detect(ring_run)
    assert loops.as_tuples() == [(3, 40), (2, 50)]
    assert loops.source == "file" and loops.run_key == ring_run.key
    path.write_text(f"1 {len(ring_run)}\n")
    with pytest.raises(LoopFileError, match=rf"mine\.txt:1: .*out of range.*{ring_run.key}"):
        get_loop_source("file", path=path).detect(ring_run)


def test_registry_names_known_sources(ring_run):
    with pytest.raises(ValueError, match="known: detected, file, gt-covisibility, none"):
        get_loop_source("oracle")
    assert len(get_loop_source("none").detect(ring_run)) == 0
    with pytest.raises(ValueError, match="takes no parameters"):
        get_loop_source("none", radius=3)


def test_save_load_roundtrip(tmp_path):
    loops = LoopPairs(
        np.array([[1, 9], [4, 30]]), np.array([0.5, 0.25]), "detected", {"window": 5}, "run-x"
    )
    path = tmp_path / "loops.txt"
    save_loop_pairs(path, loops)
    back = load_loop_pairs(path)
    assert back.as_tuples() == loops.as_tuples()
    np.testing.assert_allclose(back.scores, loops.scores)
    assert (back.source, back.params, back.run_key) == ("detected", {"window": 5}, "run-x")
    assert json.loads(path.with_suffix(".json").read_text())["params"] == {"window": 5}
    assert read_pairs_file(path).tolist() == [[1, 9], [4, 30]]  # plain `i j` lines


def test_loops_are_cached_per_run_and_params(ring_run, oracle, cache_dir):
    source = get_loop_source("gt-covisibility")
    path = cache_path(source, ring_run, cache_dir)
    assert path.exists() and path.with_suffix(".json").exists()
    assert path.parent.name == ring_run.key and path.parent.parent.name == "loops"
    again = loops_for_run(source, ring_run, cache_dir)
    assert again.as_tuples() == oracle.as_tuples()
    assert again.params == source.describe()


def test_vocabulary_is_never_learned_on_benchmark_scenes():
    with pytest.raises(ValueError, match="bench_0 is a benchmark scene"):
        check_training_scene("benchmark", "bench_0")
    vocab = load_vocabulary()
    assert 16 <= vocab.size <= 256
    assert all(r["run"].startswith(("val_", "train_")) for r in vocab.meta["runs"])


# --- quality ---


def test_recall_counts_pairs_within_three_frames():
    oracle = np.array([[10, 50], [100, 200]])
    assert recalled_pairs(oracle, np.array([[13, 47]])).tolist() == [True, False]
    assert recalled_pairs(oracle, np.array([[14, 50], [100, 204]])).tolist() == [False, False]


def test_loop_report_writes_table_and_pictures(tmp_path, tiny_scene, ring_run, cache_dir):
    out = write_loop_report(
        "t", [tiny_scene.name], SENSOR, out_root=tmp_path, cache_dir=cache_dir, detected_params=FAST
    )
    csv = (out / "loops.csv").read_text().splitlines()
    assert csv[0].startswith("scene,source,depth,frames,pairs,correct,precision")
    assert any(line.startswith(f"{tiny_scene.name},detected,noisy") for line in csv)
    assert any(line.startswith("overall,gt-covisibility") for line in csv)
    assert "Loop quality" in (out / "loops.md").read_text()
    assert (out / "loops" / f"{tiny_scene.name}.png").stat().st_size > 1000


# --- geometry ---


def test_dense_reprojection_on_a_synthetic_wall():
    from pixelloop_bench.loops.geometry import (
        common_points_3d,
        consistent_depth_fraction,
        unit_rays,
        valid_depth,
    )

    intr = SENSOR.intrinsics
    rays = unit_rays(intr)
    wall = np.full((intr.height, intr.width), 2.0, np.float32)  # a wall 2 m ahead
    valid = valid_depth(wall, 0.1, 10.0)
    same = np.eye(4)
    assert common_points_3d(wall, wall, valid, valid, rays, same, intr, 0.01) == valid.sum()
    assert consistent_depth_fraction(wall, wall, valid, valid, rays, same, intr, 0.02, 0.01) == 1
    back = np.eye(4)
    back[2, 3] = 0.5  # b stands 0.5 m further back: a's view fills the middle of b's
    frac = consistent_depth_fraction(wall, wall + 0.5, valid, valid, rays, back, intr, 0.02)
    assert 0.95 < frac <= 1.0
    assert consistent_depth_fraction(wall, wall, valid, valid, rays, back, intr, 0.02) == 0
    side = np.eye(4)
    side[0, 3] = 0.3125  # a sideways step of 12.5 px: every point lands 1.25 cm off a pixel ray
    lateral = consistent_depth_fraction(wall, wall, valid, valid, rays, side, intr, 0.02, 0.01)
    plain = consistent_depth_fraction(wall, wall, valid, valid, rays, side, intr, 0.02)
    assert 0.5 < plain < 1 and lateral < 0.2 * plain  # (oblique rays: a bit nearer)

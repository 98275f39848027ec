"""The map frames' keypoints kept on disk for the live matcher (`agents/map_keypoints`)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from map_frames import ImageRun, textured

from pixelloop_bench.agents.localization import LocalizerConfig, VisualLocalizer
from pixelloop_bench.agents.map_keypoints import (
    build_map_keypoints,
    keypoints_file,
    load_map_keypoints,
)
from pixelloop_bench.perception.classical import ClassicalMatcher
from pixelloop_bench.perception.stages import Pairwise
from pixelloop_bench.perception.types import View


def _view(run: ImageRun, i: int) -> View:
    return View(run.rgb(i), np.ones((120, 160), np.float32), run.intrinsics, f"run/{i}")


RGBS = [textured(0), textured(1), np.full((120, 160, 3), 90, np.uint8), textured(2)]


@pytest.mark.parametrize("detector", ["sift", "orb"])
def test_features_from_stored_keypoints_equal_those_computed(tmp_path, detector):
    run, matcher = ImageRun(RGBS), ClassicalMatcher(detector=detector, max_features=300)
    path = build_map_keypoints(run, matcher, tmp_path)
    assert path == keypoints_file(run, matcher, tmp_path) and path.exists()
    with np.load(path) as data:
        assert data["descriptors"].dtype == np.uint8  # SIFT's whole numbers kept as bytes
        assert list(data["counts"] > 0) == [True, True, False, True]
    stored = load_map_keypoints(run, matcher, tmp_path)
    assert len(stored) == len(run) and stored[0][1].dtype == np.uint8  # a quarter of floats
    for i, keypoints in enumerate(stored):
        a, b = matcher.features(_view(run, i)), matcher.features(_view(run, i), keypoints)
        for name in ("keypoints", "descriptors", "grey", "texture"):
            x, y = getattr(a, name), getattr(b, name)
            assert x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y), (i, name)


def test_the_file_is_named_by_the_matcher_settings(tmp_path):
    run = ImageRun(RGBS[:1])
    a = keypoints_file(run, ClassicalMatcher(max_features=300), tmp_path)
    b = keypoints_file(run, ClassicalMatcher(max_features=700), tmp_path)
    assert a != b and a == keypoints_file(run, ClassicalMatcher(max_features=300), tmp_path)
    assert load_map_keypoints(run, ClassicalMatcher(max_features=700), tmp_path) is None


def test_a_matcher_without_keypoints_is_not_stored(tmp_path):
    matcher = Pairwise(SimpleNamespace(name="pairs", match=lambda a, b: None))
    assert build_map_keypoints(ImageRun(RGBS), matcher, tmp_path) is None
    assert load_map_keypoints(ImageRun(RGBS), matcher, tmp_path) is None
    assert not (tmp_path / "localization").exists()


def test_a_file_for_another_run_length_is_refused(tmp_path):
    matcher = ClassicalMatcher(max_features=300)
    build_map_keypoints(ImageRun(RGBS), matcher, tmp_path)
    with pytest.raises(ValueError, match=r"keypoints-.*\.npz: counts: 4 frames, the map run has 3"):
        load_map_keypoints(ImageRun(RGBS[:3]), matcher, tmp_path)


class _Counting(ClassicalMatcher):
    """A classical matcher that counts its keypoint detections."""

    def __init__(self, **kw) -> None:
        super().__init__(**kw)
        self.detections = 0

    def __repr__(self) -> str:  # the same file as the plain matcher's
        return f"ClassicalMatcher({self.params})"

    def keypoints(self, rgb):
        self.detections += 1
        return super().keypoints(rgb)


def test_the_localizer_describes_map_frames_from_the_file_when_it_exists(tmp_path):
    run = ImageRun(RGBS)
    plain = ClassicalMatcher(max_features=300)
    navmap = SimpleNamespace(run=run, shared={}, cache_dir=tmp_path, view=lambda i: _view(run, i))
    counting = _Counting(max_features=300)
    VisualLocalizer(navmap, counting, LocalizerConfig()).map_features(1)
    assert counting.detections == 1  # no file: described on first use

    build_map_keypoints(run, plain, tmp_path)
    navmap.shared.clear()
    counting = _Counting(max_features=300)
    loc = VisualLocalizer(navmap, counting, LocalizerConfig())
    for i in range(len(run)):
        f = loc.map_features(i)
        np.testing.assert_array_equal(f.descriptors, plain.features(_view(run, i)).descriptors)
    assert counting.detections == 0


def test_eval_prepares_the_pixelloop_agents_map_keypoints(tmp_path):
    from pixelloop_bench.agents.live_matchers import sparse_live_matcher
    from pixelloop_bench.agents.registry import load_agent_spec, make_agent
    from pixelloop_bench.eval.pipeline import prepare_agents
    from pixelloop_bench.paths import repo_root

    spec = load_agent_spec(repo_root() / "baselines" / "pixelloop.yaml")
    run = ImageRun(RGBS)
    prepare_agents(run, [spec], tmp_path)
    matcher = sparse_live_matcher(spec.matcher, make_agent(spec).live_matcher)
    assert matcher.params.max_features == 700 and not matcher.params.densify
    assert keypoints_file(run, matcher, tmp_path).exists()


def test_a_damaged_keypoints_file_is_refused_with_a_warning_and_rebuilt(tmp_path, capsys):
    run, matcher = ImageRun(RGBS), ClassicalMatcher(max_features=300)
    path = build_map_keypoints(run, matcher, tmp_path)
    stored = load_map_keypoints(run, matcher, tmp_path)
    path.write_bytes(path.read_bytes()[:100])  # truncated: a BadZipFile before
    capsys.readouterr()
    assert load_map_keypoints(run, matcher, tmp_path) is None  # the agent describes live
    err = capsys.readouterr().err
    assert f"{path}: damaged" in err and "rebuilding" in err
    assert build_map_keypoints(run, matcher, tmp_path) == path
    again = load_map_keypoints(run, matcher, tmp_path)
    assert all(np.array_equal(a[1], b[1]) for a, b in zip(stored, again, strict=True))

"""The visual localizer's choice of candidates: tracking window, relocalization, global search.

A fake map of 100 frames and a fake matcher that only matches the frames of a chosen set;
a fake global descriptor ranks the frames by closeness to a chosen frame.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from pixelloop_bench.agents.live_matchers import live_matchers
from pixelloop_bench.agents.localization import LocalizerConfig, VisualLocalizer
from pixelloop_bench.perception.classical import ClassicalMatcher

N_FRAMES = 100


class FakeMatcher:
    """Matches the live view to frame f with 20 matches when f is in `matching`, else none."""

    def __init__(self) -> None:
        self.matching: set[int] = set()
        self.tried: list[int] = []

    def features(self, view):
        return view

    def match_features(self, fa, fb, a, b):
        self.tried.append(b)
        return [0] * 20 if b in self.matching else []


class FakeDescriptors:
    """Similarity falls with the frame distance from `near`."""

    def __init__(self) -> None:
        self.near = 0

    def similarity(self, rgb, frames):
        return -np.abs(np.asarray(frames) - self.near).astype(float)


def make_localizer(**config) -> tuple[VisualLocalizer, FakeMatcher, FakeDescriptors]:
    navmap = SimpleNamespace(
        run=range(N_FRAMES),
        shared={},
        loop_partners={},
        view=lambda i: i,
        cache_dir=None,
    )
    matcher = FakeMatcher()
    loc = VisualLocalizer(navmap, matcher, LocalizerConfig(**config))
    descriptors = FakeDescriptors()
    loc._shared["dense-vlad"] = descriptors
    return loc, matcher, descriptors


LIVE = SimpleNamespace(rgb=None)


def localize(loc: VisualLocalizer, matcher: FakeMatcher) -> list[int]:
    """Frames tried by one localization step."""
    matcher.tried.clear()
    loc.localize(LIVE, None)
    return list(matcher.tried)


def test_first_step_verifies_the_best_retrieved_frames():
    loc, matcher, desc = make_localizer(retrieve=4)
    desc.near = 50
    assert sorted(localize(loc, matcher)) == [48, 49, 50, 51]
    assert loc.global_searches == 1


def test_tracking_verifies_the_reference_and_the_window_in_turn():
    loc, matcher, _ = make_localizer(window=2, verify=2)
    loc.reference = 40
    matcher.matching = set(range(N_FRAMES))
    seen = set()
    for _ in range(4):
        tried = localize(loc, matcher)
        assert len(tried) == 2 and tried[0] == 40
        seen.update(tried)
    assert seen == {38, 39, 40, 41, 42}  # the whole window within 4 steps
    assert loc.global_searches == 0


def test_relocalization_verifies_the_best_ranked_frames_of_the_widened_window():
    loc, matcher, desc = make_localizer(window=2, verify=2, relocalize=3, lost_after=10)
    loc.reference = 40
    desc.near = 44  # the robot is near frame 44, outside the first window
    matcher.matching = {44}
    assert 44 not in localize(loc, matcher)  # tracking: window 38..42, nothing matches
    assert loc.window == 4
    tried = localize(loc, matcher)  # relocalizing: window 36..44 ranked by the descriptor
    assert sorted(tried) == [42, 43, 44]
    assert loc.failures == 0 and loc.window == 2


def test_without_relocalize_the_widened_window_is_taken_in_turn():
    loc, matcher, desc = make_localizer(window=2, verify=2, lost_after=10)
    loc.reference = 40
    desc.near = 44
    localize(loc, matcher)
    tried = localize(loc, matcher)
    assert len(tried) == 2 and tried[0] == 40


def test_lost_localizer_searches_globally_every_few_perceptions():
    loc, matcher, desc = make_localizer(
        window=2, verify=2, retrieve=3, lost_after=2, global_every=3
    )
    loc.reference = 40
    desc.near = 90
    kinds = []
    for _ in range(6):
        tried = localize(loc, matcher)
        kinds.append("global" if sorted(tried) == [89, 90, 91] else "window")
    assert kinds == ["window", "window", "global", "window", "window", "global"]
    assert loc.global_searches == 2


def test_relocalization_and_global_search_rank_by_their_own_place_descriptors():
    loc, matcher, dense = make_localizer(
        window=2,
        verify=2,
        retrieve=3,
        relocalize=3,
        lost_after=10,
        relocalize_with="coarse-dense-vlad",
    )
    coarse = FakeDescriptors()
    loc._shared["coarse-dense-vlad"] = coarse
    dense.near, coarse.near = 80, 44  # they disagree: each search shows which it used
    assert sorted(localize(loc, matcher)) == [79, 80, 81]  # first step: global, dense-vlad
    loc.reference = 40  # nothing verified: the window 36..44 is searched next
    assert sorted(localize(loc, matcher)) == [42, 43, 44]  # relocalizing: coarse-dense-vlad


def test_the_live_matcher_may_differ_from_the_maps():
    """`live_matcher: {backend: ...}`: a map of ground-truth matches navigated with the
    classical live matcher (its settings applied); the other way round is refused."""
    gt_map = SimpleNamespace(matcher_name="gt", ground_truth=True, shared={})
    sparse, dense = live_matchers(gt_map, {"backend": "classical", "max_features": 500})
    assert isinstance(sparse, ClassicalMatcher) and isinstance(dense, ClassicalMatcher)
    assert sparse.params.max_features == 500 and not sparse.params.densify
    assert dense.params.densify
    same, _ = live_matchers(gt_map, {"max_features": 500})
    assert not isinstance(same, ClassicalMatcher)  # the map's own kind: gt
    classical_map = SimpleNamespace(matcher_name="classical", ground_truth=False, shared={})
    with pytest.raises(ValueError, match="ground-truth matcher"):
        live_matchers(classical_map, {"backend": "gt"})

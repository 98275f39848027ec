"""Visual localization against the map frames: which map frames does the live image see, and
through which pixel matches.

At the start (or when lost) every map frame is a candidate: a place descriptor
(`agents/place_ranking`: by default the single-frame VLAD of dense RootSIFT on the loop
detector's vocabulary) ranks them and the best `retrieve` are verified by the matcher.
Afterwards only a window of frames around the last reference, plus the frames it closes loops
with, are candidates: each step verifies the reference and `verify - 1` others taken in turn
(the whole window every few steps); when too few matches survive, the window widens step by
step (relocalization: with `relocalize` > 0 the place descriptor `relocalize_with` ranks the
widened window and its best `relocalize` frames are verified), and after `lost_after` failures
the search goes global again, once every `global_every` perceptions while lost. A candidate is
verified when the matcher keeps at least `min_matches`. With `priors` (`agents/pose_priors`)
and a matcher whose `verify_features` takes a prior pose, each candidate with a prior is also
matched by projection. The map frames' features come from the keypoints `eval` keeps on disk
per map run and matcher (`agents/map_keypoints`), or are described on first use.

`OracleLocalizer` (an ablation, named in the tables) picks the map frames whose poses are
nearest the true live pose instead of retrieving them.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass

import numpy as np

from pixelloop_bench.agents.map_keypoints import (
    build_map_keypoints,
    load_map_keypoints,
    stores_keypoints,
)
from pixelloop_bench.agents.place_ranking import PLACE_DESCRIPTORS, DenseVlad, place_descriptor
from pixelloop_bench.perception.types import Matches, View


@dataclass(frozen=True)
class LocalizerConfig:
    """How the live image is localized against the map run: a window around the last
    reference while tracking, a global search by place descriptor when lost."""

    window: int = 3  # frames either side of the last reference
    max_window: int = 24  # frames either side once widened after failures
    verify: int = 3  # candidates matched per step while tracking
    retrieve: int = 8  # candidates matched at a global search
    min_matches: int = 12  # verified matches that make a frame the reference
    lost_after: int = 4  # failed steps before a global search
    global_every: int = 4  # while lost, one global search per this many perceptions (the
    # others search the widened window: a global search matches `retrieve` frames)
    relocalize: int = 0  # after a failed perception, verify the widened window's best frames
    # by global descriptor, this many; 0: take them in turn, `verify` per step, as tracking
    retrieve_with: str = "dense-vlad"  # the place descriptor of a global search ...
    relocalize_with: str = "dense-vlad"  # ... and of relocalization (`agents/place_ranking`)

    def __post_init__(self) -> None:
        values = (self.window, self.verify, self.retrieve, self.min_matches, self.lost_after)
        if min(*values, self.global_every) < 1:
            raise ValueError(f"localizer settings must be >= 1: {self}")
        if self.relocalize < 0:
            raise ValueError(f"relocalize must be >= 0, got {self.relocalize}")
        for name in ("retrieve_with", "relocalize_with"):
            if getattr(self, name) not in PLACE_DESCRIPTORS:
                raise ValueError(
                    f"{name} must be one of {tuple(PLACE_DESCRIPTORS)}, got {getattr(self, name)!r}"
                )


def place_descriptor_names(config: LocalizerConfig) -> tuple[str, ...]:
    """The place descriptors a localizer with `config` ranks map frames by: the global
    search's (every episode starts with one) and, with `relocalize` > 0, relocalization's."""
    names = [config.retrieve_with]
    if config.relocalize > 0:
        names.append(config.relocalize_with)
    return tuple(dict.fromkeys(names))


def prepare_place_descriptors(run, config: LocalizerConfig, cache_dir=None) -> None:
    """Describe every map frame of `run` with the place descriptors `config` uses and cache
    them on disk, so that no episode has to (`eval` does this per scene while preparing)."""
    for name in place_descriptor_names(config):
        place_descriptor(name, run, cache_dir)


def prepare_localizer(run, config: LocalizerConfig, matcher, cache_dir=None) -> None:
    """Describe every map frame of `run` as a localizer with `config` and the live matcher
    `matcher` reads them (place descriptors, keypoints) and cache them on disk, so that no
    episode has to (`eval` calls the agents' `prepare_map_run` per scene while preparing)."""
    prepare_place_descriptors(run, config, cache_dir)
    build_map_keypoints(run, matcher, cache_dir)


@dataclass
class Candidate:
    frame: int
    matches: Matches  # pixels_a: live image, pixels_b: map frame
    pose: object | None = None  # the relative pose that verified them, when the matcher
    # gives it (`verify_features`): the chosen reference is densified from it


class VisualLocalizer:
    def __init__(self, navmap, matcher, config: LocalizerConfig) -> None:
        self.navmap, self.matcher, self.cfg = navmap, matcher, config
        shared = navmap.shared.setdefault(f"localizer/{id(type(matcher))}/{matcher!r}", {})
        self._features: dict[int, object] = shared.setdefault("features", {})
        self._shared = shared
        verify = getattr(matcher, "verify_features", None)
        self._takes_prior = verify is not None and "prior" in inspect.signature(verify).parameters
        self.priors = None  # with `PosePriors` (and a matcher that takes a prior): guided
        self.reset()

    def reset(self) -> None:
        self.reference: int | None = None
        self.window = self.cfg.window
        self.failures = 0
        self.global_searches = 0
        self._turn = 0

    def place_descriptor(self, name: str) -> DenseVlad:
        """The place descriptor `name` of this map (built once, shared across episodes)."""
        if name not in self._shared:
            self._shared[name] = place_descriptor(name, self.navmap.run, self.navmap.cache_dir)
        return self._shared[name]

    def map_features(self, i: int):
        """The matcher's features of map frame i (described once per scene and matcher)."""
        if i not in self._features:
            view, keypoints = self.navmap.view(i), self._map_keypoints()
            if keypoints is None:
                self._features[i] = self.matcher.features(view)
            else:
                self._features[i] = self.matcher.features(view, keypoints[i])
        return self._features[i]

    def _map_keypoints(self) -> list | None:
        """The map frames' keypoints for this matcher from disk, when `eval` built them."""
        if "keypoints" not in self._shared:
            found = None
            if stores_keypoints(self.matcher):
                found = load_map_keypoints(self.navmap.run, self.matcher, self.navmap.cache_dir)
            self._shared["keypoints"] = found
        return self._shared["keypoints"]

    def verify(self, view: View, features, frames) -> list[Candidate]:
        """The frames whose matches to the live view survive verification."""
        out = []
        keeps_pose = hasattr(self.matcher, "verify_features")
        for f in (int(f) for f in frames):
            mf, mv = self.map_features(f), self.navmap.view(f)
            prior = self.priors.prior(f) if self.priors is not None and self._takes_prior else None
            if prior is not None:
                m, pose = self.matcher.verify_features(features, mf, view, mv, prior=prior)
            elif keeps_pose:
                m, pose = self.matcher.verify_features(features, mf, view, mv)
            else:
                m, pose = self.matcher.match_features(features, mf, view, mv), None
            if len(m) >= self.cfg.min_matches:
                out.append(Candidate(f, m, pose))
        return out

    def tracking_order(self, frames: np.ndarray, k: int) -> list[int]:
        """The reference and k - 1 of the other candidates, taken in turn from one step to
        the next (so that the whole window, loop partners included, is tried every few
        steps at the cost of k matches per step)."""
        r = self.reference
        others = [int(f) for f in frames if f != r]
        picked = [r] if r in frames else []
        if others:
            start = self._turn % len(others)
            rotated = others[start:] + others[:start]
            picked += rotated[: k - len(picked)]
            self._turn += k - 1
        return picked

    def candidate_frames(self, search_globally: bool = False) -> tuple[np.ndarray, int]:
        """Frames to choose from this step and how many of them to verify."""
        n = len(self.navmap.run)
        lost = self.failures >= self.cfg.lost_after
        if (
            search_globally
            or self.reference is None
            or (lost and (self.failures - self.cfg.lost_after) % self.cfg.global_every == 0)
        ):
            return np.arange(n), self.cfg.retrieve
        r = self.reference
        frames = set(range(max(0, r - self.window), min(n, r + self.window + 1)))
        for f in range(max(0, r - 1), min(n, r + 2)):
            for p in self.navmap.loop_partners.get(f, []):
                frames.update(range(max(0, p - 1), min(n, p + 2)))
        return np.array(sorted(frames)), self.cfg.verify

    def localize(self, view: View, features, search_globally: bool = False) -> list[Candidate]:
        """Verified candidates for the live view (empty when lost); `search_globally`
        retrieves over the whole map run whatever the state (a robot turning on the spot
        soon looks past the window)."""
        frames, k = self.candidate_frames(search_globally)
        global_search = len(frames) == len(self.navmap.run)
        relocalizing = not global_search and self.failures > 0 and self.cfg.relocalize > 0
        if global_search or relocalizing:
            k = self.cfg.relocalize if relocalizing else k
            name = self.cfg.relocalize_with if relocalizing else self.cfg.retrieve_with
            sim = self.place_descriptor(name).similarity(view.rgb, frames)
            order = frames[np.argsort(-sim, kind="stable")][:k]
        else:
            order = self.tracking_order(frames, k)
        verified = self.verify(view, features, order)
        if global_search:
            self.global_searches += 1
        if verified:
            self.failures = 0
            self.window = self.cfg.window
        else:
            self.failures += 1
            self.window = min(self.cfg.max_window, self.window * 2)
        return verified


class OracleLocalizer(VisualLocalizer):
    """Candidates = the map frames nearest the true live pose (position and heading)."""

    def __init__(self, navmap, matcher, config: LocalizerConfig, pose) -> None:
        super().__init__(navmap, matcher, config)
        self.pose = pose
        states = navmap.run.states
        self._xy, self._yaw = states[:, :2], states[:, 2]

    def localize(self, view: View, features, search_globally: bool = False) -> list[Candidate]:
        x, y, yaw = self.pose()
        dyaw = np.abs((self._yaw - yaw + math.pi) % (2 * math.pi) - math.pi)
        cost = np.linalg.norm(self._xy - [x, y], axis=1) + 0.5 * dyaw
        return self.verify(view, features, np.argsort(cost, kind="stable")[: self.cfg.retrieve])


def make_localizer(navmap, matcher, config: LocalizerConfig, context) -> VisualLocalizer:
    """Visual localization, or the oracle ablation when the context's `localization` option
    names it (it needs the live pose)."""
    if context.extras.get("localization", "visual") == "oracle":
        if context.privileged is None:
            raise ValueError("oracle localization needs the live pose (privileged)")
        return OracleLocalizer(navmap, matcher, config, context.privileged.pose)
    return VisualLocalizer(navmap, matcher, config)

"""The PixelLoop agent: localize the live image against the map frames, carry the chosen
reference frame's costmap to the matched live pixels, fill the rest of the live costmap by the
cone rule from the sensor depth, and drive towards low cost (waypoints, CARE, stuck rule).

With loop source `none` this is the no-loop system the tables name after MASt3R-Nav: the same
agent on a map without loop closures.

When the search in place finds no map frame for a full turn, the agent retraces its path to
where it was last localized (`agents/backtrack.py`; `retrace: false` turns this off, a
mapping sets the `Backtracker`'s fields).

With `reverse`, an agent whose first view's costs rise with range (facing away from the goal)
drives back along the map run, by the map run's visual odometry, when the map frames behind
are cheaper (`agents/route_reversal.py`); with `reverse: {repeat: N}` the first localization
after a drive back ends checks again, up to N more times, and with `reverse: {passes: true}`
it drives back behind whichever verified view of another pass of the route has the cheapest
frames behind it; with `reverse: {arrive: true}` a drive back stops at the first localization
whose reference is as cheap as the frame it drives to. With `watch`, a reference score that
rises while the robot follows the costmap (`agents/progress_watch.py`) starts a drive back
too. With `look_around` it first turns a full circle and sets off from the best-scoring
heading (`agents/look_around.py`), driving back only if no view it found is cheaper than the
frames behind.

With `home`, once the reference is cheap (the goal is near by the map's costs), the live view
is fitted to the goal frame and the robot drives to the goal point that frame shows, placed
in its odometry frame (`agents/goal_homing.py`): near the goal the camera no longer sees the
floor it should drive to, and the map's costs there are coarse.

With `pose_prior`, each verified candidate's relative pose is kept and carried by wheel
odometry (`agents/pose_priors.py`): the next perceptions match the live image to those map
frames (and their neighbours, through the map run's odometry) by projection as well
(`perception/guided_matching.py`), and with `pose_prior: {carry: N}` a perception that
verifies no frame stands on a kept pose up to N perceptions old (dead reckoning; counted as
lost and as `carried`).

Perception runs every `perceive_every` steps; in between the controller's floor memory,
carried by wheel odometry, keeps the costs it last saw. The reference is the verified
candidate with the lowest median of its lowest 15 % matched costs (the authors' rule).
"""

from __future__ import annotations

import math
import time

import numpy as np

from pixelloop_bench.agents.backtrack import Backtracker
from pixelloop_bench.agents.base import AgentContext, optional_part
from pixelloop_bench.agents.driving import CostmapDriver
from pixelloop_bench.agents.goal_homing import GoalHoming, goal_in_live, goal_point
from pixelloop_bench.agents.live_matchers import (
    check_ground_truth_inputs,
    live_matchers,
    live_view,
    sparse_live_matcher,
)
from pixelloop_bench.agents.localization import (
    Candidate,
    LocalizerConfig,
    make_localizer,
    prepare_localizer,
)
from pixelloop_bench.agents.look_around import LookAround, cost_rise
from pixelloop_bench.agents.pose_priors import (
    PosePriors,
    carried_candidates,
    carried_matches,
    pose_matcher,
)
from pixelloop_bench.agents.progress_watch import ProgressWatch
from pixelloop_bench.agents.route_reversal import MapOdometry, RouteReversal
from pixelloop_bench.protocol.schema import Episode
from pixelloop_bench.topo.plan import query_costmap

STAGES = ("features", "localize", "match", "costmap", "control")


def reference_score(costs: np.ndarray, share: float = 0.15) -> float:
    """Median of the lowest `share` of the finite costs (inf when there are none)."""
    costs = np.sort(costs[np.isfinite(costs)])
    if len(costs) == 0:
        return float("inf")
    return float(np.median(costs[: max(1, int(np.ceil(share * len(costs))))]))


class PixelLoopAgent:
    name = "pixelloop"

    def __init__(
        self,
        perceive_every: int = 2,
        reference_share: float = 0.15,
        densify_reference: bool = True,
        densify_by_pose: bool = False,
        live_matcher: dict | None = None,
        localizer: dict | None = None,
        controller: dict | None = None,
        retrace: bool | dict = True,
        look_around: bool | dict = False,
        reverse: bool | dict = False,
        home: bool | dict = False,
        pose_prior: bool | dict = False,
        watch: bool | dict = False,
    ) -> None:
        if perceive_every < 1:
            raise ValueError(f"perceive_every must be >= 1, got {perceive_every}")
        self.perceive_every = int(perceive_every)
        self.reference_share = float(reference_share)
        self.densify_reference = bool(densify_reference)
        self.densify_by_pose = bool(densify_by_pose)
        self.live_matcher = dict(live_matcher or {})
        self.localizer_config = LocalizerConfig(**(localizer or {}))
        self.driver = CostmapDriver(**(controller or {}))
        self.backtrack = optional_part(Backtracker, retrace)
        self.look = optional_part(LookAround, look_around)
        self.reversal = optional_part(RouteReversal, reverse)
        self.homing = optional_part(GoalHoming, home)
        self.priors = optional_part(PosePriors, pose_prior)
        self.watch = optional_part(ProgressWatch, watch)
        if self.watch is not None and self.reversal is None:
            raise ValueError("watch drives back along the route: it needs reverse")
        self.debug: dict = {}
        self.timings: dict[str, float] = {}

    def prepare_map_run(self, run, matcher: str, cache_dir=None) -> None:
        """Build what this agent would otherwise compute in the first episodes on a map run,
        in every worker: the place descriptors of every map frame and their keypoints for
        the live matcher of a map of kind `matcher` (`eval` calls it once per scene while it
        prepares the maps, in parallel over scenes)."""
        matcher = sparse_live_matcher(matcher, self.live_matcher)
        prepare_localizer(run, self.localizer_config, matcher, cache_dir)

    def reset(self, episode: Episode, context: AgentContext) -> None:
        navmap = context.extras.get("navmap")
        if navmap is None:
            raise ValueError("the PixelLoop agent needs a map: context.extras['navmap']")
        self.ctx, self.navmap, self.episode = context, navmap, episode
        # candidates are verified with sparse matches; the chosen reference is matched again
        # with densification (when the matcher has it) for a richer live costmap
        self._sparse_matcher, self._dense_matcher = live_matchers(navmap, self.live_matcher)
        self.matcher = self._sparse_matcher
        check_ground_truth_inputs(navmap, context)
        self.plan = self.goal_plan(episode)
        self.localizer = make_localizer(navmap, self.matcher, self.localizer_config, context)
        self.driver.reset(context.sensor.camera_height)
        if self.backtrack is not None:
            self.backtrack.reset()
        if self.look is not None:
            self.look.reset()
        if self.reversal is not None:
            self.reversal.reset()
        if self.watch is not None:
            self.watch.reset()
        if self.reversal is not None or self.homing is not None or self.priors is not None:
            self._odometry = MapOdometry(navmap)
        if self.priors is not None:
            self.priors.reset(self._odometry)
            self.localizer.priors = self.priors
        self._goal_point = None
        if self.homing is not None:
            self.homing.reset()
            if context.intrinsics == navmap.run.intrinsics:  # the fits assume one camera
                goal = self.plan.goal
                depth = navmap.view(goal.frame).depth
                self._goal_point = goal_point(depth, goal.pixel, navmap.run.intrinsics)
        self._start = None  # (reference, view, score, pose, candidates) at a first localization
        self._frame_scores: dict[int, float] = {}
        self._first = True  # no localization yet this episode
        self._step = 0
        self.timings = dict.fromkeys(STAGES, 0.0)
        self.counts = {
            "perceived": 0,
            "localized": 0,
            "lost": 0,
            "global_searches": 0,
            "retraces": 0,
            "looked_around": 0,
            "reversals": 0,
            "anchors": 0,
            "arrivals": 0,  # drive backs stopped at a view as cheap as their end (`arrive`)
            "recoveries": 0,  # stuck-rule turns
            "goal_fixes": 0,  # goal homing: estimates of the goal point, and those dropped
            "goal_drops": 0,
            "carried": 0,  # perceptions that stood on a carried pose (counted lost too)
            "wrong_way": 0,  # the progress watch's reports
        }

    def goal_plan(self, episode: Episode):
        """Map-frame costmaps towards the episode's goal (`costmap(frame)`, `goal`)."""
        return self.navmap.goal_plan(episode, self.ctx.sensor)

    def live_costmap(self, depth: np.ndarray, pixels: np.ndarray, values: np.ndarray) -> np.ndarray:
        """The live costmap from the reference's costs at the matched live pixels: those
        pixels carry them, the rest is filled by the cone rule from the sensor depth."""
        return query_costmap(depth, self.ctx.intrinsics, pixels, values)

    def choose_reference(
        self, candidates: list[Candidate]
    ) -> tuple[Candidate, np.ndarray, float] | None:
        """The candidate whose matched map pixels have the lowest low-cost median, with the
        map costs at its matches and that median."""
        best, best_score, best_vals = None, float("inf"), None
        for c in candidates:
            cm = self.plan.costmap(c.frame)
            px = c.matches.pixels_b
            vals = cm[px[:, 1], px[:, 0]].astype(np.float64)
            score = reference_score(vals, self.reference_share)
            if score < best_score:
                best, best_score, best_vals = c, score, vals
        return None if best is None else (best, best_vals, best_score)

    def perceive(self, rgb: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """The live costmap (inf where unknown)."""
        t0 = time.perf_counter()
        view = live_view(rgb, depth, self.navmap, self.ctx)
        self._view = view
        features = self.matcher.features(view)
        t1 = time.perf_counter()
        looking = self.look is not None and self.look.active
        looking |= self.reversal is not None and self.reversal.look_back() == 0.0
        candidates = self.localizer.localize(view, features, search_globally=looking)
        carried = False
        if self.priors is not None:
            self.priors.observe(candidates)
            if not candidates and self._one_camera(view):
                min_matches = self.localizer_config.min_matches
                candidates = carried_candidates(self.priors, view, self.navmap, min_matches)
                carried = bool(candidates)
        chosen = self.choose_reference(candidates)
        t2 = time.perf_counter()
        self.timings["features"] += t1 - t0
        self.timings["localize"] += t2 - t1
        self.counts["perceived"] += 1
        if chosen is None or carried:
            self.counts["lost"] += 1
        if chosen is None:
            self.debug.update(reference=None, candidates=[], score=float("inf"), carried=False)
            return np.full(depth.shape, np.inf, np.float32)
        self.counts["carried"] += carried
        ref, vals, score = chosen
        verified = len(ref.matches)  # the sparse, verified matches (before densification)
        if self.densify_reference and self._dense_matcher is not self.matcher and not carried:
            mf, mv = self.localizer.map_features(ref.frame), self.navmap.view(ref.frame)
            if self.densify_by_pose and ref.pose is not None and self._one_camera(view):
                dense = carried_matches(view, mv, ref.pose, pose_matcher(self.navmap))
            elif ref.pose is not None and hasattr(self._dense_matcher, "densify_verified"):
                dense = self._dense_matcher.densify_verified(
                    ref.matches, ref.pose, features, mf, view, mv
                )
            else:
                dense = self._dense_matcher.match_features(features, mf, view, mv)
            if len(dense) >= len(ref.matches):
                px = dense.pixels_b
                ref = Candidate(ref.frame, dense)
                vals = self.plan.costmap(ref.frame)[px[:, 1], px[:, 0]].astype(np.float64)
        t3 = time.perf_counter()
        self.timings["match"] += t3 - t2
        self.localizer.reference = ref.frame
        self.counts["localized"] += 1
        costmap = self.live_costmap(depth, ref.matches.pixels_a, vals)
        self._matched = (ref.matches.pixels_a, vals)
        self.timings["costmap"] += time.perf_counter() - t3
        self.debug.update(
            reference=ref.frame,
            candidates=[c.frame for c in candidates],
            matches=len(ref.matches),
            verified_matches=verified,
            score=score,
            carried=carried,
        )
        return costmap

    def _one_camera(self, view) -> bool:
        return view.intrinsics == self.navmap.run.intrinsics  # pose fits assume one camera

    def drive_back(self) -> bool:
        """Start driving back along the route if the map frames behind the first reference
        (with `passes`: behind any view verified with it) are cheaper than every view found
        (see `agents/route_reversal`)."""
        reference, view, score, pose, passes = self._start
        if view.intrinsics != self.navmap.run.intrinsics:
            return False  # the fits between live and map frames assume one camera
        best = score if self.look is None else min(score, self.look.best_score)
        reference, frames = self.reversal.pass_back([reference, *passes], self._frame_score, best)
        if not frames:
            return False
        poses = self._odometry.camera_poses(view, reference, frames)
        frames = frames[: len(poses)]
        end = self._frame_score(frames[-1]) if frames else -math.inf
        self.reversal.start(poses, frames, at=pose, end_score=end)
        self.counts["reversals"] = self.reversal.reversals
        return self.reversal.active

    def _frame_score(self, f: int) -> float:
        """The reference score of map frame f's whole costmap (cached for the episode)."""
        if f not in self._frame_scores:
            costs = self.plan.costmap(f).ravel()
            self._frame_scores[f] = reference_score(costs, self.reference_share)
        return self._frame_scores[f]

    def anchor(self) -> None:
        """Facing back while driving back: re-measure the rest of the path from the frame
        just localized, if it is one of the path's next frames."""
        if not self.remeasure():
            self.reversal.perceived()

    def remeasure(self, fallback: bool = True) -> bool:
        """Re-measure the rest of the path back from the frame just localized, if it is one
        of the path's next frames; whether it was (`fallback`: see `camera_poses`)."""
        left = self.reversal.frames_left()
        g = self.debug["reference"]
        if g is None or not left or not left[-1] < g <= left[0] + 2:
            return False
        frames = list(range(g - 1, left[-1] - 1, -1))
        poses = self._odometry.camera_poses(self._view, g, frames, fallback)
        if not len(poses):
            return False
        self.reversal.anchor(poses, frames[: len(poses)])
        self.counts["anchors"] = self.reversal.anchors
        return True

    def _here(self) -> tuple:
        """What a drive back starts from: the perception just made (reference, view, score,
        the odometry pose, the verified candidates)."""
        d = self.debug
        return (d["reference"], self._view, d["score"], self.reversal.pose, d["candidates"])

    def watch_progress(self) -> None:
        """Following the costmap with a rising score: drive back if the frames behind the
        reference (or another pass) are cheaper (see `agents/progress_watch`)."""
        if self.reversal.active or (self.look is not None and self.look.active):
            self.watch.clear()
        elif self.watch.observe(self.debug["score"]):
            self.counts["wrong_way"] = self.watch.reports
            self._start = self._here()
            self.drive_back()
            self._start = None

    def look_for_goal(self) -> None:
        """Near the goal by the map's costs: place the goal point in the odometry frame from
        a fit of the live view to the goal frame (see `agents/goal_homing`)."""
        if self._goal_point is None or not self.homing.wants(self.debug["score"]):
            return
        t = time.perf_counter()
        goal = self.plan.goal
        xy = goal_in_live(
            self._odometry,
            self._view,
            self.debug["reference"],
            goal.frame,
            self._goal_point,
            self.homing.chain,
            self.homing.min_inliers,
        )
        self.homing.measure(xy)
        self.timings["localize"] += time.perf_counter() - t

    def first_localization(self, depth: np.ndarray) -> None:
        """Facing away from the goal? Look around (`look_around`), or drive back along the
        route at once (`reverse` alone), or both: drive back if looking around finds no
        view cheaper than the frames behind."""
        self._first = False
        if self.look is None and self.reversal is None:
            return
        rise = cost_rise(depth, self.ctx.intrinsics, *self._matched)
        if self.reversal is not None:
            self._start = self._here()
        if self.look is not None:
            self.look.decide(rise)
            if not self.look.active:
                self._start = None
        elif self._start is not None:
            if rise is not None and rise <= self.reversal.rise:
                self._start = None
            else:
                self.drive_back()
                self._start = None

    def act(self, observation: dict) -> np.ndarray:
        depth = np.asarray(observation["depth"], np.float32)
        perceive = self._step % self.perceive_every == 0
        self._step += 1
        odometry = observation["odometry"]
        if self.backtrack is not None:
            self.backtrack.move(odometry)
        if self.look is not None:
            self.look.move(odometry)
        if self.reversal is not None:
            self.reversal.move(odometry)
        if self.homing is not None:
            self.homing.move(odometry)
        if self.priors is not None:
            self.priors.move(odometry)
        if self.watch is not None:
            self.watch.move(odometry)
        if perceive:
            costmap = self.perceive(observation["rgb"], depth)
            if self.debug["reference"] is not None and not self.debug["carried"]:
                if self.backtrack is not None:
                    self.backtrack.localized(self.debug["verified_matches"])
                if self.reversal is not None:
                    self.reversal.localized(self.debug["score"])
                    self.counts["arrivals"] = self.reversal.arrivals
                if self._first:
                    t = time.perf_counter()
                    self.first_localization(depth)
                    self.timings["control"] += time.perf_counter() - t
                if self.look is not None:
                    self.look.observe(self.debug["score"])
                    self.counts["looked_around"] = self.look.looked
                if self.homing is not None:
                    self.look_for_goal()
                if self.watch is not None and not self._first:
                    self.watch_progress()
        else:
            costmap = np.full(depth.shape, np.inf, np.float32)
        t0 = time.perf_counter()
        intr = self.ctx.intrinsics
        if self._start is not None and self.look is not None and self.look.circled:
            if self.drive_back():
                self.look.cancel()
            self._start = None
        look = None if self.look is None else self.look.action()
        back = None if self.reversal is None else self.reversal.look_back()
        if back == 0.0 and perceive:
            self.anchor()
            back = self.reversal.look_back()
        elif perceive and back is None and self.reversal is not None and self.reversal.following:
            self.remeasure(fallback=False)  # only from a fit: a guess turns the path about
        if look is not None:
            action, debug = self.driver.turn(costmap, depth, intr, odometry, float(look[1]))
        elif back is not None:
            action, debug = self.driver.turn(costmap, depth, intr, odometry, back)
        else:
            target = None if self.reversal is None else self.reversal.target()
            reversing = target is not None
            homing = False
            if target is None and self.homing is not None:
                target = self.homing.target()
                homing = target is not None
            if target is None and self.backtrack is not None:
                target = self.backtrack.target()
            action, debug = self.driver.act(costmap, depth, intr, odometry, target, homing)
            if debug["mode"] == "retrace" and (reversing or homing):
                debug["mode"] = "reverse" if reversing else "home"
            if debug["mode"] == "recovery" and self.reversal is not None:
                self.reversal.stop()  # blocked: the odometry path has drifted into a wall
        if self.backtrack is not None:
            self.backtrack.searched(debug["mode"])
            self.counts["retraces"] = self.backtrack.retraces
        if self.reversal is not None and self.reversal.ended():
            self._first = True  # check the view again at the next localization (`repeat`)
        self.timings["control"] += time.perf_counter() - t0
        self.counts["global_searches"] = self.localizer.global_searches
        self.counts["recoveries"] = self.driver.recovery.triggered
        if self.homing is not None:
            self.counts["goal_fixes"] = self.homing.measured
            self.counts["goal_drops"] = self.homing.dropped
        self.debug.update(costmap=costmap if perceive else None, perceived=perceive, **debug)
        return action

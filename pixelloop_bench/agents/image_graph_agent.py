"""An image-graph agent in the manner of GNM-Adapted: whole map frames as nodes, a plan of
hops over consecutive frames and loop pairs (`topo/image_graph.py`), and a sub-goal image a
few hops ahead on the plan that the robot drives towards.

GNM predicts the temporal distance to a sub-goal image and waypoints towards it with a learnt
network; no pretrained network can be loaded here, so both are classical and named for it:
- localization is the PixelLoop agent's (`agents/localization.py`: global descriptor, then a
  window of frames around the last node plus its loop partners, matches verified; the oracle
  localization and the ground-truth matcher are the same named options as there); among the
  verified frames the node is the one fewest hops from the goal (then the most matches);
- the sub-goal is `lookahead` hops ahead of the node along the plan (the sliding window);
  with `planning: false` there is no plan (the public GNM): node and sub-goals go by the
  temporal distance to the goal frame, greedily (`topo/image_graph.greedy_to`);
- the waypoint is the sub-goal camera's position seen from the live camera: a planar rigid
  fit of the verified matches' 3D points (live and map sensor depth) gives the live camera in
  the node's frame, and the map run's visual odometry (`MapOdometry`: consecutive frames and
  loop pairs) chains it on to the sub-goal. Within `lookahead` hops of the goal frame the
  waypoint is the goal pixel's 3D point (the goal is a pixel of the goal image, as for
  PixelLoop).

The controller drives at the waypoint over free floor (towards the visible or remembered
floor point nearest it that a straight free path reaches, `via_floor`) with the same CARE and
stuck rule as the PixelLoop agent; between perceptions and while lost the waypoint is carried
by wheel odometry. Where there is none, the robot turns in place to search, and after a full
turn without a match retraces its path to where it was last localized (as the PixelLoop agent
does).
"""

from __future__ import annotations

import math
import time

import numpy as np

from pixelloop_bench.agents.backtrack import Backtracker
from pixelloop_bench.agents.base import AgentContext, optional_part
from pixelloop_bench.agents.driving import CostmapDriver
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
from pixelloop_bench.agents.odometry_frame import from_robot, integrate, to_robot
from pixelloop_bench.agents.route_reversal import MapOdometry, planar_ransac
from pixelloop_bench.perception.pixel_geometry import lift, sample_depth
from pixelloop_bench.perception.types import View
from pixelloop_bench.protocol.schema import Episode
from pixelloop_bench.topo.image_graph import ImagePlan, greedy_to, image_graph, plan_to
from pixelloop_bench.topo.plan import Goal, nearest_depth_pixel

STAGES = ("features", "localize", "subgoal", "control")


def matched_points(matches, live: View, mapped: View) -> tuple[np.ndarray, np.ndarray]:
    """Camera-frame 3D points of the matched pixels that have depth in both views."""
    za = sample_depth(live.depth, matches.pixels_a)
    zb = sample_depth(mapped.depth, matches.pixels_b)
    ok = np.isfinite(za) & np.isfinite(zb)
    a = lift(matches.pixels_a[ok].astype(np.float64), za[ok], live.intrinsics)
    b = lift(matches.pixels_b[ok].astype(np.float64), zb[ok], mapped.intrinsics)
    return a, b


def camera_to_robot(point: np.ndarray) -> np.ndarray:
    """A camera-frame point (right, down, forward) in the robot frame (forward, left)."""
    return np.array([point[2], -point[0]])


class ImageGraphAgent:
    name = "image-graph"

    def __init__(
        self,
        perceive_every: int = 2,
        lookahead: int = 2,
        planning: bool = True,
        reach: float = 0.2,
        via_floor: bool = True,
        live_matcher: dict | None = None,
        localizer: dict | None = None,
        controller: dict | None = None,
        retrace: bool | dict = True,
    ) -> None:
        if perceive_every < 1 or lookahead < 1:
            raise ValueError(
                f"perceive_every and lookahead must be >= 1, got {perceive_every}, {lookahead}"
            )
        if reach <= 0:
            raise ValueError(f"reach must be > 0 metres, got {reach}")
        self.perceive_every, self.lookahead, self.reach = int(perceive_every), int(lookahead), reach
        self.via_floor = bool(via_floor)
        self.planning = bool(planning)
        self.live_matcher = dict(live_matcher or {})
        self.localizer_config = LocalizerConfig(**(localizer or {}))
        self.driver = CostmapDriver(**(controller or {}))
        self.backtrack = optional_part(Backtracker, retrace)
        self.debug: dict = {}
        self.timings: dict[str, float] = {}

    def prepare_map_run(self, run, matcher: str, cache_dir=None) -> None:
        """The map frames' place descriptors and keypoints, built once per scene by `eval`
        (as PixelLoop's)."""
        matcher = sparse_live_matcher(matcher, self.live_matcher)
        prepare_localizer(run, self.localizer_config, matcher, cache_dir)

    def reset(self, episode: Episode, context: AgentContext) -> None:
        navmap = context.extras.get("navmap")
        if navmap is None:
            raise ValueError("the image-graph agent needs a map: context.extras['navmap']")
        check_ground_truth_inputs(navmap, context)
        self.ctx, self.navmap, self.episode = context, navmap, episode
        self.matcher, _ = live_matchers(navmap, self.live_matcher)
        self.localizer = make_localizer(navmap, self.matcher, self.localizer_config, context)
        self.odometry = MapOdometry(navmap)
        graph_key = f"image-graph/{navmap.loop_source}"
        if graph_key not in navmap.shared:
            navmap.shared[graph_key] = image_graph(len(navmap.run), navmap.loops.as_tuples())
        plan = plan_to if self.planning else greedy_to
        self.plan: ImagePlan = plan(navmap.shared[graph_key], episode.goal_frame)
        self.goal_point = self._goal_point(episode, context)
        self.driver.reset(context.sensor.camera_height)
        if self.backtrack is not None:
            self.backtrack.reset()
        self._pose = np.zeros(3)  # the robot in its own odometry frame
        self._target: np.ndarray | None = None  # odometry-frame waypoint
        self._links: dict[tuple[int, int], np.ndarray | None] = navmap.shared.setdefault(
            "image-graph/links", {}
        )
        self._step = 0
        self.timings = dict.fromkeys(STAGES, 0.0)
        self.counts = {
            "perceived": 0,
            "localized": 0,
            "lost": 0,
            "global_searches": 0,
            "retraces": 0,
            "recoveries": 0,
            "broken_chains": 0,
        }

    def _goal_point(self, episode: Episode, context: AgentContext) -> np.ndarray | None:
        """The goal pixel's 3D point in the goal frame's camera (map sensor depth), or None
        when the goal image has no depth near the pixel."""
        run = self.navmap.run
        goal = Goal.scaled(
            episode.goal_frame,
            tuple(episode.goal_pixel),
            context.sensor.intrinsics,
            run.intrinsics,
        )
        depth = self.navmap.view(goal.frame).depth
        pixel = nearest_depth_pixel(depth, goal.pixel)
        if pixel is None:
            return None
        px = np.array([pixel], np.float64)
        return lift(px, np.array([float(depth[pixel[1], pixel[0]])]), run.intrinsics)[0]

    def choose_node(self, candidates: list[Candidate]) -> Candidate | None:
        """The verified frame fewest hops from the goal (then the one with most matches)."""
        if not candidates:
            return None
        return min(candidates, key=lambda c: (self.plan.hops[c.frame], -len(c.matches)))

    def link(self, a: int, b: int) -> np.ndarray | None:
        """Transform taking frame b's camera-frame points into frame a's (a and b adjacent in
        the image graph), from the map run's visual odometry; None where no fit is found."""
        if (a, b) not in self._links:
            odo = self.odometry
            if b == a + 1:
                step = odo.step(a)
                t = None if step is None else np.linalg.inv(step)
            elif b == a - 1:
                t = odo.step(b)
            else:  # a loop pair
                t = odo.pose(odo.frame(b), odo.frame(a))
            self._links[(a, b)] = t
        return self._links[(a, b)]

    def live_to_node(self, view: View, node: Candidate) -> np.ndarray | None:
        """Transform taking the node camera's points into the live camera's."""
        a, b = matched_points(node.matches, view, self.navmap.view(node.frame))
        t = planar_ransac(a, b)  # live -> node
        if t is None:
            t = self.odometry.pose(self.odometry.features(view), self.odometry.frame(node.frame))
        return None if t is None else np.linalg.inv(t)

    def waypoint(self, view: View, features, node: Candidate) -> tuple[np.ndarray | None, int]:
        """The robot-frame waypoint (x forward, y left) and the frame it belongs to: the
        camera of the sub-goal `lookahead` hops ahead, or the goal point when the goal frame
        is that near. Where the map run's odometry has no fit between two frames of the plan,
        the live view is matched to the next frame directly; if that fails too, the
        waypoint is the last frame reached."""
        t = self.live_to_node(view, node)
        if t is None:
            return None, node.frame
        path = self.plan.path(node.frame, self.lookahead + 1)
        reached = path[0]
        for a, b in zip(path, path[1:], strict=False):
            link = self.link(a, b)
            if link is not None:
                step = t @ link
            else:
                direct = self.localizer.verify(view, features, [b])
                step = self.live_to_node(view, direct[0]) if direct else None
            if step is None:
                self.counts["broken_chains"] += 1
                break
            t, reached = step, b
        if reached == self.plan.goal and self.goal_point is not None:
            return camera_to_robot(t[:3, :3] @ self.goal_point + t[:3, 3]), reached
        return camera_to_robot(t[:3, 3]), reached

    def perceive(self, rgb: np.ndarray, depth: np.ndarray) -> None:
        """Localize and set the waypoint (kept from before when lost)."""
        t0 = time.perf_counter()
        view = live_view(rgb, depth, self.navmap, self.ctx)
        features = self.matcher.features(view)
        t1 = time.perf_counter()
        node = self.choose_node(self.localizer.localize(view, features))
        t2 = time.perf_counter()
        self.timings["features"] += t1 - t0
        self.timings["localize"] += t2 - t1
        self.counts["perceived"] += 1
        self.debug.update(reference=None, subgoal=None)
        if node is None:
            self.counts["lost"] += 1
            return
        self.counts["localized"] += 1
        self.localizer.reference = node.frame
        if self.backtrack is not None:
            self.backtrack.localized(len(node.matches))
        point, subgoal = self.waypoint(view, features, node)
        if point is not None:
            self._target = from_robot(point, self._pose)
        self.timings["subgoal"] += time.perf_counter() - t2
        self.debug.update(reference=node.frame, subgoal=subgoal, matches=len(node.matches))

    def act(self, observation: dict) -> np.ndarray:
        depth = np.asarray(observation["depth"], np.float32)
        odometry = observation["odometry"]
        self._pose = integrate(self._pose, odometry)
        if self.backtrack is not None:
            self.backtrack.move(odometry)
        perceive = self._step % self.perceive_every == 0
        self._step += 1
        if perceive:
            self.perceive(observation["rgb"], depth)
        t0 = time.perf_counter()
        target = None
        if self._target is not None:
            target = to_robot(self._target, self._pose)
            if math.hypot(*target) <= self.reach:
                self._target, target = None, None
        subgoal = target is not None
        if target is None and self.backtrack is not None:
            target = self.backtrack.target()  # retracing: the way it came, straight
        seen = np.zeros(depth.shape, np.float32)  # floor as seen: the waypoint leads, not costs
        intr = self.ctx.intrinsics
        if target is None:  # no waypoint: turn in place to search
            turn = self.driver.controller.limits.max_turn
            action, debug = self.driver.turn(seen, depth, intr, odometry, turn)
            debug["mode"] = "search"
        else:
            around = subgoal and self.via_floor
            action, debug = self.driver.act(seen, depth, intr, odometry, target, around)
            if debug["mode"] == "retrace" and subgoal:
                debug["mode"] = "subgoal"
        if self.backtrack is not None:
            self.backtrack.searched(debug["mode"])
            self.counts["retraces"] = self.backtrack.retraces
        self.counts["global_searches"] = self.localizer.global_searches
        self.counts["recoveries"] = self.driver.recovery.triggered
        self.timings["control"] += time.perf_counter() - t0
        self.debug.update(perceived=perceive, target=target, **debug)
        return action

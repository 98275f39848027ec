"""Driving back along the mapped route, when the goal lies behind and no view leads there.

The map run saw each place from the heading it drove through it. A robot that starts facing
away from the goal and finds, looking around, no view cheaper than the one ahead (no other
pass of the route in sight, or no loop that makes it cheaper) cannot localize while it drives
back the way the map came: nothing behind it was ever seen from that side. It drives back
blind instead. The map frames' camera positions come from visual odometry of the map run (a
planar rigid fit of the matched keypoints' 3D points of consecutive map frames, RGB and
sensor depth only) and the same fit between the live view and the reference; placed in the
robot's odometry frame, they are driven to in turn, back to the cheapest map frame within
`max_frames` behind the reference. Driving back, it may localize on another pass of the route
(through a loop) and see a place as cheap as the end of the path already; with `arrive` it
stops there and follows that view's costmap.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pixelloop_bench.agents.odometry_frame import integrate, to_robot
from pixelloop_bench.loops.covisibility_check import CovisibilityChecker, FrameFeatures
from pixelloop_bench.loops.features import SiftKeypoints, to_gray
from pixelloop_bench.loops.odometry import chained_pose
from pixelloop_bench.perception.types import View


def planar_fit(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """4x4 camera transform (rotation about the camera's vertical axis, translation in the
    floor plane) taking camera-frame points `a` closest to `b`, by least squares."""
    pa, pb = a[:, [0, 2]], b[:, [0, 2]]  # right and forward: the floor plane
    ca, cb = pa.mean(0), pb.mean(0)
    h = (pa - ca).T @ (pb - cb)
    theta = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, -s], [s, c]])
    t = np.eye(4)
    t[np.ix_([0, 2], [0, 2])] = rot
    t[[0, 2], 3] = cb - rot @ ca
    return t


def planar_ransac(
    a: np.ndarray,
    b: np.ndarray,
    tolerance: float = 0.08,
    iterations: int = 300,
    min_inliers: int = 6,
) -> np.ndarray | None:
    """`planar_fit` on the matched 3D points that agree within `tolerance` metres (growing
    with depth beyond 2 m, as sensor noise does) with the best of `iterations` two-point
    fits; None with fewer than `min_inliers` agreeing."""
    if len(a) < max(2, min_inliers):
        return None
    rng = np.random.default_rng(0)
    tol = tolerance * np.maximum(1.0, b[:, 2] / 2.0)
    draws = np.array([rng.choice(len(a), 2, replace=False) for _ in range(iterations)], np.intp)
    draws = draws.reshape(-1, 2)
    counts = (_pair_fit_errors(a[:, [0, 2]], b[:, [0, 2]], draws) < tol).sum(axis=1)
    if iterations < 1 or counts.max() < min_inliers:
        return None
    first_best = draws[np.argmax(counts)]
    t = planar_fit(a[first_best], b[first_best])
    best = _floor_error(a, b, t) < tol
    for _ in range(3):  # refit on the inliers of the fit (least squares, not the draw)
        t = planar_fit(a[best], b[best])
        inliers = _floor_error(a, b, t) < tol
        if inliers.sum() < min_inliers:
            break
        best = inliers
    return planar_fit(a[best], b[best])


def _floor_error(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Floor-plane distance between each point of `a` moved by `t` and its match in `b`."""
    return np.linalg.norm((a @ t[:3, :3].T + t[:3, 3] - b)[:, [0, 2]], axis=1)


def _pair_fit_errors(pa: np.ndarray, pb: np.ndarray, draws: np.ndarray) -> np.ndarray:
    """(M, N) floor-plane errors of every point under each of the M two-point planar fits
    (`planar_fit` on the point pairs `draws`, all at once); pa, pb: (N, 2) floor coordinates."""
    qa, qb = pa[draws], pb[draws]  # (M, 2, 2)
    ca, cb = qa.mean(axis=1), qb.mean(axis=1)
    h = np.einsum("mki,mkj->mij", qa - ca[:, None], qb - cb[:, None])
    theta = np.arctan2(h[:, 0, 1] - h[:, 1, 0], h[:, 0, 0] + h[:, 1, 1])
    c, s = np.cos(theta), np.sin(theta)
    tx = cb[:, 0] - (c * ca[:, 0] - s * ca[:, 1])
    tz = cb[:, 1] - (s * ca[:, 0] + c * ca[:, 1])
    ex = c[:, None] * pa[:, 0] - s[:, None] * pa[:, 1] + tx[:, None] - pb[:, 0]
    ez = s[:, None] * pa[:, 0] + c[:, None] * pa[:, 1] + tz[:, None] - pb[:, 1]
    return np.hypot(ex, ez)


class MapOdometry:
    """Relative camera poses of the map run's frames and of a live view to a map frame."""

    def __init__(self, navmap, max_keypoints: int = 800) -> None:
        self.navmap = navmap
        shared = navmap.shared.setdefault("map-odometry", {})
        self._frames: dict[int, FrameFeatures] = shared.setdefault("frames", {})
        self._steps: dict[int, np.ndarray | None] = shared.setdefault("steps", {})
        self.checker = CovisibilityChecker(navmap.run.intrinsics)
        self._keypoints = SiftKeypoints(max_keypoints)

    def features(self, view: View) -> FrameFeatures:
        return self.checker.frame(*self._keypoints(to_gray(view.rgb)), view.depth)

    def frame(self, i: int) -> FrameFeatures:
        if i not in self._frames:
            self._frames[i] = self.features(self.navmap.view(i))
        return self._frames[i]

    def points(self, f: FrameFeatures, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Camera-frame 3D points of keypoints and whether their depth is valid."""
        intr = self.checker.intr
        ui = np.clip(np.rint(uv[:, 0]).astype(np.intp), 0, intr.width - 1)
        vi = np.clip(np.rint(uv[:, 1]).astype(np.intp), 0, intr.height - 1)
        z = f.depth[vi, ui].astype(np.float64)
        x = (uv[:, 0] - intr.cx) / intr.fx * z
        y = (uv[:, 1] - intr.cy) / intr.fy * z
        return np.stack([x, y, z], axis=1), f.valid[vi, ui]

    def pose(
        self, a: FrameFeatures, b: FrameFeatures, min_inliers: int = 6, fallback: bool = True
    ) -> np.ndarray | None:
        """Transform from a's camera to b's: a planar rigid fit of the matched keypoints' 3D
        points (both frames have depth; the robot moves on the floor) that at least
        `min_inliers` agree with, else (with `fallback`) PnP."""
        pairs = self.checker.matches(a, b)
        pa, oka = self.points(a, a.keypoints[pairs[:, 0]])
        pb, okb = self.points(b, b.keypoints[pairs[:, 1]])
        ok = oka & okb
        t = planar_ransac(pa[ok], pb[ok], min_inliers=min_inliers)
        if t is None and fallback:
            t = self.checker.best_pose(a, b)[0]
        return t

    def step(self, k: int) -> np.ndarray | None:
        """Transform from map frame k's camera to frame k + 1's (None where no fit is found)."""
        if k not in self._steps:
            self._steps[k] = self.pose(self.frame(k), self.frame(k + 1))
        return self._steps[k]

    def camera_poses(
        self, live: View, reference: int, frames: list[int], fallback: bool = True
    ) -> np.ndarray:
        """Robot-frame poses (x forward, y left, heading) of the cameras of `frames` (each
        below `reference`, in descending order) seen from the live camera; stops at the
        first frame the odometry chain does not reach. The live-to-reference pose falls
        back to the identity (the live view was matched to the reference) when no fit is
        found, or, without `fallback`, there are no poses."""
        t_live_ref = self.pose(self.features(live), self.frame(reference))
        if t_live_ref is None and not fallback:
            return np.zeros((0, 3))
        ref_to_live = np.eye(4) if t_live_ref is None else np.linalg.inv(t_live_ref)
        lo = min(frames, default=reference)
        steps = [None] * lo + [self.step(k) for k in range(lo, reference)]
        out = []
        for f in frames:
            t_f_ref = chained_pose(steps, f, reference)
            if t_f_ref is None:
                break
            t = ref_to_live @ t_f_ref
            forward = t[:3, 2]  # the camera's optical axis in the live camera frame
            # camera (right, down, forward) -> robot (forward, left)
            out.append([t[2, 3], -t[0, 3], math.atan2(-forward[0], forward[2])])
        return np.asarray(out, np.float64).reshape(-1, 3)


@dataclass
class RouteReversal:
    """The path back and its following by wheel odometry. Every `anchor_every` metres the
    robot turns to face the way the map camera looked at the next path frame, and a
    localization there re-measures the rest of the path from that frame (`anchor`): dead
    reckoning over the map run's odometry drifts by about a tenth of the distance."""

    rise: float = 0.3  # without a look-around: drive back when the first view's costs rise
    # with range by more than this per metre (facing away from the goal; see look_around)
    max_frames: int = 40  # frames behind the reference considered (about 12 m)
    margin: float = 0.5  # metres of cost the frames behind must save to drive back
    reach: float = 0.2  # a path point within this distance is reached
    anchor_every: float = 0.0  # metres between looks back to re-anchor (0: never)
    anchor_perceptions: int = 3  # tries to localize once facing back
    tolerance: float = 0.15  # rad: facing back is done within this of the heading
    # at the end of the path, if lost, turn to face the way the map camera looked at its last
    # frame (the one view the map has of that place) until a perception localizes
    face_end: bool = False
    # re-measure the rest of the path from every perception that localizes on one of its
    # next frames, not only when looking back
    follow: bool = False
    # drives back allowed after the first: when one ends (done or stopped), the next
    # localization checks the view again as the first did, and may drive back again (a drive
    # back ends at the cheapest frame within `max_frames`, which may face away once more)
    repeat: int = 0
    # drive back behind whichever view verified at that localization has the cheapest frames
    # behind it, not only behind the reference: where the route passed twice, the frames
    # behind the other pass may lead to the goal
    passes: bool = False
    # stop at a localization whose reference score is no higher than the cost of the frame
    # the drive back ends at: the live view already shows a place as cheap as that end (on
    # another pass of the route, through a loop), and its costmap leads on from there
    arrive: bool = False
    _pose: np.ndarray = field(default_factory=lambda: np.zeros(3), init=False)
    _path: list = field(default_factory=list, init=False)  # (x, y, yaw, frame), next last
    _driven: float = field(default=0.0, init=False)  # metres since the last anchor
    _tries: int = field(default=-1, init=False)  # perceptions left facing back (-1: not)
    _facing: float | None = field(default=None, init=False)  # heading to face at the end
    _was_active: bool = field(default=False, init=False)  # at the last `ended` call
    _end_score: float = field(default=-math.inf, init=False)  # cost of the path's last frame
    reversals: int = field(default=0, init=False)
    anchors: int = field(default=0, init=False)
    arrivals: int = field(default=0, init=False)

    def reset(self) -> None:
        self._pose = np.zeros(3)
        self._path = []
        self._driven, self._tries, self._facing = 0.0, -1, None
        self._was_active = False
        self._end_score = -math.inf
        self.reversals = self.anchors = self.arrivals = 0

    @property
    def active(self) -> bool:
        return bool(self._path)

    @property
    def following(self) -> bool:
        """Driving back with `follow`: every localization on the way re-measures the path."""
        return self.follow and self.active

    @property
    def pose(self) -> np.ndarray:
        return self._pose.copy()

    def move(self, odometry: np.ndarray) -> None:
        self._pose = integrate(self._pose, odometry)
        if self.active:
            self._driven += float(np.hypot(odometry[0], odometry[1]))

    def ended(self) -> bool:
        """Called once per step: True at the first call after a drive back ended (its path
        done, or stopped) while `repeat` allows another one."""
        ended = self._was_active and not self.active
        self._was_active = self.active
        return ended and self.reversals <= self.repeat

    def frames_back(self, reference: int, frame_costs: np.ndarray, score: float) -> list[int]:
        """Map frames from the one behind the reference down to the cheapest within
        `max_frames` (descending), or [] when none is `margin` cheaper than `score` (the
        reference score of the best view found)."""
        lo = max(0, reference - self.max_frames)
        behind = frame_costs[lo:reference]
        if not len(behind) or not np.isfinite(behind).any():
            return []
        cheapest = lo + int(np.argmin(behind))
        if frame_costs[cheapest] > score - self.margin:
            return []
        return list(range(reference - 1, cheapest - 1, -1))

    def pass_back(
        self, passes: list[int], frame_cost: Callable[[int], float], score: float
    ) -> tuple[int, list[int]]:
        """The frame of `passes` (the reference first) to drive back behind and the frames
        back (`frames_back`, from the frames' costs `frame_cost(f)`): with `passes`, the one
        whose frames back end cheapest (the first of equals) among the reference and the
        frames of other passes (more than `max_frames` from it along the run: the
        reference's own neighbours only shift the path by a frame or two), else the
        reference."""
        ref = passes[0]
        others = [p for p in passes[1:] if abs(p - ref) > self.max_frames] if self.passes else []
        costs = np.full(max([ref, *others]), np.inf)
        for p in [ref, *others]:
            for f in range(max(0, p - self.max_frames), p):
                costs[f] = frame_cost(f)
        best, best_frames = ref, self.frames_back(ref, costs, score)
        for p in others:
            frames = self.frames_back(p, costs, score)
            if frames and (not best_frames or costs[frames[-1]] < costs[best_frames[-1]]):
                best, best_frames = p, frames
        return best, best_frames

    def start(
        self,
        poses: np.ndarray,
        frames: list[int],
        at: np.ndarray | None = None,
        end_score: float = -math.inf,
    ) -> None:
        """Drive through robot-frame `poses` (x, y, heading of the map camera) of `frames`,
        in order, given where the robot was when they were measured (its odometry pose
        `at`; now if None); `end_score`: the reference score of the last frame (`arrive`)."""
        at = self._pose if at is None else at
        self._end_score = float(end_score)
        c, s = math.cos(at[2]), math.sin(at[2])
        path = [
            (at[0] + c * x - s * y, at[1] + s * x + c * y, at[2] + yaw, f)
            for (x, y, yaw), f in zip(poses, frames, strict=False)
        ]
        self._path = path[::-1]
        self._driven, self._tries = 0.0, -1
        if self._path:
            self.reversals += 1

    def frames_left(self) -> list[int]:
        """The path's frames still to drive through, next first."""
        return [p[3] for p in reversed(self._path)]

    def target(self) -> np.ndarray | None:
        """The next path point in the robot frame, or None once the path is done."""
        while self._path:
            rel = to_robot(np.array(self._path[-1][:2]), self._pose)
            if np.hypot(*rel) > self.reach:
                return rel
            last = self._path.pop()
            if not self._path and self.face_end:
                self._facing = last[2]
        return None

    def look_back(self) -> float | None:
        """While re-anchoring: the turn (radians, robot frame) that faces the way the map
        camera looked at the next path frame (with `face_end`, at the path's last frame once
        it is reached); 0 once facing it; None when driving on."""
        if self._facing is not None:
            return self._turn_to(self._facing)
        if self._tries < 0 and self.anchor_every > 0 and self._driven >= self.anchor_every:
            if len(self._path) > 2:
                self._tries = self.anchor_perceptions
            self._driven = 0.0
        if self._tries < 0 or not self._path:
            return None
        return self._turn_to(self._path[-1][2])

    def _turn_to(self, heading: float) -> float:
        """The turn (radians) from the robot's heading to `heading`; 0 within `tolerance`."""
        err = (heading - self._pose[2] + math.pi) % (2 * math.pi) - math.pi
        return 0.0 if abs(err) <= self.tolerance else err

    def perceived(self) -> None:
        """One perception while facing back did not anchor the path (at the path's end:
        the perception facing its last frame is done)."""
        if self._facing is not None:
            self._facing = None
            return
        if self._tries > 0:
            self._tries -= 1
        if self._tries == 0:
            self._tries = -1

    def localized(self, score: float = math.inf) -> None:
        """A perception found a reference (of reference score `score`): no need to face the
        last map view any more; with `arrive`, the drive back stops if the reference is no
        more costly than the path's last frame."""
        self._facing = None
        if self.arrive and self.active and score <= self._end_score:
            self.stop()
            self.arrivals += 1

    def anchor(self, poses: np.ndarray, frames: list[int]) -> None:
        """The rest of the path re-measured from a localization (as `start`, from here)."""
        reversals = self.reversals
        self.start(poses, frames, end_score=self._end_score)
        self.reversals = reversals
        self.anchors += 1

    def stop(self) -> None:
        self._path = []
        self._tries, self._facing = -1, None

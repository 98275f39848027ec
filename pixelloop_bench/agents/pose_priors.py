"""Prior poses of the live camera relative to map frames, for matching by projection
(`perception/guided_matching`): each verified candidate's relative pose is kept in the robot's
odometry frame and carried to later perceptions by wheel odometry; a map frame near one so
kept (within `chain` frames along the run) is reached through the map run's visual odometry
(`route_reversal.MapOdometry`, RGB and sensor depth only). Priors older than `max_age`
perceptions are dropped. No ground truth is used.

With `carry` > 0, a perception that verifies no map frame may stand on a kept pose up to
`carry` perceptions old instead (dead reckoning): the live pixels with sensor depth are moved
by that pose into the map frame and kept where the map frame's sensor depth agrees
(`carried_matches`), as the ground-truth matcher does with true poses and rendered depth.
The simulator's wheel odometry has no slip, so carried poses are as good as the fit they
started from; a real robot's would drift.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pixelloop_bench.loops.odometry import chained_pose
from pixelloop_bench.perception.classical import RelativePose


def camera_step(odometry: np.ndarray) -> np.ndarray:
    """4x4 transform from the camera frame after a step of wheel odometry (forward, left,
    turn in the robot frame before it) to the camera frame before it; the camera (x right,
    y down, z forward) sits above the robot's centre."""
    fwd, left, turn = (float(v) for v in odometry)
    c, s = math.cos(turn), math.sin(turn)
    t = np.eye(4)
    t[:3, :3] = [[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]]
    t[:3, 3] = (-left, 0.0, fwd)
    return t


def as_matrix(pose: RelativePose) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = pose.R, np.ravel(pose.t)
    return t


@dataclass
class PosePriors:
    max_age: int = 10  # perceptions a kept pose stays usable
    chain: int = 2  # map frames either side of a kept one reached by the map run's odometry
    carry: int = 0  # perceptions a kept pose may stand in for a failed verification
    carry_frames: int = 2  # the most recently kept frames tried then
    _camera: np.ndarray = field(default_factory=lambda: np.eye(4), init=False, repr=False)
    _kept: dict = field(default_factory=dict, init=False, repr=False)  # frame -> (odo -> frame,
    # perception it was kept at); _camera: live camera -> odometry frame
    _perception: int = field(default=0, init=False)

    def reset(self, map_odometry=None) -> None:
        self._map_odometry = map_odometry
        self._camera = np.eye(4)
        self._kept = {}
        self._perception = 0

    def move(self, odometry: np.ndarray) -> None:
        """One step of wheel odometry."""
        self._camera = self._camera @ camera_step(odometry)

    def observe(self, candidates) -> None:
        """After a perception: keep the verified candidates' poses (live -> map frame)."""
        self._perception += 1
        to_live = np.linalg.inv(self._camera)
        for c in candidates:
            if c.pose is not None:
                self._kept[c.frame] = (as_matrix(c.pose) @ to_live, self._perception)
        old = [f for f, (_, k) in self._kept.items() if self._perception - k >= self.max_age]
        for f in old:
            del self._kept[f]

    def prior(self, frame: int) -> RelativePose | None:
        """The live camera's pose in map frame `frame` (x_frame = R x_live + t), or None."""
        if frame in self._kept:
            odo_to_frame = self._kept[frame][0]
        else:
            odo_to_frame = self._chained(frame)
            if odo_to_frame is None:
                return None
        t = odo_to_frame @ self._camera
        return RelativePose(t[:3, :3], t[:3, 3], 0)

    def carried(self) -> list[tuple[int, RelativePose]]:
        """Kept poses young enough to stand in for a failed verification, newest first."""
        if self.carry < 1:
            return []
        young = [(k, f) for f, (_, k) in self._kept.items() if self._perception - k < self.carry]
        young.sort(key=lambda kf: (-kf[0], kf[1]))
        return [(f, self.prior(f)) for _, f in young[: self.carry_frames]]

    def _chained(self, frame: int) -> np.ndarray | None:
        """odo -> `frame` through the nearest kept frame within `chain` along the map run."""
        if self._map_odometry is None or self.chain < 1:
            return None
        near = [f for f in self._kept if 0 < abs(f - frame) <= self.chain]
        if not near:
            return None
        f = min(near, key=lambda g: (abs(g - frame), g))
        lo, hi = min(f, frame), max(f, frame)
        steps = [None] * lo + [self._map_odometry.step(k) for k in range(lo, hi)]
        t = chained_pose(steps, lo, hi)  # lo -> hi
        if t is None:
            return None
        f_to_frame = t if f == lo else np.linalg.inv(t)
        return f_to_frame @ self._kept[f][0]


def pose_matcher(navmap):
    """The matcher of `carried_matches` for this map (one per map, shared by episodes): the
    ground-truth matcher's projection with tolerances for sensor depth noise."""
    from pixelloop_bench.perception.gt_matcher import GTMatcher

    if "pose-matcher" not in navmap.shared:
        navmap.shared["pose-matcher"] = GTMatcher(depth_atol=0.05, depth_rtol=0.03)
    return navmap.shared["pose-matcher"]


def carried_candidates(priors: PosePriors, live, navmap, min_matches: int) -> list:
    """Map frames matched from the recent poses `priors` carries (dead reckoning), for a
    perception that verified none: those with at least `min_matches` carried matches."""
    from pixelloop_bench.agents.localization import Candidate

    matcher = pose_matcher(navmap)
    out = []
    for f, pose in priors.carried():
        m = carried_matches(live, navmap.view(f), pose, matcher)
        if len(m) >= min_matches:
            out.append(Candidate(f, m))
    return out


def carried_matches(live, frame, pose: RelativePose, matcher) -> object:
    """Matches of the live view to a map frame from a pose of the live camera in that frame
    (x_frame = R x_live + t) and both views' sensor depth: `matcher` is a `GTMatcher` (with
    tolerances for sensor noise) given the pose and the sensor depth as if they were true."""
    from dataclasses import replace

    a = replace(live, pose=as_matrix(pose), gt_depth=live.depth)
    b = replace(frame, pose=np.eye(4), gt_depth=frame.depth)
    return matcher.match(a, b)

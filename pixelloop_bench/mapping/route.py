"""The mapping route: a long drive that plays the teleoperator of the paper's mapping runs.

The route is a chain of sub-trajectories, each a centred path to the next target: the part of
the scene farthest from everything driven so far (exploration), now and then a far place
(long traversals that pass earlier places again, in either direction), and at the end
returns until the route is long enough and has revisited enough places. Every step obeys the
environment's kinematics and is checked collision-free; some targets end with a look-around.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import skfmm

from pixelloop_bench.mapping.paths import centred_path, clearance_speed
from pixelloop_bench.scenes.scene import Scene
from pixelloop_bench.sim.kinematics import MotionLimits, unicycle_step, wrap_angle
from pixelloop_bench.sim.pursuit import PurePursuit


class RouteError(RuntimeError):
    """The planner could not meet the route's constraints."""


@dataclass(frozen=True)
class RouteConfig:
    """What a mapping route must achieve; defaults are the benchmark's."""

    seed: int = 0  # planner seed (tries derive their own)
    frame_spacing: float = 0.3  # metres driven between frames
    frame_turn: float = 0.5  # radians turned between frames (look-arounds)
    min_length: float = 85.0  # metres driven
    max_length: float = 120.0  # metres driven
    min_frames: int = 300  # frames recorded
    max_frames: int = 400  # frames recorded
    coverage_radius: float = 2.0  # metres a driven place covers
    min_coverage: float = 0.92  # share of the floor covered
    min_subtrajectories: int = 4  # legs of the route
    min_revisits: int = 6  # revisit events
    revisit_radius: float = 1.0  # metres: a frame this near an earlier one revisits it
    revisit_gap: int = 10  # frames between a place and its revisit
    look_around_prob: float = 0.25  # chance a leg ends with a look-around
    target_clearance: float = 0.3  # metres from walls
    max_steps: int = 20000  # planner steps before giving up
    attempts: int = 12  # planning tries (seeds derived from `seed`) before giving up

    def __post_init__(self) -> None:
        if not 0 < self.min_length <= self.max_length:
            raise ValueError(f"need 0 < min_length <= max_length, got {self}")
        if not 0 < self.min_coverage <= 1:
            raise ValueError(f"min_coverage must be in (0, 1], got {self.min_coverage}")

    @classmethod
    def for_split(cls, split: str, **overrides) -> RouteConfig:
        """Benchmark-sized routes, or short ones for the tiny CI scenes."""
        if split == "smoke":
            base = dict(
                min_length=14.0,
                max_length=40.0,
                min_frames=40,
                max_frames=160,
                min_subtrajectories=3,
                min_revisits=2,
            )
            return cls(**{**base, **overrides})
        return cls(**overrides)

    @classmethod
    def for_scene(cls, scene: Scene, **overrides) -> RouteConfig:
        """The route of a scene: the benchmark's for its own splits, the CI one for the tiny
        scenes, and for a user's scene targets scaled with its navigable area (see
        `route_targets.scaled_targets`); the spec's `route:` block and `overrides` come last."""
        if scene.split == "user":
            from pixelloop_bench.mapping.route_targets import scaled_targets

            base = scaled_targets(scene.navgrid.area())
        else:
            base = dataclasses.asdict(cls.for_split(scene.split))
        try:
            return cls(**{**base, **scene.route_overrides, **overrides})
        except ValueError as exc:
            raise ValueError(f"scene {scene.name}: route: {exc}") from exc


@dataclass(frozen=True)
class RevisitEvent:
    frame: int  # the revisiting frame
    earlier: int  # the frame it comes back to
    distance: float
    heading_change: float  # radians, 0..pi


@dataclass
class Route:
    """Per-step states of the drive and the frames recorded from it."""

    steps: np.ndarray  # (S, 3) x, y, yaw
    subtrajectory: np.ndarray  # (S,) index of the sub-trajectory of each step
    frames: np.ndarray  # (F,) step index of each recorded frame
    config: RouteConfig
    collisions: int = 0
    stats: dict = field(default_factory=dict)

    @property
    def frame_states(self) -> np.ndarray:
        return self.steps[self.frames]

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.steps[:, :2], axis=0), axis=1).sum())

    def frame_arclength(self) -> np.ndarray:
        """Distance driven from the start to each frame."""
        s = np.concatenate(
            [[0.0], np.cumsum(np.linalg.norm(np.diff(self.steps[:, :2], axis=0), axis=1))]
        )
        return s[self.frames]


def plan_route(scene: Scene, config: RouteConfig) -> Route:
    """A route over the scene meeting `config`, deterministic from config.seed: the first of
    `config.attempts` planning tries (each with its own derived seed) that meets every
    constraint."""
    failures = []
    for attempt in range(config.attempts):
        rng = np.random.default_rng([config.seed, attempt])
        try:
            route = _Planner(scene, config, rng).run()
        except RouteError as exc:
            failures.append(f"try {attempt}: {exc}")
            continue
        route.stats["attempt"] = attempt
        return route
    raise RouteError(
        f"{scene.name}: no mapping route met the constraints in {config.attempts} tries "
        f"(first: {failures[0].partition(': ')[2]}); set the targets in the scene spec's "
        "`route:` block"
    )


class _Planner:
    def __init__(self, scene: Scene, config: RouteConfig, rng: np.random.Generator) -> None:
        self.grid = scene.navgrid
        self.oracle = scene.oracle
        self.floorplan = scene.floorplan
        self.cfg = config
        self.rng = rng
        self.speed = clearance_speed(self.grid)
        self.limits = MotionLimits()
        self.states: list[tuple[float, float, float]] = []
        self.sub: list[int] = []
        self.visited = np.zeros(self.grid.shape, bool)
        self.collisions = 0

    def run(self) -> Route:
        cfg = self.cfg
        x, y = self._start()
        self.states.append((x, y, float(self.rng.uniform(-math.pi, math.pi))))
        self.sub.append(0)
        self._mark(x, y)
        k = 0
        while True:
            route = self._route()
            stats = route_stats(route, self.grid, self.floorplan)
            done_cover = stats["coverage"] >= cfg.min_coverage
            if done_cover and self._complete(stats):
                route.stats = stats
                return route
            too_long = stats["length_m"] > cfg.max_length or stats["frames"] > cfg.max_frames
            if too_long or len(self.states) > cfg.max_steps:
                raise RouteError(
                    f"route reached {stats['length_m']:.0f} m (max {cfg.max_length}) and "
                    f"{stats['frames']} frames (max {cfg.max_frames}) with coverage "
                    f"{stats['coverage']:.2f} and {stats['revisits']} revisits"
                )
            target = self._explore_target(far=(k % 3 == 2)) if not done_cover else None
            if target is None:
                target = self._unvisited_room_target()
            if target is None:
                target = self._return_target()
            self._drive_to(target, k)
            if self.rng.random() < cfg.look_around_prob:
                self._look_around(k)
            k += 1

    def _complete(self, stats: dict) -> bool:
        cfg = self.cfg
        return (
            stats["rooms_visited"] == stats["rooms"]
            and cfg.min_length <= stats["length_m"] <= cfg.max_length
            and stats["frames"] <= cfg.max_frames
            and stats["frames"] >= cfg.min_frames
            and stats["subtrajectories"] >= cfg.min_subtrajectories
            and stats["revisits"] >= cfg.min_revisits
            and stats["revisits_same_heading"] >= 1
            and stats["revisits_opposite_heading"] >= 1
        )

    def _start(self) -> tuple[float, float]:
        clear = self.grid.clearance()
        rows, cols = np.nonzero((self.grid.islands == 0) & (clear >= clear.max() * 0.6))
        k = int(self.rng.integers(len(rows)))
        x, y = self.grid.cell_to_world(rows[k], cols[k])
        return float(x), float(y)

    def _unvisited_room_target(self) -> np.ndarray | None:
        """The most open place of the nearest room the route has not entered yet."""
        if self.floorplan is None:
            return None
        route = self._route()
        xy = route.steps[:, :2]
        x, y, _ = self.states[-1]
        travel = self.oracle.distance_field((x, y))
        clear = self.grid.clearance()
        best, best_d = None, np.inf
        for room in self.floorplan["rooms"]:
            x0, y0, x1, y1 = room["interior"]
            inside = (xy[:, 0] > x0) & (xy[:, 0] < x1) & (xy[:, 1] > y0) & (xy[:, 1] < y1)
            if inside.any():
                continue
            r0, c0 = self.grid.world_to_cell((x0, y0))
            r1, c1 = self.grid.world_to_cell((x1, y1))
            sub = np.where(self.grid.islands[r0:r1, c0:c1] == 0, clear[r0:r1, c0:c1], -1.0)
            r, c = np.unravel_index(int(np.argmax(sub)), sub.shape)
            d = travel[r0 + r, c0 + c]
            if sub[r, c] > 0 and d < best_d:
                best, best_d = self.grid.cell_to_world(r0 + r, c0 + c), d
        return best

    def _mark(self, x: float, y: float) -> None:
        r, c = self.grid.world_to_cell((x, y))
        self.visited[r, c] = True

    def _uncovered_distance(self) -> np.ndarray:
        return route_distance_field(self.grid, self.visited)

    def _candidates(self) -> np.ndarray:
        clear = self.grid.clearance()
        want = min(self.cfg.target_clearance, 0.8 * float(clear.max()))
        return (self.grid.islands == 0) & (clear >= want)

    def _explore_target(self, far: bool) -> np.ndarray | None:
        """The most uncovered place, discounted by how far it is to drive (or, for a far
        target, simply the farthest uncovered place)."""
        gap = self._uncovered_distance()
        mask = self._candidates() & (gap > self.cfg.coverage_radius)
        if not mask.any():
            return None
        x, y, _ = self.states[-1]
        travel = self.oracle.distance_field((x, y))
        mask &= np.isfinite(travel) & np.isfinite(gap)
        with np.errstate(invalid="ignore"):
            score = np.where(mask, travel if far else gap - travel, -np.inf)
        r, c = np.unravel_index(int(np.argmax(score)), score.shape)
        return self.grid.cell_to_world(r, c)

    def _return_target(self) -> np.ndarray:
        """A place driven through long ago, far from here: returning revisits it."""
        states = np.asarray(self.states)
        x, y, _ = states[-1]
        early = states[: max(1, len(states) // 2)]
        d = np.hypot(early[:, 0] - x, early[:, 1] - y)
        k = int(np.argmax(d + self.rng.uniform(0, 0.5, len(d))))
        snapped = self.oracle.snap_point(early[k, :2], max_dist=0.2)
        return early[k, :2] if snapped is None else snapped[:2]

    def _drive_to(self, target: np.ndarray, sub: int) -> None:
        x, y, yaw = self.states[-1]
        path = centred_path(self.grid, (x, y), target, self.speed)
        follower = PurePursuit(path, self.limits, grid=self.grid)
        for _ in range(int(4 * follower.length / self.limits.max_forward) + 200):
            if follower.remaining(x, y) < 0.08:
                return
            forward, turn = follower.act(x, y, yaw)
            self._step(forward, turn, sub)
            x, y, yaw = self.states[-1]
        raise RouteError(f"could not follow the path to {np.round(target, 2).tolist()}")

    def _look_around(self, sub: int) -> None:
        """Turn one way and back, as an operator looking around a room."""
        angle = float(self.rng.uniform(0.8, 1.6)) * (1 if self.rng.random() < 0.5 else -1)
        n = int(round(abs(angle) / self.limits.max_turn))
        for turn in [math.copysign(self.limits.max_turn, angle)] * n + [
            -math.copysign(self.limits.max_turn, angle)
        ] * n:
            self._step(0.0, turn, sub)

    def _step(self, forward: float, turn: float, sub: int) -> None:
        x, y, yaw = self.states[-1]
        res = unicycle_step(self.grid, x, y, yaw, forward, turn)
        if res.collided:
            self.collisions += 1
            raise RouteError(f"the route collided at ({x:.2f}, {y:.2f})")
        self.states.append((res.x, res.y, res.yaw))
        self.sub.append(sub)
        self._mark(res.x, res.y)

    def _route(self) -> Route:
        steps = np.asarray(self.states)
        return Route(
            steps, np.asarray(self.sub), select_frames(steps, self.cfg), self.cfg, self.collisions
        )


def select_frames(steps: np.ndarray, cfg: RouteConfig) -> np.ndarray:
    """A frame whenever the robot has driven frame_spacing or turned frame_turn since the last."""
    frames = [0]
    dist = turned = 0.0
    for i in range(1, len(steps)):
        dist += math.hypot(steps[i, 0] - steps[i - 1, 0], steps[i, 1] - steps[i - 1, 1])
        turned += abs(wrap_angle(steps[i, 2] - steps[i - 1, 2]))
        if dist >= cfg.frame_spacing - 1e-9 or turned >= cfg.frame_turn - 1e-9:
            frames.append(i)
            dist = turned = 0.0
    return np.asarray(frames)


def revisit_events(route: Route) -> list[RevisitEvent]:
    """Runs of frames that come within revisit_radius of a frame at least revisit_gap frames
    earlier; one event per run, described by its closest pair."""
    cfg = route.config
    st = route.frame_states
    xy = st[:, :2]
    events, run = [], []
    for j in range(len(st)):
        earlier = xy[: max(0, j - cfg.revisit_gap)]
        if len(earlier):
            d = np.hypot(earlier[:, 0] - xy[j, 0], earlier[:, 1] - xy[j, 1])
            i = int(np.argmin(d))
            if d[i] <= cfg.revisit_radius:
                run.append((float(d[i]), j, i))
                continue
        if run:
            events.append(min(run))
            run = []
    if run:
        events.append(min(run))
    return [RevisitEvent(j, i, d, abs(wrap_angle(st[j, 2] - st[i, 2]))) for d, j, i in events]


def route_distance_field(grid, visited: np.ndarray) -> np.ndarray:
    """Geodesic distance (through free space, not through walls) from every navigable cell to
    the nearest visited cell; inf where no visited cell can be reached."""
    phi = np.where(visited, -1.0, 1.0)
    field = skfmm.distance(np.ma.MaskedArray(phi, ~grid.navigable), dx=grid.cell_size)
    out = np.ma.filled(field.astype(np.float64), np.inf)
    out[visited] = 0.0
    return np.where(grid.navigable, np.maximum(out, 0.0), np.inf)


def coverage(route: Route, grid, radius: float) -> float:
    """Share of navigable cells within `radius` of the driven route, measured geodesically
    (a room behind a wall is not covered by a route passing outside it)."""
    visited = np.zeros(grid.shape, bool)
    rows, cols = grid.world_to_cell(route.steps[:, :2])
    visited[rows, cols] = True
    return float((route_distance_field(grid, visited)[grid.navigable] <= radius).mean())


def rooms_visited(route: Route, floorplan: dict | None) -> tuple[int, int]:
    """(rooms whose floor the route drives over, rooms) of a procedural scene's floor plan."""
    if floorplan is None:
        return (0, 0)
    xy = route.steps[:, :2]
    hit = 0
    for room in floorplan["rooms"]:
        x0, y0, x1, y1 = room["interior"]
        hit += bool(((xy[:, 0] > x0) & (xy[:, 0] < x1) & (xy[:, 1] > y0) & (xy[:, 1] < y1)).any())
    return hit, len(floorplan["rooms"])


def route_stats(route: Route, grid, floorplan: dict | None = None) -> dict:
    events = revisit_events(route)
    heading = np.array([e.heading_change for e in events])
    visited, rooms = rooms_visited(route, floorplan)
    return {
        "rooms_visited": visited,
        "rooms": rooms,
        "length_m": round(route.length, 2),
        "frames": int(len(route.frames)),
        "steps": int(len(route.steps)),
        "subtrajectories": int(route.subtrajectory.max()) + 1,
        "revisits": len(events),
        "revisits_same_heading": int((heading < math.radians(45)).sum()),
        "revisits_opposite_heading": int((heading > math.radians(90)).sum()),
        "coverage": round(coverage(route, grid, route.config.coverage_radius), 4),
        "collisions": route.collisions,
    }

"""Choose the episodes of a protocol: goals seen in map frames, starts at other map frames.

Per scene: `goals_per_scene` goal frames spread over the scene, each with starts whose
geodesic distance d0 lies in range and whose detour ratio (route length between the frames
over d0) gives a share of shortcut episodes. Every episode is driven by the geodesic oracle
first; one it cannot finish is never produced.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pixelloop_bench.mapping.maprun import MapRun
from pixelloop_bench.protocol.feasibility import oracle_rollout
from pixelloop_bench.protocol.schema import Episode
from pixelloop_bench.scenes.scene import Scene
from pixelloop_bench.sim.camera import backproject, transform

GOAL_SNAP = 0.3  # metres the floor point seen at the goal pixel may be off the grid
GOAL_CLEARANCE = 0.25  # metres from obstacles: goals stand in open floor, not against walls
FLOOR_TOLERANCE = 0.05  # metres a mesh's floor point may lie off the grid's ground height


@dataclass(frozen=True)
class ProtocolConfig:
    name: str  # the protocol's name in records and tables
    seed: int = 0  # generator seed
    goals_per_scene: int = 3  # goal frames per scene
    starts_per_goal: tuple[int, int] = (3, 5)  # allowed range per goal
    total_episodes: int = 73  # episodes over all scenes
    d0_range: tuple[float, float] = (3.0, 20.0)  # geodesic start-to-goal metres
    shortcut_share: float = 0.5  # of each goal's starts, at detour ratio >= 2
    min_goal_separation: float = 4.0  # geodesic metres between goals of a scene
    min_start_separation: float = 1.0  # metres between starts of a goal
    goal_depth: tuple[float, float] = (1.0, 3.0)  # distance of the seen floor point
    max_steps: int = 750  # steps per episode
    success_radius: float = 0.5  # metres (geodesic) from the goal

    def to_dict(self) -> dict:
        from dataclasses import asdict

        return asdict(self)


def goal_pixel(scene: Scene, run: MapRun, i: int, depth_range: tuple[float, float]):
    """The pixel of frame i whose floor point best serves as a goal: on the floor, in range,
    on the grid, nearest the lower centre of the image. (u, v, point) or None."""
    intr = run.intrinsics
    depth = run.depth(i)
    inst = run.instance(i)
    floor_ids = np.array([b["category"] == "floor" for b in scene.bodies] + [False])
    world = transform(run.poses[i], backproject(depth, intr))
    ok = np.isfinite(depth) & (depth >= depth_range[0]) & (depth <= depth_range[1])
    if floor_ids.any():
        ok &= floor_ids[np.where(inst >= 0, inst, -1)]
    else:  # an imported mesh names no floor: the surface at the navigation grid's ground
        ok &= np.abs(world[..., 2] - scene.navgrid.ground_z) <= FLOOR_TOLERANCE
    h, w = depth.shape
    v, u = np.mgrid[0:h, 0:w]
    ok &= v >= h // 2
    if not ok.any():
        return None
    score = np.hypot((u - w / 2) / w, (v - 0.75 * h) / h)
    clearance = scene.navgrid.clearance()
    order = np.argsort(np.where(ok, score, np.inf), axis=None)
    for flat in order[: int(ok.sum())][:200]:
        r, c = np.unravel_index(flat, ok.shape)
        p = world[r, c]
        snapped = scene.oracle.snap_point(p[:2], max_dist=GOAL_SNAP)
        if snapped is None or scene.oracle.island(snapped) != 0:
            continue
        if clearance[scene.navgrid.world_to_cell(snapped)] >= GOAL_CLEARANCE:
            return int(c), int(r), snapped
    return None


def scene_episodes(
    scene: Scene, run: MapRun, cfg: ProtocolConfig, rng: np.random.Generator, counts: list[int]
) -> list[Episode]:
    """Episodes of one scene; `counts` gives the number of starts of each goal."""
    goals = _choose_goals(scene, run, cfg, rng)
    episodes = []
    for g, ((frame, (u, v, point)), n_starts) in enumerate(zip(goals, counts, strict=True)):
        for s, cand in enumerate(_choose_starts(scene, run, frame, point, n_starts, cfg, rng)):
            x, y, yaw = run.states[cand.frame]
            episodes.append(
                Episode(
                    id=f"{scene.name}-g{g}-s{s}",
                    scene=scene.name,
                    scene_key=scene.key,
                    map_run=run.key,
                    start_frame=cand.frame,
                    start_pose=(round(float(x), 6), round(float(y), 6), round(float(yaw), 6)),
                    goal_frame=int(frame),
                    goal_pixel=(u, v),
                    goal_position=tuple(round(float(c), 6) for c in point),
                    d0=round(float(cand.d0), 4),
                    detour_ratio=round(float(cand.detour), 4),
                )
            )
    return episodes


def _choose_goals(scene: Scene, run: MapRun, cfg: ProtocolConfig, rng: np.random.Generator):
    """Goal frames spread over the scene: each far (geodesically) from the goals before it."""
    oracle = scene.oracle
    goals: list[tuple[int, tuple]] = []
    for i in rng.permutation(len(run)):
        found = goal_pixel(scene, run, int(i), cfg.goal_depth)
        if found is None:
            continue
        if all(
            oracle.geodesic_distance(found[2], g[1][2]) >= cfg.min_goal_separation for g in goals
        ):
            goals.append((int(i), found))
        if len(goals) == cfg.goals_per_scene:
            return goals
    raise ValueError(
        f"{scene.name}: found only {len(goals)} goals {cfg.min_goal_separation} m apart, "
        f"need {cfg.goals_per_scene}"
    )


@dataclass(frozen=True)
class _Start:
    frame: int
    d0: float
    detour: float
    xy: tuple[float, float]
    yaw: float


def _choose_starts(
    scene: Scene,
    run: MapRun,
    goal_frame: int,
    goal,
    n: int,
    cfg: ProtocolConfig,
    rng: np.random.Generator,
) -> list[_Start]:
    """Starts for one goal: about shortcut_share of them with detour ratio >= 2, the rest
    spread over lower ratios; all feasible for the oracle, all apart from each other."""
    oracle = scene.oracle
    # from the goal frame's camera to the floor point it sees: the last leg of any route
    last_leg = oracle.geodesic_distance(run.states[goal_frame][:2], goal)
    cands = []
    for j in range(len(run)):
        x, y, yaw = (float(v) for v in run.states[j])
        d0 = oracle.geodesic_distance((x, y), goal)
        if cfg.d0_range[0] <= d0 <= cfg.d0_range[1]:
            detour = (run.route_distance(j, goal_frame) + last_leg) / d0
            cands.append(_Start(j, float(d0), detour, (x, y), yaw))
    shortcut = [c for c in cands if c.detour >= 2.0]
    direct = sorted((c for c in cands if c.detour < 2.0), key=lambda c: c.detour)
    feasible = _Feasible(oracle, goal, cfg)
    picks: list[_Start] = []
    want_short = int(math.ceil(n * cfg.shortcut_share))
    _add_spread(picks, [list(rng.permutation(shortcut))], want_short, cfg, feasible)
    slices = [list(rng.permutation(part)) for part in _slices(direct, n - len(picks))]
    _add_spread(picks, slices, n - len(picks), cfg, feasible)
    if len(picks) < n:  # too few low-detour starts: more shortcuts, then anything
        _add_spread(picks, [list(rng.permutation(cands))], n - len(picks), cfg, feasible)
    if len(picks) < n:
        raise ValueError(
            f"{scene.name}: goal frame {goal_frame} has only {len(picks)} usable starts, need {n}"
        )
    return sorted(picks, key=lambda c: c.frame)


def _slices(items: list, n: int) -> list[list]:
    if n <= 0 or not items:
        return []
    return [items[a:b] for a, b in zip(*_bounds(len(items), n), strict=True) if b > a]


def _bounds(total: int, n: int) -> tuple[list[int], list[int]]:
    edges = np.linspace(0, total, n + 1).round().astype(int)
    return list(edges[:-1]), list(edges[1:])


def _add_spread(
    picks: list[_Start], pools: list[list[_Start]], n: int, cfg: ProtocolConfig, feasible
) -> None:
    """Add up to n starts, at most one per pool when there are several pools."""
    added = 0
    for pool in pools:
        for cand in pool:
            if added >= n:
                return
            if cand in picks or any(
                math.dist(cand.xy, p.xy) < cfg.min_start_separation for p in picks
            ):
                continue
            if feasible(cand):
                picks.append(cand)
                added += 1
                if len(pools) > 1:
                    break


class _Feasible:
    """Whether the geodesic oracle finishes from a start (results cached per frame)."""

    def __init__(self, oracle, goal, cfg: ProtocolConfig) -> None:
        self.oracle, self.goal, self.cfg = oracle, goal, cfg
        self.seen: dict[int, bool] = {}

    def __call__(self, cand: _Start) -> bool:
        if cand.frame not in self.seen:
            res = oracle_rollout(
                self.oracle,
                (*cand.xy, cand.yaw),
                self.goal,
                self.cfg.max_steps,
                self.cfg.success_radius,
            )
            self.seen[cand.frame] = res.success
        return self.seen[cand.frame]


def start_counts(n_goals: int, total: int, lo: int, hi: int) -> list[int]:
    """Starts per goal within [lo, hi] summing to total, as even as possible."""
    if not n_goals * lo <= total <= n_goals * hi:
        raise ValueError(
            f"{total} episodes cannot come from {n_goals} goals with {lo} to {hi} starts each"
        )
    base, extra = divmod(total, n_goals)
    return [base + (1 if k >= n_goals - extra else 0) for k in range(n_goals)]


def make_episodes(scenes: list[tuple[Scene, MapRun]], cfg: ProtocolConfig) -> list[Episode]:
    """All episodes over the scenes, deterministic from cfg.seed."""
    counts = start_counts(
        len(scenes) * cfg.goals_per_scene, cfg.total_episodes, *cfg.starts_per_goal
    )
    episodes = []
    for k, (scene, run) in enumerate(scenes):
        rng = np.random.default_rng([cfg.seed, k])
        mine = counts[k * cfg.goals_per_scene : (k + 1) * cfg.goals_per_scene]
        episodes += scene_episodes(scene, run, cfg, rng, mine)
    return episodes

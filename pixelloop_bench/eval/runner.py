"""Run agents through a protocol's episodes in the environment and record every episode.

Each episode becomes one JSON line (appended and flushed by the parent process as soon as it
is done), so a killed sweep loses only the episodes in flight, and rerunning it skips the
episodes already recorded for the same configuration. Episodes run in a process pool; each
is independent of the others (fresh agent, environment reset to the episode's start), so the
results do not depend on the number of workers.
"""

from __future__ import annotations

import json
import os
import resource
import time
import traceback
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from pixelloop_bench.agents.base import AgentContext, Privileged
from pixelloop_bench.agents.navmap import NavMap
from pixelloop_bench.agents.registry import AgentSpec, make_agent
from pixelloop_bench.eval import metrics
from pixelloop_bench.eval.errors import (
    INFRASTRUCTURE,
    InfrastructureError,
    SweepIncomplete,
    error_kind,
    first_line,
)
from pixelloop_bench.eval.workers import init_worker_process, worker_context
from pixelloop_bench.mapping.maprun import load_map_run
from pixelloop_bench.mapping.route import RouteConfig
from pixelloop_bench.perception.depth import stable_seed
from pixelloop_bench.perception.registry import matcher_uses_ground_truth
from pixelloop_bench.protocol.schema import Episode, Protocol
from pixelloop_bench.scenes.scene import load_scene
from pixelloop_bench.sim.env import PixelLoopNavEnv


def run_episode(
    env: PixelLoopNavEnv,
    agent,
    episode: Episode,
    context: AgentContext,
    spec: AgentSpec,
    protocol: Protocol,
    observe: Callable[[int, dict, object], None] | None = None,
) -> dict:
    """Drive one episode to its end; an agent error ends it as a failure with the error.
    `observe(step, observation, agent)`, if given, sees every observation right after the
    agent acted on it (for pictures; it must not change them)."""
    # OpenCV's RANSAC draws from a per-thread generator: reseed it so that an episode does not
    # depend on which episodes its worker ran before (results independent of --workers)
    draws = draw_name(episode.id, spec.seed)
    cv2.setRNGSeed(stable_seed("episode", draws) % (2**31))
    started = time.perf_counter()
    sense = SensorDepth(spec.depth, draws)
    obs, info = env.reset(options={"start": episode.start_pose, "goal": episode.goal_position})
    obs = sense(obs, 0)
    d0 = info["geodesic_distance"]
    trajectory = [list(info["pose"])]
    p, collisions, steps, error = 0.0, 0, 0, None
    render = 0.0
    try:
        agent.reset(episode, context)
        terminated = truncated = False
        while not (terminated or truncated):
            action = agent.act(obs)
            if observe is not None:
                observe(steps, obs, agent)
            t0 = time.perf_counter()
            obs, _, terminated, truncated, info = env.step(action)
            render += time.perf_counter() - t0
            obs = sense(obs, steps + 1)
            steps += 1
            p += info["displacement"]
            collisions += info["collided"]
            trajectory.append([round(v, 4) for v in info["pose"]])
    except Exception as exc:  # the sweep goes on; the episode records what went wrong
        if error_kind(exc) == INFRASTRUCTURE:  # not the agent's failure: not a result
            raise InfrastructureError(episode.id, first_line(exc)) from exc
        error = "".join(traceback.format_exception_only(type(exc), exc)).strip()
        error += "\n" + traceback.format_exc(limit=6)
    d_t = info["geodesic_distance"]
    success = error is None and d_t <= protocol.success_radius
    return {
        "episode": episode.id,
        "scene": episode.scene,
        "agent": spec.name,
        "config_key": config_key(spec, protocol),
        "loop_source": spec.loop_source,
        "matcher": spec.matcher,
        "depth": spec.depth,
        "localization": spec.localization,
        "privileged": context.privileged is not None,  # ground truth given to the agent
        "seed": spec.seed,
        "protocol": protocol.name,
        "sensor": asdict(protocol.sensor),
        "detour_ratio": episode.detour_ratio,
        "shortcut": episode.shortcut,
        "success": bool(success),
        "d0": d0,
        "d0_protocol": episode.d0,
        "dT": d_t,
        "p": p,
        "steps": steps,
        "collisions": collisions,
        "spl": metrics.spl(success, d0, p),
        "sspl": metrics.sspl(success, d0, p, d_t),
        "soft_spl": metrics.soft_spl(d0, p, d_t),
        "timings": {"render": render, "sensor": sense.seconds, **getattr(agent, "timings", {})},
        "agent_stats": dict(getattr(agent, "counts", {})),
        "wall_s": time.perf_counter() - started,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "trajectory": trajectory,
        "error": error,
    }


def draw_name(episode_id: str, seed: int) -> str:
    """What an episode's random draws (live depth noise, RANSAC) are seeded from: seed 0 is
    the episode id alone, so its draws are those of the results recorded before seeds."""
    return episode_id if seed == 0 else f"{episode_id}#seed{seed}"


class SensorDepth:
    """Replaces the rendered depth of each observation by the configuration's depth sensor
    (`gt`: unchanged; `noisy`: the RealSense-like model, seeded by episode and step); no
    return is nan."""

    def __init__(self, name: str, draws: str) -> None:
        from pixelloop_bench.perception.registry import get_depth_model

        self.model = get_depth_model(name if name != "none" else "gt")
        self.draws = draws
        self.seconds = 0.0

    def __call__(self, obs: dict, step: int) -> dict:
        t0 = time.perf_counter()
        rendered = np.where(obs["depth"] > 0, obs["depth"], np.nan).astype(np.float32)
        obs = {**obs, "depth": self.model(rendered, f"{self.draws}/{step}")}
        self.seconds += time.perf_counter() - t0
        return obs


def config_key(spec: AgentSpec, protocol: Protocol) -> str:
    return f"{protocol.name}/{protocol.sensor.tag}/{spec.key()}"


class EpisodeRunner:
    """Runs episodes of one configuration, keeping one environment per scene (the expensive
    part: the scene's bodies loaded into the renderer)."""

    def __init__(self, spec: AgentSpec, protocol: Protocol, cache_dir=None) -> None:
        self.spec, self.protocol, self.cache_dir = spec, protocol, cache_dir
        self._scene_name: str | None = None
        # a ground-truth matcher (the `gt` backend) needs the live pose and rendered depth
        self._gt_matcher = matcher_uses_ground_truth(spec.matcher)

    def open_scene(self, scene_name: str) -> None:
        """Load the scene, its map run, environment and map (kept until another scene)."""
        if self._scene_name == scene_name:
            return
        self.close()
        sensor = self.protocol.sensor
        self.scene = load_scene(self.protocol.scene_source(scene_name), self.cache_dir)
        self.run = load_map_run(
            self.scene, sensor, RouteConfig.for_scene(self.scene), self.cache_dir
        )
        self.env = PixelLoopNavEnv(
            self.scene,
            width=sensor.width,
            height=sensor.height,
            hfov=sensor.hfov,
            camera_height=sensor.camera_height,
            max_steps=self.protocol.max_steps,
            success_radius=self.protocol.success_radius,
        )
        self.navmap = NavMap(
            self.run, self.spec.loop_source, self.spec.matcher, self.spec.depth, self.cache_dir
        )
        self._scene_name = scene_name

    def __call__(self, episode: Episode, observe=None) -> dict:
        """The episode's record (`observe`: see `run_episode`); InfrastructureError when the
        scene, its map run or its map cannot be loaded, or the cache fails mid-episode."""
        try:
            self.open_scene(episode.scene)
        except Exception as exc:
            self._scene_name = None
            raise InfrastructureError(episode.id, first_line(exc)) from exc
        if self.run.key != episode.map_run:
            raise ValueError(
                f"{episode.id}: protocol map run {episode.map_run} is not the run "
                f"recorded now ({self.run.key}); regenerate the protocol"
            )
        privileged = None
        if self.spec.privileged or self.spec.localization == "oracle" or self._gt_matcher:
            env = self.env
            privileged = Privileged(
                pose=lambda: env.pose,
                oracle=self.scene.oracle,
                camera_pose=lambda: env.camera_pose,
                rendered_depth=lambda: env.rendered_depth,
            )
        sensor = self.protocol.sensor
        extras = {"navmap": self.navmap, "localization": self.spec.localization}
        context = AgentContext(self.run, sensor, sensor.intrinsics, privileged, extras)
        agent = make_agent(self.spec)
        return run_episode(self.env, agent, episode, context, self.spec, self.protocol, observe)

    def close(self) -> None:
        if self._scene_name is not None:
            self.env.close()
            self._scene_name = None


_WORKER: EpisodeRunner | None = None  # one per pool process, set by its initializer


def _init_worker(spec: AgentSpec, protocol: Protocol, cache_dir) -> None:
    global _WORKER
    init_worker_process()
    _WORKER = EpisodeRunner(spec, protocol, cache_dir)


def _run_in_worker(episode: Episode) -> dict:
    return _WORKER(episode)


def done_episodes(path: Path, key: str, retry_errors: bool = True) -> set[str]:
    """Episode ids already recorded in `path` for configuration `key`; with `retry_errors`,
    not those whose last record ended with an error (they are run again)."""
    if not path.exists():
        return set()
    return {r["episode"] for r in load_records(path, key) if not (retry_errors and r.get("error"))}


# further rounds for the episodes that failed for such a reason; while a round records
# something or loses its pool (a killed worker takes the episodes pending in its pool down
# with it, so which one killed it is unknown), more rounds follow, up to MAX_ROUNDS in all
INFRASTRUCTURE_RETRIES = 1
MAX_ROUNDS = 8


def run_sweep(
    protocol: Protocol,
    spec: AgentSpec,
    out: str | Path,
    workers: int = 1,
    cache_dir=None,
    scenes: Iterable[str] | None = None,
    progress: bool = True,
    retry_errors: bool = True,
) -> list[dict]:
    """Run (or resume) `spec` on the protocol's episodes, appending records to `out`; the
    records written. Episodes that fail for infrastructure reasons are tried again
    (INFRASTRUCTURE_RETRIES times, in a fresh pool when a worker died) and, if they still
    fail, raised as SweepIncomplete after every other episode is recorded."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    key = config_key(spec, protocol)
    skip = done_episodes(out, key, retry_errors)
    wanted = set(scenes) if scenes is not None else None
    todo: dict[str, list[Episode]] = {}
    for e in protocol.episodes:
        if e.id not in skip and (wanted is None or e.scene in wanted):
            todo.setdefault(e.scene, []).append(e)
    # scene by scene, so that each worker mostly keeps its environment
    episodes = [e for eps in todo.values() for e in eps]
    records: list[dict] = []
    total = len(episodes)
    bar = tqdm(
        total=total, desc=f"{spec.name} [{spec.loop_source}]", disable=not progress, unit="ep"
    )
    if out.exists() and out.stat().st_size and not out.read_bytes().endswith(b"\n"):
        with out.open("a") as fh:  # a line cut by a kill: start the next record on its own
            fh.write("\n")
    with out.open("a") as fh:

        def record(batch: list[dict]) -> None:
            for rec in batch:
                fh.write(json.dumps(rec) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
                records.append(rec)
            sr = 100.0 * sum(r["success"] for r in records) / max(1, len(records))
            bar.update(len(batch))
            bar.set_postfix_str(f"SR {sr:.0f}%")

        failures: dict[str, str] = {}
        pending = episodes
        for round_ in range(MAX_ROUNDS):
            retry, recorded, broke = [], 0, False
            for episode, result in _results(pending, spec, protocol, workers, cache_dir):
                if isinstance(result, BaseException):
                    failures[episode.id] = first_line(result.__cause__ or result)
                    retry.append(episode)
                    broke |= isinstance(result, BrokenProcessPool)
                else:
                    failures.pop(episode.id, None)
                    record([result])
                    recorded += 1
            pending = retry
            if not pending or (round_ >= INFRASTRUCTURE_RETRIES and not recorded and not broke):
                break
    bar.close()
    if failures:
        raise SweepIncomplete(failures)
    return records


def _results(episodes: list[Episode], spec: AgentSpec, protocol: Protocol, workers: int, cache_dir):
    """(episode, record or the InfrastructureError / BrokenProcessPool it ended with), as
    episodes finish: in this process, or in a pool of spawned workers."""
    if workers <= 1:
        runner = EpisodeRunner(spec, protocol, cache_dir)
        try:
            for episode in episodes:
                try:
                    yield episode, runner(episode)
                except InfrastructureError as exc:
                    yield episode, exc
        finally:
            runner.close()
        return
    with ProcessPoolExecutor(
        max_workers=workers,
        mp_context=worker_context(),
        initializer=_init_worker,
        initargs=(spec, protocol, cache_dir),
    ) as pool:
        futures = {pool.submit(_run_in_worker, e): e for e in episodes}
        for fut in as_completed(futures):
            try:
                yield futures[fut], fut.result()
            except (InfrastructureError, BrokenProcessPool) as exc:
                yield futures[fut], exc


def load_records(path: str | Path, key: str | None = None) -> list[dict]:
    """Records of a results file (optionally of one configuration), last one per episode."""
    by_id: dict[tuple[str, str], dict] = {}
    for line in Path(path).read_text().splitlines():
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue
        if key is None or rec["config_key"] == key:
            by_id[(rec["config_key"], rec["episode"])] = rec
    return list(by_id.values())

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest
import trimesh
from gymnasium.utils.env_checker import check_env
from reference_geodesic import box, room

import pixelloop_bench  # noqa: F401  (registers the environment)
from pixelloop_bench.scenes.scene import load_scene
from pixelloop_bench.scenes.spec import load_spec
from pixelloop_bench.sim.env import PixelLoopNavEnv


@pytest.fixture(scope="module")
def env(tiny_scene):
    e = PixelLoopNavEnv(tiny_scene)
    yield e
    e.close()


@pytest.fixture(scope="module")
def two_islands(tmp_path_factory, cache_dir):
    """A mesh scene of two closed rooms side by side: a goal in one is unreachable from the
    other."""
    folder = tmp_path_factory.mktemp("islands")
    mesh = trimesh.util.concatenate([room(3.0, 3.0), room(3.0, 3.0).apply_translation((4, 0, 0))])
    mesh.export(folder / "rooms.obj")
    (folder / "rooms.yaml").write_text(
        "name: two_rooms\nsplit: user\nkind: mesh\nmesh:\n  path: rooms.obj\n"
    )
    return load_scene(load_spec(folder / "rooms.yaml"), cache_dir)


def test_passes_gymnasium_env_checker(env):
    check_env(env, skip_render_check=True)


def test_make_by_id_resolves_scene_names(cache_dir):
    e = gymnasium.make("PixelLoopNav-v0", scene="tiny_corridor", cache_dir=cache_dir)
    obs, info = e.reset(seed=0)
    assert obs["rgb"].shape == (120, 160, 3) and obs["rgb"].dtype == np.uint8
    assert obs["depth"].shape == (120, 160) and obs["depth"].dtype == np.float32
    assert obs["instance"].dtype == np.int32
    e.close()


def test_320x240_and_intrinsics(tiny_scene):
    e = PixelLoopNavEnv(tiny_scene, width=320, height=240)
    obs, _ = e.reset(seed=1)
    assert obs["rgb"].shape == (240, 320, 3)
    k = e.intrinsics
    assert (k.fx, k.fy, k.cx, k.cy) == pytest.approx((160.0, 160.0, 160.0, 120.0))
    e.close()


def test_observations_show_the_room(env):
    obs, _ = env.reset(seed=3)
    assert (obs["depth"] > 0).mean() > 0.99  # closed rooms: everything is hit
    assert obs["depth"][obs["depth"] > 0].max() < 10.0
    assert len(np.unique(obs["instance"])) >= 2
    assert obs["rgb"].std() > 10


def test_same_seed_and_actions_give_identical_observations(env):
    actions = [np.array([0.05, 0.1]), np.array([0.02, -0.05]), np.array([0.05, 0.0])] * 5
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=11)
        frames = [obs]
        for a in actions:
            frames.append(env.step(a)[0])
        runs.append(frames)
    for fa, fb in zip(*runs, strict=True):
        for key in ("rgb", "depth", "instance"):
            assert np.array_equal(fa[key], fb[key])


def test_step_follows_the_unicycle_and_reports_plain_types(env, tiny_scene):
    start = tiny_scene.oracle.sample_navigable(np.random.default_rng(5))
    env.reset(options={"start": (start[0], start[1], 0.0), "goal": start})
    _, reward, terminated, truncated, info = env.step([0.0, 0.1])
    assert info["pose"][2] == pytest.approx(0.1)
    assert type(terminated) is bool and type(truncated) is bool and type(info["collided"]) is bool
    assert reward == 0.0


def test_reaching_the_goal_terminates(env, tiny_scene):
    oracle = tiny_scene.oracle
    rng = np.random.default_rng(0)
    while True:  # a start with 1 m of free straight line ahead along +x
        p = oracle.sample_navigable(rng)
        goal = p[:2] + (1.0, 0.0)
        if tiny_scene.navgrid.segments_navigable(p[None, :2], goal[None])[0]:
            break
    _, info = env.reset(options={"start": (p[0], p[1], 0.0), "goal": goal})
    assert info["geodesic_distance"] == pytest.approx(1.0, abs=0.01)
    steps = 0
    terminated = False
    while not terminated:
        _, _, terminated, truncated, info = env.step([0.05, 0.0])
        steps += 1
        assert not truncated
    assert steps == 10  # 0.5 m of travel leaves exactly the success radius
    assert info["geodesic_distance"] <= 0.5


def test_truncation_at_max_steps(tiny_scene):
    e = PixelLoopNavEnv(tiny_scene, max_steps=3)
    e.reset(seed=2)
    flags = [e.step([0.0, 0.1])[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]
    e.close()


def test_walls_block_and_slide(env, tiny_scene):
    grid = tiny_scene.navgrid
    clear = grid.clearance()
    rows, cols = np.nonzero(grid.navigable & (clear <= grid.cell_size * 1.01))
    # a boundary cell whose outward neighbour (+x) is blocked: face the wall at 45 degrees
    for r, c in zip(rows, cols, strict=True):
        if not grid.navigable[r, c + 1] and grid.navigable[r + 1 : r + 12, c].all():
            break
    x, y = grid.cell_to_world(r, c)
    env.reset(options={"start": (x, y, math.pi / 4), "goal": (x, y)})
    moved = []
    for _ in range(10):
        _, _, _, _, info = env.step([0.05, 0.0])
        moved.append(info)
    assert all(i["collided"] for i in moved[2:])
    assert all(tiny_scene.oracle.is_navigable(i["pose"][:2]) for i in moved)
    slid = moved[-1]["pose"][1] - y
    assert slid > 0.2, "the blocked move keeps its component along the wall"
    assert moved[-1]["pose"][0] - x < 0.05


def test_bad_inputs_are_named(env, tiny_scene, two_islands):
    with pytest.raises(ValueError, match="action must be 2 finite numbers"):
        env.reset(seed=0)
        env.step([np.nan, 0.0])
    with pytest.raises(ValueError, match=r"start \(-50.000, -50.000\) is not navigable"):
        env.reset(options={"start": (-50.0, -50.0, 0.0)})
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"begin": (0, 0, 0)})
    with pytest.raises(ValueError, match="goal .* more than 0.5 m from any navigable"):
        env.reset(options={"goal": (-50.0, -50.0)})
    e = PixelLoopNavEnv(two_islands)
    with pytest.raises(ValueError, match="on island .* unreachable"):
        e.reset(options={"start": (1.5, 1.5, 0.0), "goal": (5.5, 1.5)})
    e.close()


def test_mesh_without_floor_is_rejected(tmp_path, cache_dir):
    walls = trimesh.util.concatenate([box(0, 3, 0, 0.1, 0.5, 2.5), box(0, 0.1, 0, 3, 0.5, 2.5)])
    walls.export(tmp_path / "walls.obj")
    (tmp_path / "walls.yaml").write_text(
        "name: walls\nsplit: user\nkind: mesh\nmesh:\n  path: walls.obj\n  ground_height: 0.0\n"
    )
    with pytest.raises(ValueError, match="walls.*no navigable floor"):
        load_scene(load_spec(tmp_path / "walls.yaml"), cache_dir)


def test_odometry_reports_the_step_in_the_robot_frame(env, tiny_scene):
    grid = tiny_scene.navgrid
    far = np.argwhere(grid.clearance() > 0.4)[0]
    x, y = grid.cell_to_world(*far)
    obs, _ = env.reset(options={"start": (x, y, 1.0), "goal": (x, y)})
    assert np.array_equal(obs["odometry"], np.zeros(3, np.float32))
    obs, *_ = env.step([0.05, 0.1])
    fwd, left, turn = obs["odometry"]
    assert turn == pytest.approx(0.1, abs=1e-6)
    assert math.hypot(fwd, left) == pytest.approx(0.05, abs=1e-6)
    assert math.atan2(left, fwd) == pytest.approx(0.05, abs=1e-5)  # moved along the mean heading


def test_out_of_range_actions_are_clipped_and_counted(env, tiny_scene):
    start = tiny_scene.oracle.sample_navigable(np.random.default_rng(5))
    _, info = env.reset(options={"start": (start[0], start[1], 0.0), "goal": start})
    assert info["clipped_steps"] == 0
    *_, info = env.step([0.02, 0.05])  # inside the box
    assert info["clipped_steps"] == 0
    *_, info = env.step([0.0, 0.7])  # turn beyond 0.1 rad: clipped to 0.1
    assert info["clipped_steps"] == 1
    assert info["pose"][2] == pytest.approx(0.15)
    *_, info = env.step([-0.3, 0.0])  # backwards: clipped to standing still
    assert info["clipped_steps"] == 2 and info["pose"][2] == pytest.approx(0.15)
    _, info = env.reset(options={"start": (start[0], start[1], 0.0), "goal": start})
    assert info["clipped_steps"] == 0  # counted per episode


def test_step_after_close_is_a_clear_error(tiny_scene):
    env = PixelLoopNavEnv(tiny_scene)
    start = tiny_scene.oracle.sample_navigable(np.random.default_rng(1))
    env.reset(options={"start": (start[0], start[1], 0.0), "goal": start})
    env.close()
    env.close()  # closing twice is harmless
    with pytest.raises(RuntimeError, match="the environment is closed"):
        env.step([0.0, 0.0])
    with pytest.raises(RuntimeError, match="the environment is closed"):
        env.reset()

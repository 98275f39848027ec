from __future__ import annotations

import math

import numpy as np
import pytest

from pixelloop_bench.sim.kinematics import _free, slide, unicycle_step, wrap_angle


def test_short_move_check_agrees_with_exact_segment_test(bench_scene):
    grid = bench_scene.navgrid
    rng = np.random.default_rng(0)
    rows, cols = np.nonzero(grid.navigable & (grid.clearance() < 0.15))  # near walls
    picks = rng.integers(len(rows), size=400)
    starts = grid.cell_to_world(rows[picks], cols[picks]) + rng.uniform(-0.02, 0.02, (400, 2))
    ang = rng.uniform(-math.pi, math.pi, 400)
    ends = starts + 0.05 * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    exact = grid.segments_navigable(starts, ends)
    fast = np.array([_free(grid, a, b) for a, b in zip(starts, ends, strict=True)])
    assert np.array_equal(fast, exact)
    assert 0 < exact.sum() < len(exact)  # the sample has both kinds


def test_unicycle_moves_along_the_mean_heading(tiny_scene):
    grid = tiny_scene.navgrid
    x, y = tiny_scene.oracle.sample_navigable(np.random.default_rng(2))[:2]
    res = unicycle_step(grid, x, y, 0.0, 0.0, 0.1)
    assert (res.x, res.y, res.yaw, res.collided) == (x, y, pytest.approx(0.1), False)
    far = (grid.clearance() > 0.3).nonzero()
    x, y = grid.cell_to_world(far[0][0], far[1][0])
    res = unicycle_step(grid, x, y, 1.0, 0.05, 0.1)
    assert res.x == pytest.approx(x + 0.05 * math.cos(1.05))
    assert res.y == pytest.approx(y + 0.05 * math.sin(1.05))
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)


def test_slide_never_leaves_the_grid(bench_scene):
    grid = bench_scene.navgrid
    rng = np.random.default_rng(1)
    rows, cols = np.nonzero(grid.navigable & (grid.clearance() < 0.12))
    for k in rng.integers(len(rows), size=200):
        start = grid.cell_to_world(rows[k], cols[k])
        a = rng.uniform(-math.pi, math.pi)
        end, collided = slide(grid, start, start + 0.05 * np.array([math.cos(a), math.sin(a)]))
        assert grid.segments_navigable(start[None], end[None])[0]
        assert np.linalg.norm(end - start) <= 0.05 + 1e-9
        if not collided:
            assert np.linalg.norm(end - start) == pytest.approx(0.05)

"""Tests of the navigation grid (pixelloop_bench.sim.navgrid) on hand-built box scenes."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
import trimesh
from reference_geodesic import box, floor_slab, multi_room, quad, room, table, wall
from scipy import ndimage

from pixelloop_bench.sim.navgrid import NavGrid, NavGridConfig
from pixelloop_bench.sim.navgrid_build import build_navgrid, detect_ground_height

S = 0.05  # default cell size
R = 0.1  # default agent radius


def concat(*meshes) -> trimesh.Trimesh:
    return trimesh.util.concatenate(list(meshes))


def two_rooms(divider) -> trimesh.Trimesh:
    """6 m x 5 m room split at x = 3 by ``divider`` (a mesh)."""
    return concat(room(6.0, 5.0), divider)


# --------------------------------------------------------------------------------------------
# Config
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"cell_size": 0.0}, "cell_size"),
        ({"cell_size": -0.05}, "cell_size"),
        ({"agent_height": float("nan")}, "agent_height"),
        ({"agent_radius": -0.1}, "agent_radius"),
        ({"floor_tolerance": 0}, "floor_tolerance"),
        ({"min_island_area": -1.0}, "min_island_area"),
        ({"ground_height": float("inf")}, "ground_height"),
        ({"agent_height": 0.04}, "agent_height"),
    ],
)
def test_config_rejects_bad_values_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        NavGridConfig(**kwargs)


# --------------------------------------------------------------------------------------------
# Build
# --------------------------------------------------------------------------------------------


def test_box_room_area_after_erosion():
    grid = build_navgrid(room(6.0, 5.0))
    expected = (6.0 - 2 * R) * (5.0 - 2 * R)
    assert grid.ground_z == pytest.approx(0.0, abs=1e-9)
    assert grid.num_islands == 1
    assert grid.area() == pytest.approx(expected, rel=0.03)
    # Erosion: nothing navigable within agent_radius of the walls, the centre is navigable.
    rows, cols = np.nonzero(grid.navigable)
    xy = grid.cell_to_world(rows, cols)
    assert xy[:, 0].min() >= R and xy[:, 0].max() <= 6.0 - R
    assert xy[:, 1].min() >= R and xy[:, 1].max() <= 5.0 - R
    assert grid.contains([3.0, 2.5]) and not grid.contains([0.05, 2.5])


def test_ground_detection_prefers_lowest_large_level():
    # Ceiling slab (its top faces up, same area as the floor) and a table top above the floor.
    mesh = concat(room(4.0, 4.0), box(-0.1, 4.1, -0.1, 4.1, 2.5, 2.6), table(2, 2, 1.0, 1.0))
    assert detect_ground_height(mesh) == pytest.approx(0.0, abs=1e-9)
    raised = mesh.copy()
    raised.apply_translation([0, 0, 0.7])
    assert build_navgrid(raised).ground_z == pytest.approx(0.7, abs=1e-9)


def big_islands(grid: NavGrid, min_area: float = 1.0) -> int:
    """Number of islands of at least ``min_area`` (without erosion the hollow insides of the
    closed wall boxes are thin islands of their own)."""
    areas = np.bincount(grid.islands[grid.navigable]) * grid.cell_size**2
    return int((areas >= min_area).sum())


def test_thin_wall_separates_two_rooms():
    mesh = two_rooms(box(2.99, 3.01, 0.0, 5.0, 0.0, 2.5))  # 2 cm wall, no door
    for config in (NavGridConfig(), NavGridConfig(agent_radius=0.0, min_island_area=0.0)):
        grid = build_navgrid(mesh, config)
        assert big_islands(grid) == 2
        left = grid.islands[grid.world_to_cell([1.5, 2.5])]
        right = grid.islands[grid.world_to_cell([4.5, 2.5])]
        assert {int(left), int(right)} == {0, 1}
    assert grid.num_islands > 2  # wall hollows are kept as islands when min_island_area = 0


def test_thin_diagonal_wall_leaves_no_diagonal_leak():
    # 2 cm wall across the room at an angle; without erosion only the rasterised wall itself can
    # stop a flood fill, and it must stop even an 8-connected one.
    mesh = two_rooms(wall(1.0, -0.05, 5.0, 5.05, thickness=0.02))
    grid = build_navgrid(mesh, NavGridConfig(agent_radius=0.0, min_island_area=0.0))
    assert big_islands(grid) == 2
    labels, _ = ndimage.label(grid.navigable, structure=np.ones((3, 3), dtype=bool))
    sizes = np.bincount(labels[labels > 0]) * grid.cell_size**2
    assert int((sizes >= 1.0).sum()) == 2
    upper_left = grid.islands[grid.world_to_cell([0.5, 4.5])]
    lower_right = grid.islands[grid.world_to_cell([5.5, 0.5])]
    assert {int(upper_left), int(lower_right)} == {0, 1}


def test_door_connects_rooms():
    mesh = two_rooms(concat(box(2.99, 3.01, 0.0, 2.0, 0, 2.5), box(2.99, 3.01, 3.0, 5.0, 0, 2.5)))
    grid = build_navgrid(mesh)
    assert grid.num_islands == 1


def test_islands_are_ordered_by_decreasing_area():
    mesh = two_rooms(box(1.99, 2.01, 0.0, 5.0, 0.0, 2.5))  # left room 2 m wide, right 4 m
    grid = build_navgrid(mesh)
    assert grid.islands[grid.world_to_cell([4.0, 2.5])] == 0
    assert grid.islands[grid.world_to_cell([1.0, 2.5])] == 1
    assert (grid.islands == 0).sum() > (grid.islands == 1).sum()
    assert np.array_equal(grid.navigable, grid.islands >= 0)


def test_table_blocks_its_footprint_but_not_beyond():
    mesh = concat(room(5.0, 5.0), table(2.5, 2.5, 1.2, 0.8))
    grid = build_navgrid(mesh)
    rows, cols = np.nonzero(np.ones(grid.shape, bool))
    xy = grid.cell_to_world(rows, cols)
    dx = np.abs(xy[:, 0] - 2.5) - 0.6
    dy = np.abs(xy[:, 1] - 2.5) - 0.4
    nav = grid.navigable[rows, cols]
    assert not nav[(dx <= 0) & (dy <= 0)].any()  # under the table top
    far = (np.maximum(dx, dy) > R + 2 * S) & (xy[:, 0] > 0.3) & (xy[:, 0] < 4.7)
    far &= (xy[:, 1] > 0.3) & (xy[:, 1] < 4.7)
    assert nav[far].all()


def test_thin_table_legs_block_the_cells_they_cross():
    # Only the legs of the table are in the band when the agent is shorter than the table.
    mesh = concat(room(5.0, 5.0), table(2.5, 2.5, 1.2, 0.8, leg=0.04))
    config = NavGridConfig(agent_height=0.5, agent_radius=0.0, min_island_area=0.0)
    grid = build_navgrid(mesh, config)
    for x, y in [(1.92, 2.12), (3.08, 2.12), (1.92, 2.88), (3.08, 2.88)]:  # leg centres
        for ox in (-0.019, 0.0, 0.019):
            for oy in (-0.019, 0.0, 0.019):
                assert not grid.contains([x + ox, y + oy])
    assert grid.contains([2.5, 2.5])  # under the top: free when the agent is only 0.5 m tall


def test_obstacle_above_agent_height_does_not_block():
    empty = build_navgrid(room(5.0, 5.0))
    shelf = build_navgrid(concat(room(5.0, 5.0), box(1.0, 4.0, 2.0, 2.4, 1.8, 1.85)))
    assert np.array_equal(shelf.navigable, empty.navigable)
    low = build_navgrid(concat(room(5.0, 5.0), box(1.0, 4.0, 2.0, 2.4, 1.4, 1.45)))
    assert not low.contains([2.5, 2.2])


def test_hollow_inside_thick_wall_is_dropped_as_small_island():
    # 30 cm wall with a door: the inside of the wall box has floor (the slab) and an empty column.
    divider = concat(box(2.85, 3.15, 0.0, 2.0, 0, 2.5), box(2.85, 3.15, 3.0, 5.0, 0, 2.5))
    grid = build_navgrid(two_rooms(divider))
    assert grid.num_islands == 1
    assert not grid.contains([3.0, 1.0])
    kept = build_navgrid(two_rooms(divider), NavGridConfig(min_island_area=0.0))
    assert kept.num_islands == 3 and kept.contains([3.0, 1.0])


def test_single_sided_quads_and_multi_room_scene():
    grid = build_navgrid(multi_room())
    assert grid.ground_z == pytest.approx(0.0, abs=1e-9)
    # Most of the 15 m x 15 m floor is navigable, in one main island.
    assert 150.0 < (grid.islands == 0).sum() * S**2 < 225.0
    assert not grid.contains([3.02, 11.02])  # 4 cm pole
    assert grid.contains([7.5, 12.7])  # under the shelf at 1.8 m
    assert not grid.contains([6.5, 9.7])  # low cabinet
    # A floor made only of a single-sided quad.
    walls = room(3.0, 3.0)
    floor_only_quad = concat(
        quad([(-0.1, -0.1, 0), (3.1, -0.1, 0), (3.1, 3.1, 0), (-0.1, 3.1, 0)]),
        *[m for m in walls.split(only_watertight=False) if m.bounds[1][2] > 0.5],
    )
    assert build_navgrid(floor_only_quad).area() == pytest.approx(2.8**2, rel=0.04)


def test_no_navigable_floor_raises():
    walls_only = concat(box(0, 4, 0, 0.1, 0, 2.5), box(0, 0.1, 0, 4, 0, 2.5))
    with pytest.raises(ValueError, match=r"no navigable floor.*z=2\.500"):
        build_navgrid(walls_only)  # the only upward faces are the wall tops
    vertical = quad([(0, 0, 0), (4, 0, 0), (4, 0, 2), (0, 0, 2)])
    with pytest.raises(ValueError, match="no navigable floor"):
        build_navgrid(vertical)
    with pytest.raises(ValueError, match=r"no navigable floor.*z=1\.000"):
        build_navgrid(room(4.0, 4.0), NavGridConfig(ground_height=1.0))
    # A floor entirely under a low slab.
    covered = concat(floor_slab(0, 3, 0, 3), box(0, 3, 0, 3, 0.5, 0.6))
    with pytest.raises(ValueError, match=r"no navigable floor.*z=0\.000"):
        build_navgrid(covered)


# --------------------------------------------------------------------------------------------
# NavGrid API
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def grid() -> NavGrid:
    return build_navgrid(two_rooms(box(1.99, 2.01, 0.0, 5.0, 0.0, 2.5)))


def test_save_load_roundtrip(grid, tmp_path):
    path = tmp_path / "grid.npz"
    grid.save(path)
    assert sorted(os.listdir(tmp_path)) == ["grid.npz"]  # no temporary file left behind
    loaded = NavGrid.load(path)
    assert np.array_equal(loaded.navigable, grid.navigable)
    assert np.array_equal(loaded.islands, grid.islands)
    assert loaded.islands.dtype == np.int32
    assert loaded.origin == grid.origin
    assert loaded.cell_size == grid.cell_size
    assert loaded.ground_z == grid.ground_z
    assert loaded.config == grid.config
    grid.save(path)  # overwrite in place
    assert np.array_equal(NavGrid.load(path).islands, grid.islands)


def test_world_to_cell_and_back(grid):
    rng = np.random.default_rng(0)
    ny, nx = grid.shape
    lo = np.asarray(grid.origin)
    pts = lo + rng.uniform(0, 1, (200, 2)) * [nx * S, ny * S]
    rows, cols = grid.world_to_cell(pts)
    centres = grid.cell_to_world(rows, cols)
    assert centres.shape == (200, 2)
    assert np.all(np.abs(centres - pts) <= S / 2 + 1e-12)
    assert np.array_equal(np.stack(grid.world_to_cell(centres)), np.stack([rows, cols]))
    # Single points, with or without z; (N, 3) arrays.
    r, c = grid.world_to_cell(np.r_[pts[0], 1.2])
    assert (r, c) == (rows[0], cols[0]) and isinstance(r, int)
    assert grid.cell_to_world(r, c).shape == (2,)
    r3, c3 = grid.world_to_cell(np.column_stack([pts, np.zeros(200)]))
    assert np.array_equal(r3, rows) and np.array_equal(c3, cols)
    assert grid.in_bounds(0, 0) and not grid.in_bounds(-1, 0) and not grid.in_bounds(ny, 0)
    assert not grid.contains([-100.0, 0.0])


def test_cell_centres_follow_the_documented_formula(grid):
    x0, y0 = grid.origin
    assert np.allclose(grid.cell_to_world(3, 7), [x0 + 7.5 * S, y0 + 3.5 * S])


def test_non_finite_coordinates_raise(grid):
    with pytest.raises(ValueError, match="xy"):
        grid.world_to_cell([np.nan, 1.0])
    with pytest.raises(ValueError, match="xy"):
        grid.contains([[0.0, 1.0], [np.inf, 0.0]])


def test_clearance_is_cached_distance_to_blocked(grid):
    clearance = grid.clearance()
    assert clearance is grid.clearance()
    assert np.all(clearance[~grid.navigable] == 0)
    # Right room spans x in [2.01, 6]; its centre line x = 4 has clearance ~ 2 - 0.01 - R.
    r, c = grid.world_to_cell([4.0, 2.5])
    assert clearance[r, c] == pytest.approx(2.0 - R, abs=2 * S)
    assert math.isclose(grid.area(), grid.navigable.sum() * S**2)

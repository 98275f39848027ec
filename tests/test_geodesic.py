"""Accuracy and API tests of the geodesic oracle (pixelloop_bench.sim.geodesic)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from reference_geodesic import box, dijkstra_16, l_corridor, multi_room, room

from pixelloop_bench.sim.geodesic import GeodesicOracle
from pixelloop_bench.sim.navgrid import NavGridConfig
from pixelloop_bench.sim.navgrid_build import build_navgrid

S = 0.05
R = NavGridConfig().agent_radius


def oracle_for(mesh, **kwargs) -> GeodesicOracle:
    return GeodesicOracle(build_navgrid(mesh), **kwargs)


def path_length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1).sum())


def assert_path_on_navigable(oracle: GeodesicOracle, path: np.ndarray) -> None:
    """Sample every segment at 1/10 cell and check each sample lies on a navigable cell."""
    for p, q in zip(path[:-1, :2], path[1:, :2], strict=True):
        n = max(int(math.ceil(np.linalg.norm(q - p) / (S / 10))), 1)
        t = np.linspace(0.0, 1.0, n + 1)[:, None]
        assert oracle.grid.contains(p + t * (q - p)).all(), (p, q)


@pytest.fixture(scope="module")
def corridor() -> GeodesicOracle:
    return oracle_for(room(10.0, 1.0))


@pytest.fixture(scope="module")
def open_room() -> GeodesicOracle:
    return oracle_for(room(8.0, 6.0))


@pytest.fixture(scope="module")
def l_shape() -> GeodesicOracle:
    return oracle_for(l_corridor(6.0, 1.0))


@pytest.fixture(scope="module")
def apartment() -> GeodesicOracle:
    return oracle_for(multi_room())


# --------------------------------------------------------------------------------------------
# Accuracy against known answers
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "a, b", [((0.5, 0.5), (9.5, 0.5)), ((0.33, 0.41), (9.61, 0.57)), ((0.2, 0.8), (7.0, 0.2))]
)
def test_straight_corridor_matches_euclidean(corridor, a, b):
    euclid = math.dist(a, b)
    assert corridor.geodesic_distance(a, b) == pytest.approx(euclid, rel=0.01)
    # The fast-marching field itself (no line-of-sight shortcut).
    field = corridor.distance_field(b)
    assert corridor.field_value(field, a) == pytest.approx(euclid, rel=0.01)
    assert abs(corridor.field_value(field, a) - euclid) < 0.25 * S  # well under a cell
    assert corridor.geodesic_distance(a, b, method="field") == pytest.approx(euclid, rel=0.01)


def l_analytic(a, b, corner, r) -> float:
    """Shortest path from a to b around a convex wall corner eroded by radius r: two tangent
    segments to the circle of radius r about the corner plus the arc between the tangent points
    (on the free side, i.e. the long way round the corner from a to b)."""
    a, b, c = (np.asarray(v, float) for v in (a, b, corner))
    da, db = np.linalg.norm(a - c), np.linalg.norm(b - c)
    inside = math.acos(np.dot(a - c, b - c) / (da * db))  # angle on the obstacle side
    arc = 2 * math.pi - inside - math.acos(r / da) - math.acos(r / db)
    return math.sqrt(da**2 - r**2) + math.sqrt(db**2 - r**2) + r * arc


@pytest.mark.parametrize("a, b", [((0.5, 0.5), (5.5, 5.5)), ((0.3, 0.8), (5.8, 3.0))])
def test_l_corridor_matches_analytic(l_shape, a, b):
    expected = l_analytic(a, b, corner=(5.0, 1.0), r=R)
    assert expected > math.dist(a, b) + 0.05  # the corner really is in the way
    assert l_shape.geodesic_distance(a, b) == pytest.approx(expected, rel=0.02)
    assert l_shape.geodesic_distance(a, b, method="field") == pytest.approx(expected, rel=0.02)


def test_disconnected_rooms_are_inf():
    mesh = trimesh.util.concatenate([room(6.0, 5.0), box(2.99, 3.01, 0.0, 5.0, 0.0, 2.5)])
    oracle = oracle_for(mesh)
    a, b = (1.5, 2.5), (4.5, 2.5)
    assert oracle.island(a) != oracle.island(b)
    assert oracle.geodesic_distance(a, b) == math.inf
    assert oracle.geodesic_distance(a, b, method="field") == math.inf
    field = oracle.distance_field(b)
    assert np.isinf(field[oracle.grid.islands != oracle.island(b)]).all()
    assert np.isfinite(field[oracle.grid.islands == oracle.island(b)]).all()
    assert oracle.find_path(a, b).shape == (0, 3)


def test_open_room_random_pairs_match_euclidean(open_room):
    rng = np.random.default_rng(1)
    checked = 0
    for _ in range(12):
        a = open_room.sample_navigable(rng)[:2] + rng.uniform(-S / 2, S / 2, 2) * 0.99
        b = open_room.sample_navigable(rng)[:2]
        euclid = math.dist(a, b)
        if euclid < 1.0:
            continue
        checked += 1
        assert open_room.geodesic_distance(a, b) == pytest.approx(euclid, rel=0.02)
        field_value = open_room.field_value(open_room.distance_field(b), a)
        assert field_value == pytest.approx(euclid, rel=0.02)
        # No goal-initialisation bias: the classic +-1 start is off by about half a cell.
        assert abs(field_value - euclid) < 0.3 * S
    assert checked >= 8


def test_matches_16_connected_dijkstra_in_cluttered_scene(apartment):
    grid = apartment.grid
    rng = np.random.default_rng(7)
    goals = [apartment.sample_navigable(rng, island=0) for _ in range(8)]
    ref = dijkstra_16(grid.navigable, grid.cell_size, [grid.world_to_cell(g) for g in goals])
    ratios = []
    for goal, dist in zip(goals, ref, strict=True):
        for _ in range(4):
            start = apartment.sample_navigable(rng, island=0)
            if math.dist(start[:2], goal[:2]) <= 1.0:
                continue
            expected = dist[grid.world_to_cell(start)]
            assert math.isfinite(expected)
            ratios.append(apartment.geodesic_distance(start, goal) / expected)
            assert ratios[-1] == pytest.approx(1.0, abs=0.03)
            field = apartment.geodesic_distance(start, goal, method="field")
            assert field / expected == pytest.approx(1.0, abs=0.03)
    assert len(ratios) >= 25
    # The 16-connected reference overestimates (its directions are quantised), never much less.
    assert min(ratios) > 0.97 and max(ratios) < 1.005


# --------------------------------------------------------------------------------------------
# Paths
# --------------------------------------------------------------------------------------------


def test_find_path_is_short_and_on_navigable_cells(apartment):
    rng = np.random.default_rng(3)
    bent = 0
    for _ in range(10):
        a = apartment.sample_navigable(rng, island=0)
        b = apartment.sample_navigable(rng, island=0)
        path = apartment.find_path(a, b)
        assert path.ndim == 2 and path.shape[1] == 3 and len(path) >= 2
        assert np.allclose(path[0, :2], a[:2]) and np.allclose(path[-1, :2], b[:2])
        assert np.all(path[:, 2] == apartment.grid.ground_z)
        assert_path_on_navigable(apartment, path)
        length = path_length(path)
        assert length == pytest.approx(apartment.geodesic_distance(a, b), rel=0.02)
        # Never meaningfully longer than the fast-marching estimate.
        field = apartment.geodesic_distance(a, b, method="field")
        assert length <= field * 1.005 and length >= field * 0.96
        bent += len(path) > 2
    assert bent >= 3  # the scene really forces detours


def test_find_path_around_l_corner_is_any_angle(l_shape):
    a, b = (0.5, 0.5), (5.5, 5.5)
    path = l_shape.find_path(a, b)
    assert_path_on_navigable(l_shape, path)
    assert len(path) <= 5  # not a staircase of cell steps
    assert path_length(path) == pytest.approx(l_analytic(a, b, (5.0, 1.0), R), rel=0.01)


def test_find_path_in_open_room_is_a_straight_segment(open_room):
    a, b = np.array([0.7, 0.9]), np.array([7.1, 5.2])
    path = open_room.find_path(a, b)
    assert path.shape == (2, 3)
    assert np.allclose(path[:, :2], [a, b])


# --------------------------------------------------------------------------------------------
# Caching, sampling, snapping, errors
# --------------------------------------------------------------------------------------------


def test_distance_field_is_cached_per_goal(open_room):
    oracle = GeodesicOracle(open_room.grid, cache_size=2)
    f1 = oracle.distance_field((2.0, 2.0))
    assert oracle.distance_field((2.0, 2.0, 0.0)) is f1
    assert oracle.distance_field((2.0002, 1.9996)) is f1  # same goal to 1 mm
    assert not f1.flags.writeable
    f2 = oracle.distance_field((5.0, 3.0))
    assert f2 is not f1
    oracle.distance_field((6.0, 3.0))  # evicts the least recently used field, (2, 2)
    assert oracle.distance_field((5.0, 3.0)) is f2
    assert oracle.distance_field((2.0, 2.0)) is not f1
    assert f1.shape == open_room.grid.shape and f1.dtype == np.float64
    assert np.isinf(f1[~open_room.grid.navigable]).all()


def test_sample_navigable_is_deterministic_and_navigable(apartment):
    first = [apartment.sample_navigable(np.random.default_rng(5)) for _ in range(3)]
    assert all(np.array_equal(first[0], f) for f in first)
    rng = np.random.default_rng(11)
    pts = np.array([apartment.sample_navigable(rng) for _ in range(200)])
    assert pts.shape == (200, 3)
    assert apartment.grid.contains(pts).all()
    assert np.all(pts[:, 2] == apartment.grid.ground_z)
    assert len({tuple(p) for p in pts}) > 150
    island1 = [apartment.sample_navigable(rng, island=1) for _ in range(20)]
    assert all(apartment.island(p) == 1 for p in island1)
    with pytest.raises(ValueError, match="island"):
        apartment.sample_navigable(rng, island=apartment.grid.num_islands)


def test_point_queries_and_snapping(open_room):
    assert open_room.is_navigable((4.0, 3.0)) and open_room.island((4.0, 3.0, 1.0)) == 0
    assert not open_room.is_navigable((0.02, 3.0)) and open_room.island((0.02, 3.0)) == -1
    assert open_room.island((-50.0, 3.0)) == -1
    p = open_room.snap_point((4.0, 3.0), max_dist=0.0)
    assert np.allclose(p, [4.0, 3.0, open_room.grid.ground_z])
    snapped = open_room.snap_point((0.05, 3.0), max_dist=0.2)
    assert open_room.is_navigable(snapped) and math.dist(snapped[:2], (0.05, 3.0)) <= 0.2
    assert open_room.snap_point((0.05, 3.0), max_dist=0.02) is None
    assert open_room.snap_point((-5.0, 3.0), max_dist=1.0) is None
    # Off-grid end points: snapped within a cell and a half, else inf.
    grid = open_room.grid
    row = grid.world_to_cell((4.0, 3.0))[0]
    x_first = grid.cell_to_world(row, np.flatnonzero(grid.navigable[row])[0])[0]
    near, far = (x_first - 0.9 * S, 3.0), (x_first - 1.6 * S, 3.0)
    assert not open_room.is_navigable(near) and not open_room.is_navigable(far)
    assert open_room.geodesic_distance(near, (4.0, 3.0)) == pytest.approx(4.0 - x_first)
    assert open_room.geodesic_distance(far, (4.0, 3.0)) == math.inf
    assert open_room.geodesic_distance((4.0, 3.0), far) == math.inf
    assert open_room.find_path(far, (4.0, 3.0)).shape == (0, 3)
    assert np.allclose(open_room.find_path(near, (4.0, 3.0))[0, :2], (x_first, 3.0))


def test_non_finite_coordinates_raise_naming_the_argument(open_room):
    with pytest.raises(ValueError, match="'a'|a must"):
        open_room.geodesic_distance((np.nan, 1.0), (2.0, 2.0))
    with pytest.raises(ValueError, match="b must"):
        open_room.find_path((1.0, 1.0), (2.0, np.inf))
    with pytest.raises(ValueError, match="goal must"):
        open_room.distance_field((np.inf, 1.0))
    with pytest.raises(ValueError, match="p must"):
        open_room.snap_point((np.nan, 1.0), max_dist=1.0)
    with pytest.raises(ValueError, match="max_dist"):
        open_room.snap_point((1.0, 1.0), max_dist=np.nan)
    with pytest.raises(ValueError, match="method"):
        open_room.geodesic_distance((1.0, 1.0), (2.0, 2.0), method="astar")

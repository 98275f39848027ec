from __future__ import annotations

import math

import numpy as np
import pytest

from pixelloop_bench.agents.driving import CostmapDriver
from pixelloop_bench.agents.look_around import LookAround, cost_rise
from pixelloop_bench.sim.camera import Intrinsics

INTR = Intrinsics.from_hfov(160, 120, 90.0)


def matched_points(rng: np.random.Generator, n: int = 60):
    """A depth image with matched pixels at random depths, and their horizontal ranges."""
    depth = rng.uniform(1.0, 6.0, (120, 160)).astype(np.float32)
    px = np.stack([rng.integers(0, 160, n), rng.integers(0, 120, n)], axis=1)
    z = depth[px[:, 1], px[:, 0]].astype(np.float64)
    ranges = np.hypot((px[:, 0] - INTR.cx) / INTR.fx * z, z)
    return depth, px, ranges


def test_cost_rise_is_the_slope_of_cost_against_range():
    depth, px, ranges = matched_points(np.random.default_rng(0))
    assert cost_rise(depth, INTR, px, 3.0 + ranges) == pytest.approx(1.0)  # facing away
    assert cost_rise(depth, INTR, px, 12.0 - ranges) == pytest.approx(-1.0)  # facing the goal
    costs = 3.0 + ranges
    costs[:55] = np.inf  # too few finite costs to tell
    assert cost_rise(depth, INTR, px, costs) is None
    flat = np.full((120, 160), 2.0, np.float32)
    column = np.stack([np.full(60, 80), np.arange(60)], axis=1)  # all 2 m away
    assert cost_rise(flat, INTR, column, np.arange(60.0)) is None


def turn_until_done(look: LookAround, scores: dict[int, float]) -> tuple[int, float]:
    """Drive the look-around with exact odometry; `scores`: heading (degrees, rounded to the
    step) -> the view's score there. Returns the steps taken and the final heading."""
    yaw, steps = 0.0, 0
    while (action := look.action()) is not None:
        look.move(np.array([0.0, 0.0, float(action[1])]))
        yaw += float(action[1])
        steps += 1
        deg = round(math.degrees(yaw) % 360)
        look.observe(scores.get(deg, math.inf))
        assert steps < 200
    return steps, yaw


def test_look_around_turns_a_circle_and_comes_back_to_the_best_heading():
    look = LookAround(rise=0.3, turn=0.1)
    look.reset()
    look.observe(5.0)  # the first view, before deciding: not part of the scan
    look.decide(0.8)  # costs rise with range: facing away from the goal
    assert look.active and look.looked == 1
    headings = [round(math.degrees(0.1 * k) % 360) for k in range(1, 64)]
    best = headings[30]  # about 172 degrees
    scores = {h: 9.0 for h in headings} | {best: 2.0}
    steps, yaw = turn_until_done(look, scores)
    assert not look.active
    final = math.degrees(yaw) % 360
    assert abs(final - best) <= math.degrees(look.tolerance) + 1
    assert 63 <= steps <= 63 + 32  # a full circle, then back the shorter way


def test_look_around_only_when_facing_away_unless_asked_always():
    look = LookAround(rise=0.3)
    look.reset()
    look.decide(-0.9)  # costs fall with range: facing the goal
    assert not look.active and look.action() is None and look.looked == 0
    look.decide(0.9)  # decided once per episode
    assert not look.active
    always = LookAround(rise=None)
    always.reset()
    always.decide(-0.9)
    assert always.active
    unknown = LookAround(rise=0.3)
    unknown.reset()
    unknown.decide(None)
    assert unknown.active


def test_look_around_without_any_localized_view_ends_after_the_circle():
    look = LookAround(turn=0.1)
    look.reset()
    look.decide(1.0)
    steps, _ = turn_until_done(look, {})
    assert steps == 63 and not look.active


def test_turning_in_place_is_not_being_stuck():
    driver = CostmapDriver()
    driver.reset(0.9)
    depth = np.full((120, 160), 3.0, np.float32)
    costmap = np.full((120, 160), np.inf, np.float32)
    for _ in range(40):
        action, debug = driver.turn(costmap, depth, INTR, np.array([0.0, 0.0, 0.1]), 0.1)
        assert debug["mode"] == "look" and action.tolist() == pytest.approx([0.0, 0.1])
    assert not driver.recovery.stuck()
    assert driver.recovery.triggered == 0

from __future__ import annotations

import math

import numpy as np
import pytest

from pixelloop_bench.eval import metrics
from pixelloop_bench.eval.intervals import paired_difference, success_interval


def test_spl_hand_computed():
    assert metrics.spl(True, 4.0, 5.0) == pytest.approx(0.8)
    assert metrics.spl(True, 4.0, 3.6) == 1.0  # stopped within the radius: p < d0
    assert metrics.spl(False, 4.0, 5.0) == 0.0


def test_soft_spl_and_sspl_hand_computed():
    # failed at 1 m of a 4 m episode after driving 6 m: progress 0.75, weight 4/6
    assert metrics.soft_spl(4.0, 6.0, 1.0) == pytest.approx(0.75 * 4 / 6)
    assert metrics.sspl(False, 4.0, 6.0, 1.0) == pytest.approx(0.5)
    assert metrics.sspl(True, 4.0, 6.0, 0.3) == 1.0  # the paper's SSPL: full credit
    assert metrics.soft_spl(4.0, 6.0, 0.3) == pytest.approx((1 - 0.3 / 4) * 4 / 6)
    assert metrics.soft_spl(4.0, 2.0, 9.0) == 0.0  # ended farther than it began
    assert metrics.progress(4.0, math.inf) == 0.0


def test_bad_inputs():
    with pytest.raises(ValueError, match="d0"):
        metrics.spl(True, 0.0, 1.0)
    with pytest.raises(ValueError, match="d0"):
        metrics.spl(True, math.inf, 1.0)
    with pytest.raises(ValueError, match="path length"):
        metrics.soft_spl(1.0, -1.0, 0.5)


def test_aggregate_over_hand_computed_trajectories():
    def rec(success, d0, p, dt):
        return {
            "success": success,
            "spl": metrics.spl(success, d0, p),
            "sspl": metrics.sspl(success, d0, p, dt),
            "soft_spl": metrics.soft_spl(d0, p, dt),
        }

    rows = [
        rec(True, 4.0, 5.0, 0.4),
        rec(True, 2.0, 2.0, 0.5),
        rec(False, 4.0, 6.0, 1.0),
        rec(False, 3.0, 1.0, 3.5),
    ]
    agg = metrics.aggregate(rows)
    assert agg["SR"] == 50.0
    assert agg["SPL-A"] == pytest.approx(100 * (0.8 + 1.0) / 4)
    assert agg["SPL-S"] == pytest.approx(100 * (0.8 + 1.0) / 2)
    assert agg["SSPL"] == pytest.approx(100 * (1 + 1 + 0.5 + 0) / 4)
    none = metrics.aggregate([rec(False, 4.0, 6.0, 1.0)])
    assert math.isnan(none["SPL-S"]) and none["SR"] == 0.0


def test_episode_seconds_sum_per_configuration():
    from pixelloop_bench.eval.pipeline import episode_seconds

    recs = [
        {"agent": "PixelLoop", "loop_source": "none", "wall_s": 10.0},
        {"agent": "PixelLoop", "loop_source": "detected", "wall_s": 2.5},
        {"agent": "PixelLoop", "loop_source": "none", "wall_s": 4.5},
    ]
    assert episode_seconds(recs) == {"PixelLoop [detected]": 2.5, "PixelLoop [none]": 14.5}


def test_success_interval_is_wilsons():
    # 45 of 73 by hand: p = 0.6164, z = 1.96; centre (p + z^2/2n) / (1 + z^2/n) = 0.6106,
    # half width z sqrt(p(1-p)/n + z^2/4n^2) / (1 + z^2/n) = 0.1089
    low, high = success_interval(45, 73)
    assert low == pytest.approx(0.5017, abs=1e-4) and high == pytest.approx(0.7195, abs=1e-4)
    assert success_interval(0, 10)[0] == 0.0 and success_interval(10, 10)[1] == 1.0
    # four times the episodes, about half the width
    w73, w292 = (h - lo for lo, h in (success_interval(45, 73), success_interval(180, 292)))
    assert 0.45 < w292 / w73 < 0.55
    with pytest.raises(ValueError, match="successes"):
        success_interval(11, 10)


def test_paired_difference_mean_and_interval():
    assert paired_difference(np.ones(5), np.zeros(5)) == (1.0, 1.0, 1.0)  # no spread
    rng = np.random.default_rng(3)
    a = rng.random(400)
    mean, low, high = paired_difference(a + 0.1, a)
    assert mean == pytest.approx(0.1) and low == pytest.approx(0.1) == high
    # 20 wins, 5 losses, 48 ties of 73: +15 / 73; the bootstrap standard error of a mean of
    # such draws is sqrt(var / n) = 0.0597, so the 95 % interval is about +-0.117 wide
    diff = np.r_[np.ones(20), -np.ones(5), np.zeros(48)]
    mean, low, high = paired_difference(diff, np.zeros(73), seed=1)
    assert mean == pytest.approx(15 / 73)
    assert low == pytest.approx(mean - 0.117, abs=0.02) and high == pytest.approx(
        mean + 0.117, abs=0.02
    )
    assert paired_difference(diff, np.zeros(73), seed=1) == (mean, low, high)  # seeded
    with pytest.raises(ValueError, match="equal-length"):
        paired_difference(np.ones(3), np.ones(4))

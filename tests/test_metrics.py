from __future__ import annotations

import math

import pytest

from pixelloop_bench.eval import metrics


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

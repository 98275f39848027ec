from __future__ import annotations

import numpy as np
import pytest

from pixelloop_bench.agents.pixelloop import PixelLoopAgent
from pixelloop_bench.agents.progress_watch import ProgressWatch

STEP = np.array([0.05, 0.0, 0.0])  # one step forward at the full 0.05 m


def drive(watch: ProgressWatch, scores: list[float], every: int = 2) -> list[int]:
    """Perceptions (indices) at which the watch reports, driving `every` steps between them."""
    reports = []
    for i, score in enumerate(scores):
        for _ in range(every):
            watch.move(STEP)
        if watch.observe(score):
            reports.append(i)
    return reports


def test_a_score_that_falls_as_the_robot_drives_is_never_the_wrong_way():
    watch = ProgressWatch()
    scores = list(10.0 - 0.1 * np.arange(100))  # 0.1 m per perception = per 0.1 m driven
    assert drive(watch, scores) == []


def test_a_score_that_rises_with_the_metres_driven_is_reported_then_forgotten():
    watch = ProgressWatch(distance=2.0, rise=1.0, samples=3, limit=2)
    scores = list(5.0 + 0.1 * np.arange(60))  # rises a metre per metre driven
    reports = drive(watch, scores)
    # perception i stands at 0.1 (i + 1) m; the medians of three at either end of 2 m of
    # driving first differ by 2 m at i = 22 (perceptions 0-2 against 20-22), but by >= 1 m
    # as soon as the stretch is covered: i = 22 is the first with three samples 2 m back
    assert reports[0] == 22
    # forgotten after a report: the next needs another 2 m and three samples, and the limit
    assert reports == [22, 45]
    assert watch.reports == 2


def test_a_rise_smaller_than_the_threshold_or_without_driving_is_not_reported():
    slow = ProgressWatch(distance=2.0, rise=1.0)
    assert drive(slow, list(5.0 + 0.04 * np.arange(200))) == []  # 0.8 m per 2 m driven
    still = ProgressWatch(distance=2.0, rise=1.0)
    assert drive(still, list(5.0 + 0.5 * np.arange(50)), every=0) == []  # turning in place


def test_unknown_scores_are_skipped_and_clear_forgets_the_stretch():
    watch = ProgressWatch(distance=1.0, rise=0.5, samples=1)
    assert drive(watch, [5.0, float("inf"), float("inf")], every=10) == []
    watch.clear()
    # 0.5 m per perception: the first score 1 m back is the one two perceptions before
    assert drive(watch, [5.0, 5.2, 5.6], every=10) == [2]


def test_the_watch_checks_its_settings_and_needs_the_drive_back():
    with pytest.raises(ValueError, match="distance and rise must be > 0"):
        ProgressWatch(distance=0.0)
    with pytest.raises(ValueError, match="samples >= 1"):
        ProgressWatch(samples=0)
    with pytest.raises(ValueError, match="it needs reverse"):
        PixelLoopAgent(watch=True)
    assert PixelLoopAgent(watch={"rise": 2.0}, reverse=True).watch.rise == 2.0

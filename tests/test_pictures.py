"""Pictures: the costmap strip of an episode (rows, columns, colours where costs are)."""

from __future__ import annotations

import numpy as np
import pytest

from pixelloop_bench.viz.costmap_strip import StripRecorder, costmap_strip


class _Run:
    def rgb(self, i: int) -> np.ndarray:
        return np.full((12, 16, 3), 10 * i, np.uint8)


class _Agent:
    def __init__(self) -> None:
        self.debug: dict = {}
        self.plan = self

    def costmap(self, frame: int) -> np.ndarray:
        return np.full((12, 16), float(frame), np.float32)


def test_strip_recorder_keeps_perceptions_and_the_reference_costmap():
    agent, rec = _Agent(), StripRecorder()
    obs = {"rgb": np.zeros((12, 16, 3), np.uint8)}
    for step in range(6):
        perceived = step % 2 == 0
        cost = np.full((12, 16), step, np.float32)
        agent.debug = {"perceived": perceived, "costmap": cost, "reference": 3 if step else None}
        rec(step, obs, agent)
    assert [r["step"] for r in rec.rows] == [0, 2, 4]
    assert rec.rows[0]["reference_costmap"] is None  # lost at step 0
    assert rec.rows[1]["reference_costmap"][0, 0] == 3.0
    assert rec.rows[2]["costmap"][0, 0] == 4.0  # a copy of what the agent saw then


def test_costmap_strip_layout_and_sampling():
    rows = []
    for step in range(20):
        cost = np.full((12, 16), np.inf, np.float32)
        cost[:, :8] = step  # left half known, right half unknown (grey)
        rows.append(
            {
                "step": step,
                "rgb": np.full((12, 16, 3), 128, np.uint8),
                "costmap": cost,
                "reference": 2,
                "reference_costmap": np.full((12, 16), 5.0, np.float32),
            }
        )
    img = costmap_strip(rows, _Run(), "title", count=4)
    assert img.shape == (34 + 4 * 14, 4 * 18, 3)
    live = img[34 : 34 + 12, 18 : 18 + 16]  # first row, live costmap
    left, right = live[:, :8].astype(int), live[:, 8:].astype(int)
    assert np.ptp(right, axis=2).max() <= 2  # unknown costs are grey
    assert np.ptp(left, axis=2).max() > 40  # known costs are coloured
    with pytest.raises(ValueError, match="no perception"):
        costmap_strip([], _Run())

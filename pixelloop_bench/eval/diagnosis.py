"""Why an episode failed: one row per perception of a costmap agent with the live robot's true
pose next to what the agent believed (its reference map frame and the matches behind it).

The true pose is read by the observer after the agent acted; the agent never sees it. This is
a diagnosis tool, never part of an agent or a result table.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from pixelloop_bench.sim.kinematics import wrap_angle

OFF_ROUTE_M = 0.75  # farther than this from every map pose (or turned > OFF_ROUTE_RAD): off route
OFF_ROUTE_RAD = 0.6
WEAK_MATCHES = 12  # references verified by fewer matches are "weak"
WRONG_M = 1.5  # a reference frame whose pose is farther than this from the robot is "wrong"
FACING_RAD = math.pi / 2  # a reference turned further than this from the robot "faces" it


def angle_difference(a: np.ndarray, b: float) -> np.ndarray:
    """|a - b| wrapped to [0, pi]."""
    return np.abs(wrap_angle(np.asarray(a) - b))


@dataclass
class PerceptionLog:
    """An `observe` hook for `run_episode`: per perception, the true pose, the nearest map pose
    (position + 0.5 m per radian of heading), the agent's reference with its distance to the
    true position, how far ahead of the robot it is (along the robot's heading) and how far
    its heading is turned from the robot's, the number of matches, the controller mode and
    the localizer's window."""

    pose: Callable[[], tuple[float, float, float]]  # the live robot's true (x, y, yaw)
    map_states: np.ndarray  # (N, 3) x, y, yaw of the map frames
    rows: list[dict] = field(default_factory=list)

    def __call__(self, step: int, observation: dict, agent) -> None:
        debug = getattr(agent, "debug", {})
        if not debug.get("perceived"):
            return
        x, y, yaw = self.pose()
        st = self.map_states
        dist = np.hypot(st[:, 0] - x, st[:, 1] - y)
        turn = angle_difference(st[:, 2], yaw)
        near = int(np.argmin(dist + 0.5 * turn))
        ahead = (st[:, 0] - x) * np.cos(yaw) + (st[:, 1] - y) * np.sin(yaw)
        ref = debug.get("reference")
        localizer = getattr(agent, "localizer", None)
        self.rows.append(
            {
                "step": step,
                "x": x,
                "y": y,
                "yaw": yaw,
                "nearest_frame": near,
                "nearest_m": float(dist[near]),
                "nearest_rad": float(turn[near]),
                "reference": ref,
                "reference_m": None if ref is None else float(dist[ref]),
                "reference_ahead_m": None if ref is None else float(ahead[ref]),
                "reference_rad": None if ref is None else float(turn[ref]),
                "matches": debug.get("matches") if ref is not None else 0,
                "mode": debug.get("mode"),
                "window": getattr(localizer, "window", None),
            }
        )

    def table(self) -> pd.DataFrame:
        df = pd.DataFrame(self.rows)
        if not df.empty:  # frame numbers stay integers next to the lost (empty) rows
            df["reference"] = df["reference"].astype("Int64")
        return df


def summarize(table: pd.DataFrame) -> dict[str, float]:
    """Counts behind a failure: how often the agent was lost and where (on or off the map
    route), and how often its reference was weak or far from the robot."""
    if table.empty:
        return {"perceptions": 0}
    lost = table[table["reference"].isna()]
    loc = table[table["reference"].notna()]
    off = (table["nearest_m"] > OFF_ROUTE_M) | (table["nearest_rad"] > OFF_ROUTE_RAD)
    weak = loc[loc["matches"] < WEAK_MATCHES]
    facing = loc["reference_rad"] > FACING_RAD

    def median(s: pd.Series) -> float:
        return float(s.median()) if len(s) else float("nan")

    return {
        "perceptions": len(table),
        "localized": len(loc),
        "lost": len(lost),
        "lost_off_route": int(off[lost.index].sum()),
        "lost_nearest_m_median": median(lost["nearest_m"]),
        "off_route": int(off.sum()),
        "reference_m_median": median(loc["reference_m"]),
        "wrong_references": int((loc["reference_m"] > WRONG_M).sum()),
        "facing_references": int(facing.sum()),
        "facing_wrong_references": int((facing & (loc["reference_m"] > WRONG_M)).sum()),
        "weak_references": len(weak),
        "weak_reference_m_median": median(weak["reference_m"]),
        "matches_median": median(loc["matches"]),
    }


def pooled(summaries: pd.DataFrame) -> str:
    """One line over the episodes' summaries: how often the references were far from the
    robot (`WRONG_M`) and how often they faced it (turned more than `FACING_RAD`)."""
    loc = int(summaries["localized"].sum())
    far = int(summaries["wrong_references"].sum())
    facing = int(summaries["facing_references"].sum())
    both = int(summaries["facing_wrong_references"].sum())

    def share(a: int, b: int) -> str:
        return f"{100 * a / b:.1f} %" if b else "-"

    return (
        f"{len(summaries)} episodes, {loc} localized perceptions: references more than "
        f"{WRONG_M} m from the robot {share(far, loc)}, facing it (turned more than "
        f"{math.degrees(FACING_RAD):.0f} degrees) {share(facing, loc)}; of the far ones facing "
        f"it {share(both, far)}"
    )

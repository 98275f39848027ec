"""The per-perception diagnosis: true pose next to the agent's reference, and its summary."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from pixelloop_bench.eval.diagnosis import PerceptionLog, angle_difference, summarize

# three map frames along x, looking +x
MAP = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])


def _agent(reference, matches=0, perceived=True):
    debug = {"perceived": perceived, "reference": reference, "matches": matches, "mode": "cost"}
    return SimpleNamespace(debug=debug, localizer=SimpleNamespace(window=3))


def _log(poses_and_agents):
    poses = iter([p for p, _ in poses_and_agents])
    current = {}

    def pose():
        return current["pose"]

    log = PerceptionLog(pose, MAP)
    for step, (_, agent) in enumerate(poses_and_agents):
        current["pose"] = next(poses)
        log(step, {}, agent)
    return log


def test_angle_difference_wraps():
    assert angle_difference(np.array([math.pi - 0.1]), -math.pi + 0.1)[0] == pytest.approx(0.2)


def test_log_keeps_perceptions_only_and_measures_the_reference_error():
    log = _log(
        [
            ((1.1, 0.0, 0.0), _agent(reference=1, matches=100)),
            ((1.2, 0.0, 0.0), _agent(reference=None, perceived=False)),  # not a perception
            ((1.0, 0.0, 0.0), _agent(reference=2, matches=9)),  # wrong by 1 m
        ]
    )
    t = log.table()
    assert list(t["step"]) == [0, 2]
    assert list(t["nearest_frame"]) == [1, 1]
    assert t["reference_m"].tolist() == pytest.approx([0.1, 1.0])
    assert t["matches"].tolist() == [100, 9]
    assert t["reference_ahead_m"].tolist() == pytest.approx([-0.1, 1.0])
    assert t["reference_rad"].tolist() == pytest.approx([0.0, 0.0])


def test_log_measures_where_the_reference_is_and_how_it_is_turned():
    """A robot at x = 1 looking back (-x): frame 0 is ahead of it looking at it (turned by
    pi), frame 2 behind it; looking left (+y), frame 2 is beside it, turned by pi / 2."""
    log = _log(
        [
            ((1.0, 0.0, math.pi), _agent(reference=0, matches=50)),
            ((1.0, 0.0, math.pi), _agent(reference=2, matches=50)),
            ((1.0, 0.0, math.pi / 2), _agent(reference=2, matches=50)),
        ]
    )
    t = log.table()
    assert t["reference_ahead_m"].tolist() == pytest.approx([1.0, -1.0, 0.0], abs=1e-12)
    assert t["reference_rad"].tolist() == pytest.approx([math.pi, math.pi, math.pi / 2])
    assert summarize(t)["facing_references"] == 2


def test_summary_separates_lost_on_and_off_the_route():
    log = _log(
        [
            ((0.0, 0.1, 0.0), _agent(reference=0, matches=200)),
            ((1.0, 0.0, 0.0), _agent(reference=None)),  # lost on the route
            ((1.0, 2.0, 0.0), _agent(reference=None)),  # lost 2 m beside it
            ((2.0, 0.0, math.pi), _agent(reference=None)),  # on it but facing backwards
            ((2.0, 0.0, 0.0), _agent(reference=0, matches=10)),  # weak and 2 m off: wrong
        ]
    )
    s = summarize(log.table())
    assert (s["perceptions"], s["localized"], s["lost"]) == (5, 2, 3)
    assert s["lost_off_route"] == 2
    assert s["off_route"] == 2
    assert s["wrong_references"] == 1
    assert s["weak_references"] == 1
    assert s["weak_reference_m_median"] == pytest.approx(2.0)
    assert s["matches_median"] == pytest.approx(105)


def test_diagnose_command_writes_one_row_per_perception(cache_dir, tmp_path, capsys):

    from pixelloop_bench.cli import main
    from pixelloop_bench.paths import repo_root

    protocol = str(repo_root() / "episodes" / "smoke.json")
    args = ["--cache-dir", str(cache_dir), "diagnose", "--protocol", protocol]
    args += ["--episode", "tiny_ring-g0-s0", "--loops", "gt-covisibility", "--out", str(tmp_path)]
    assert main(args) == 0
    table = pd.read_csv(tmp_path / "tiny_ring-g0-s0-gt-covisibility.csv")
    out = capsys.readouterr().out
    assert "tiny_ring-g0-s0 [gt-covisibility]: success" in out
    assert len(table) > 5
    assert (table["step"] % 2 == 0).all()  # the agent perceives every second step
    localized = table["reference"].notna()
    assert localized.mean() > 0.5
    assert (table.loc[localized, "reference_m"] < 3.0).all()  # a tiny scene: never far off
    assert f"perceptions: {len(table)}" in out


def test_pooled_shares_of_far_and_facing_references():
    from pixelloop_bench.eval.diagnosis import pooled

    summaries = pd.DataFrame(
        {
            "localized": [30, 10],
            "wrong_references": [8, 2],
            "facing_references": [6, 4],
            "facing_wrong_references": [3, 1],
        }
    )
    line = pooled(summaries)
    assert line.startswith("2 episodes, 40 localized perceptions")
    assert "1.5 m from the robot 25.0 %" in line
    assert "facing it (turned more than 90 degrees) 25.0 %" in line
    assert line.endswith("of the far ones facing it 40.0 %")


def test_diagnose_all_episodes_writes_their_summaries(cache_dir, tmp_path, capsys):
    import json

    from pixelloop_bench.cli import main
    from pixelloop_bench.paths import repo_root

    smoke = json.loads((repo_root() / "episodes" / "smoke.json").read_text())
    keep = ("tiny_ring-g0-s0", "tiny_ring-g1-s0")
    smoke["episodes"] = [e for e in smoke["episodes"] if e["id"] in keep]
    protocol = tmp_path / "two.json"
    protocol.write_text(json.dumps(smoke))
    out = tmp_path / "out"
    args = ["--cache-dir", str(cache_dir), "diagnose", "--protocol", str(protocol)]
    args += ["--episode", "all", "--loops", "gt-covisibility", "--out", str(out)]
    assert main(args) == 0
    summaries = pd.read_csv(out / "summary-gt-covisibility.csv")
    assert summaries["episode"].tolist() == list(keep)
    for eid, row in summaries.set_index("episode").iterrows():
        table = pd.read_csv(out / f"{eid}-gt-covisibility.csv")
        assert row["perceptions"] == len(table)
        assert row["localized"] == table["reference"].notna().sum()
    printed = capsys.readouterr().out
    assert f"2 episodes, {summaries['localized'].sum()} localized perceptions" in printed

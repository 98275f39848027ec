"""The command line: every command is there, and bad input ends with a clear error (exit 2)."""

from __future__ import annotations

import pytest

from pixelloop_bench.cli import build_parser, main

COMMANDS = {
    "scenes", "scene-pictures", "map-run", "make-protocol", "validate", "protocol-pictures",
    "oracle", "loops", "matching", "costmap-mae", "eval", "tables", "report", "strip", "diagnose",
    "smoke",
    "bench",
}  # fmt: skip


def test_every_command_is_registered_with_a_handler():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) == COMMANDS
    for name, p in sub.choices.items():
        assert callable(p.get_default("func")), name


def test_eval_defaults_are_the_headline_sweep():
    args = build_parser().parse_args(["eval"])
    assert args.protocol == "episodes/protocol-73.json"
    assert args.loops == ["none,gt-covisibility,detected"] and args.workers == 2
    assert args.matcher is None and args.localization is None  # the agent files decide
    assert args.seed is None and build_parser().parse_args(["eval", "--seed", "2"]).seed == 2


def test_bad_input_exits_2_naming_what_is_wrong(capsys):
    assert main(["strip", "--episode", "nope", "--protocol", "episodes/smoke.json"]) == 2
    assert "episodes/smoke.json: no episode 'nope'" in capsys.readouterr().err
    assert main(["bench", "--only", "nosuch"]) == 2
    assert "unknown bench section(s) ['nosuch']" in capsys.readouterr().err
    assert main(["validate", "--protocol", "missing.json"]) == 1
    assert "missing.json: cannot read" in capsys.readouterr().out
    assert main(["tables", "no-such-run"]) == 2
    assert "no-such-run/episodes.jsonl: no episode records" in capsys.readouterr().err
    assert main(["matching", "--set", "geometry"]) == 2
    assert "--set: expected KEY=VALUE, got 'geometry'" in capsys.readouterr().err
    assert main(["matching", "--set", "nosuch=1"]) == 2
    assert "unexpected keyword argument 'nosuch'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["no-such-command"])


def test_key_values_read_yaml_scalars_and_lists():
    from pixelloop_bench.commands.common import key_values

    got = key_values(["geometry=planar", "ratio=1.0", "mutual=false", "planar_stages=[8, 32]"], "x")
    assert got == {"geometry": "planar", "ratio": 1.0, "mutual": False, "planar_stages": [8, 32]}
    assert key_values(None, "x") == {}


def test_oracle_runs_only_the_scenes_asked_for_and_tables_all_recorded(cache_dir, tmp_path, capsys):
    out = tmp_path / "oracle.jsonl"
    base = ["--cache-dir", str(cache_dir), "oracle", "--protocol", "episodes/smoke.json"]
    assert main([*base, "--out", str(out), "--workers", "1", "--scenes", "tiny_ring"]) == 0
    lines = out.read_text().splitlines()
    assert len(lines) == 4 and all('"scene": "tiny_ring"' in line for line in lines)
    table = (tmp_path / "oracle.md").read_text()
    assert "tiny_ring" in table and "tiny_corridor" not in table
    assert main([*base, "--out", str(out), "--workers", "1", "--scenes", "tiny_corridor"]) == 0
    assert len(out.read_text().splitlines()) == 8  # tiny_ring's episodes were not run again
    table = (tmp_path / "oracle.md").read_text()
    assert "tiny_ring" in table and "tiny_corridor" in table
    assert main([*base, "--out", str(out), "--scenes", "bench_0"]) == 2
    assert "no episodes in scenes ['bench_0']" in capsys.readouterr().err

"""``swarm battery``: many scenario files, one table, mirror pairs compared."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from swarm_tools.battery import mirror_pairs
from swarm_tools.cli import main

from world_server.scenario import builtin_dir


def test_mirror_pairs_compare_each_layout_with_its_mirror_only() -> None:
    rows = [{"name": "a", "clean": True}, {"name": "a-mirror", "clean": False},
            {"name": "b", "clean": True}, {"name": "b-mirror", "clean": True},
            {"name": "c", "clean": False}, {"name": "d-mirror", "clean": True},
            {"name": "e", "invalid": "bad"}, {"name": "e-mirror", "clean": True}]
    assert mirror_pairs(rows) == [("a", True, False), ("b", True, True)]


def test_battery_runs_each_file_and_keeps_a_bad_one_as_a_row(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = builtin_dir() / "paper-epuck-experiment.toml"
    one = tmp_path / "epuck.toml"
    shutil.copy(src, one)
    shutil.copy(src, tmp_path / "epuck-mirror.toml")
    bad = tmp_path / "broken.toml"
    bad.write_text("[formation\n")
    rows_file = tmp_path / "rows.jsonl"
    code = main(["battery", str(one), str(tmp_path / "epuck-mirror.toml"), str(bad),
                 "--set", "max_time=2.0", "--jobs", "2", "--quiet", "--json",
                 "--rows", str(rows_file)])
    assert code == 0
    out = capsys.readouterr().out
    rows = json.loads(out.strip().splitlines()[-1])
    assert [r["name"] for r in rows] == ["epuck", "epuck-mirror", "broken"]
    assert "invalid" in rows[2] and "broken.toml" in rows[2]["invalid"]
    for r in rows[:2]:  # 2 s is too short to get anywhere: ran, not clean
        assert r["reason"] == "max_time" and not r["clean"] and r["time_s"] == pytest.approx(2.0)
        assert r["worst_step_cpu_ms"]["leader"] is not None
    assert "clean successes: 0 of 2 (0.0 %)" in out
    assert "mirror pairs differing in outcome: 0 of 1" in out
    assert "worst controller step:" in out
    assert len(rows_file.read_text().splitlines()) == 3  # each row as it ended


def test_battery_of_nothing_loadable_is_a_usage_error(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["battery", str(tmp_path / "missing.toml"), "--quiet"]) == 2
    assert "missing.toml" in capsys.readouterr().err
    assert main(["battery", "paper-epuck-experiment", "--quiet",
                 "--rows", str(tmp_path / "no" / "such" / "dir.jsonl")]) == 2

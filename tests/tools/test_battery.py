"""``swarm battery``: many scenario files, one table, mirror pairs compared."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from swarm_tools.battery import merge_recheck, mirror_pairs, worst_cpu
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


def test_a_recheck_keeps_each_role_s_lower_worst_step_of_two_same_runs() -> None:
    row = {"name": "a", "clean": True, "trajectory_sha256": "h",
           "worst_step_cpu_ms": {"leader": 5.4, "pusher": 0.2, "guider": 0.3}}
    again = {"name": "a", "clean": True, "trajectory_sha256": "h",
             "worst_step_cpu_ms": {"leader": 1.3, "pusher": 0.25, "guider": None}}
    merged = merge_recheck(row, again)
    assert merged["worst_step_cpu_ms"] == {"leader": 1.3, "pusher": 0.2, "guider": 0.3}
    assert merged["worst_step_cpu_ms_runs"] == [row["worst_step_cpu_ms"],
                                                again["worst_step_cpu_ms"]]
    odd = merge_recheck(row, {**again, "trajectory_sha256": "other"})
    assert odd["worst_step_cpu_ms"] == row["worst_step_cpu_ms"]
    assert "not deterministic" in odd["recheck"]
    lost = merge_recheck(row, {"name": "a", "failed": "worker lost"})
    assert lost["worst_step_cpu_ms"] == row["worst_step_cpu_ms"]
    assert "did not run" in lost["recheck"]
    assert worst_cpu(row) == 5.4 and worst_cpu({"worst_step_cpu_ms": {}}) == 0.0


def test_battery_recheck_runs_the_slow_files_again(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    one = tmp_path / "epuck.toml"
    shutil.copy(builtin_dir() / "paper-epuck-experiment.toml", one)
    rows_file = tmp_path / "rows.jsonl"
    code = main(["battery", str(one), "--set", "max_time=1.0", "--jobs", "1", "--quiet",
                 "--json", "--recheck", "0", "--rows", str(rows_file)])
    assert code == 0
    out = capsys.readouterr().out
    (row,) = json.loads(out.strip().splitlines()[-1])
    assert row["recheck"] == "same trajectory" and len(row["worst_step_cpu_ms_runs"]) == 2
    # the rows file: the first run's row as it ended, then the merged one
    first, merged = (json.loads(line) for line in rows_file.read_text().splitlines())
    assert "recheck" not in first and merged == row
    assert "run again (worst step over the --recheck limit): 1, each the same trajectory" in out

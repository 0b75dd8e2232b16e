"""swarm sweep: one row per value, invalid values as rows, all-invalid as a usage error."""

from __future__ import annotations

import json

import pytest
from swarm_tools.cli import main


def test_sweep_prints_a_row_per_value_and_keeps_invalid_values_as_rows(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code = main(["sweep", "paper-no-obstacle", "formation.guiders", "14", "7", "12",
                 "--set", "max_time=3", "--jobs", "2", "--json"])
    out = capsys.readouterr().out
    assert code == 0
    rows = json.loads(out.strip().splitlines()[-1])
    assert [r["overrides"]["formation.guiders"] for r in rows] == [14, 7, 12]
    assert "invalid" in rows[1] and "even" in rows[1]["invalid"]
    assert rows[0]["reason"] == rows[2]["reason"] == "max_time"
    assert rows[0]["time_s"] == pytest.approx(3.0)
    table = out.splitlines()
    assert table[0].split()[:2] == ["formation.guiders", "seed"]
    assert sum("invalid:" in line for line in table) == 1


def test_sweep_over_seeds_with_a_range(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", "paper-no-obstacle", "seed", "--range", "0", "3", "--set",
                 "max_time=1", "--json"]) == 0
    out = capsys.readouterr().out
    rows = json.loads(out.strip().splitlines()[-1])
    assert [r["overrides"]["seed"] for r in rows] == [0, 1, 2]
    # the swept field is the seed: no second seed column
    assert out.splitlines()[0].split()[:3] == ["seed", "ok", "time"]


def test_sweeping_the_seed_with_seeds_is_a_usage_error(capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    assert main(["sweep", "paper-no-obstacle", "seed", "0", "1", "--seeds", "3"]) == 2
    assert "--seeds" in capsys.readouterr().err


def test_sweep_with_only_invalid_values_is_a_usage_error(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["sweep", "paper-no-obstacle", "formation.guiders", "3", "5"]) == 2
    assert "formation.guiders" in capsys.readouterr().err

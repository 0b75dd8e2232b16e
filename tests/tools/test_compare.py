"""swarm compare: the same runs for every method, a table, a plot; bad input refused."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from swarm_tools.cli import main
from swarm_tools.compare import Task, run_one


def test_compare_runs_every_method_on_the_same_seeds(
    capsys: pytest.CaptureFixture[str], tmp_path: Path,
) -> None:
    png = tmp_path / "cmp.png"
    code = main(["compare", "paper-caging-comparison", "--methods", "eoh2022,caging",
                 "--seeds", "2", "--set", "max_time=2", "--jobs", "2", "-o", str(png),
                 "--json", "--quiet"])
    out = capsys.readouterr().out
    assert code == 0 and png.stat().st_size > 10_000
    got = json.loads(out.strip().splitlines()[-1])
    rows = got["rows"]
    assert sorted((r["method"], r["seed"]) for r in rows) == [
        ("caging", 0), ("caging", 1), ("eoh2022", 0), ("eoh2022", 1)]
    assert all(r["reason"] == "max_time" and r["efficiency"] is None for r in rows)
    caging = [r for r in rows if r["method"] == "caging"]
    assert all(r["ring_gap_deg"] is not None and len(r["ring_gap_series"]["O2"]) == 2
               for r in caging)
    assert all(r["ring_gap_deg"] is None for r in rows if r["method"] == "eoh2022")
    groups = {g["method"]: g for g in got["groups"]}
    assert groups["caging"]["runs"] == 2 and groups["caging"]["successes"] == 0
    assert "paper-caging-comparison    caging" in out


def test_an_unknown_method_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", "paper-no-obstacle", "--methods", "eoh2022,cagin"]) == 2
    err = capsys.readouterr().err
    assert "cagin" in err and "allowed: eoh2022, caging, occlusion, cyclic-shift" in err
    assert main(["compare", "no-such-scenario", "--methods", "caging"]) == 2
    assert main(["compare", "paper-no-obstacle", "--seeds", "0"]) == 2


def test_a_run_that_cannot_load_is_a_row_that_says_so() -> None:
    row = run_one(Task("paper-no-obstacle", "caging", None, {"formation.guiders": 7}))
    assert row["method"] == "caging" and "even" in row["error"]


def test_path_efficiency_of_a_straight_push_is_one() -> None:
    from swarm_tools.compare import efficiency, shortest_path

    from world_server.scenario import load_scenario

    s = load_scenario("paper-no-obstacle")
    o1 = s.objects[0]
    straight = shortest_path(s, (o1.x, o1.y), o1.radius)
    assert straight == pytest.approx(6.3 - o1.x - s.goal_radius)
    summary = {"success": True, "object_measures": [
        {"id": o.id, "path_length_m": shortest_path(s, (o.x, o.y), o.radius)}
        for o in s.objects]}
    assert efficiency(s, summary) == pytest.approx(1.0)
    # round the box: longer than the straight line
    boxed = load_scenario("paper-two-obstacles")
    assert shortest_path(boxed, (1.0, 0.5), 0.14) > 6.3 - 1.0 - 0.4


def test_swarm_run_refuses_an_unknown_method() -> None:
    with pytest.raises(SystemExit) as info:
        main(["run", "paper-no-obstacle", "--method", "teleport"])
    assert info.value.code == 2

"""Built-in scenarios run inproc and succeed by eq. (2): every object's centre
within the goal radius, no object escaping (centre farther than 3 robot
diameters from every robot), no robot touching an obstacle; also with one
guider's controller killed mid-run (section V-B).

Each run is a full simulation (10-30 s of wall time)."""

from __future__ import annotations

import pytest

from world_server.loop import run_inproc
from world_server.scenario import load_scenario

CASES = [
    ("paper-no-obstacle", None),
    ("paper-one-obstacle", None),
    ("paper-two-obstacles", None),
    ("paper-no-obstacle", "G10"),
    ("paper-one-obstacle", "G10"),
    ("paper-two-obstacles", "G5"),
]


@pytest.mark.parametrize(("name", "kill"), CASES)
def test_builtin_transport_succeeds(name: str, kill: str | None) -> None:
    over = {"faults.kill": [{"robot": kill, "at": 60.0}]} if kill else None
    s = run_inproc(load_scenario(name, over))
    assert s["success"], (s["reason"], s["objects"])
    assert not s["escaped"]
    assert s["robot_obstacle_contacts"] == 0
    if kill:
        assert s["final_states"][kill] == "dead"


@pytest.mark.xfail(reason="e-puck team: 8 sparse IR rays, followers lose the 3-robot rows",
                   strict=False)
def test_epuck_experiment() -> None:
    s = run_inproc(load_scenario("paper-epuck-experiment"))
    assert s["success"] and not s["escaped"] and s["robot_obstacle_contacts"] == 0

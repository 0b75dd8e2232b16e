"""Built-in scenarios run inproc and succeed by eq. (2): every object's centre
within the goal radius, no object escaping (centre farther than 3 robot
diameters from every robot), no robot touching an obstacle; also with one
guider's controller killed mid-run (section V-B): one killed while it
travels (following in contact round the formation), one killed while it
stands in a row. The leader stops hearing the dead guider's gossip, drops it
from its rows and travellers after ``dead_after`` (2 s) and orders the next
tail; the body stays where it stopped and is a wall like any other.

Each run is a full simulation (7-20 s of wall time)."""

from __future__ import annotations

import pytest

from world_server.loop import run_inproc
from world_server.scenario import load_scenario

CASES = [
    ("paper-no-obstacle", None),
    ("paper-one-obstacle", None),
    ("paper-two-obstacles", None),
    # G5 is following in contact round row 2's back at 60 s (stranded row 1)
    ("paper-one-obstacle", ("G5", 60.0)),
    # G3 stands in row 1, stranded behind the box, at 60 s
    ("paper-one-obstacle", ("G3", 60.0)),
    ("paper-two-obstacles", ("G5", 60.0)),
]


@pytest.mark.parametrize(("name", "kill"), CASES)
def test_builtin_transport_succeeds(name: str, kill: tuple[str, float] | None) -> None:
    over = {"faults.kill": [{"robot": kill[0], "at": kill[1]}]} if kill else None
    s = run_inproc(load_scenario(name, over))
    assert s["success"], (s["reason"], s["objects"])
    assert not s["escaped"]
    assert s["robot_obstacle_contacts"] == 0
    if kill:
        assert s["final_states"][kill[0]] == "dead"


def test_epuck_experiment() -> None:
    s = run_inproc(load_scenario("paper-epuck-experiment"))
    assert s["success"] and not s["escaped"] and s["robot_obstacle_contacts"] == 0

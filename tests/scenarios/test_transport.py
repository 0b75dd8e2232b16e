"""Built-in scenarios run inproc and succeed by eq. (2): every object's centre
within the goal radius, no object escaping (centre farther than 3 robot
diameters from every robot), no robot touching an obstacle; also with one
guider's controller killed mid-run (section V-B), in every built-in: some
killed while they travel (following in contact round the formation), some
while they stand in a row. The leader stops hearing the dead guider's gossip, drops it
from its rows after ``dead_after`` (2 s), from its travellers after
``dead_after_moving`` (7.5 s), and orders the next tail; the body stays
where it stopped and is a wall like any other (a guider following a lane
passes a waypoint it lies on). paper-one-obstacle runs once more with
noisy range sensors (``faults.sensor_noise``).

Each run is a full simulation (7-20 s of wall time)."""

from __future__ import annotations

from typing import Any

import pytest

from tests.scenarios._pool import Case, prefetch, run_all

CASES = [
    ("paper-no-obstacle", None),
    # G3 is following in contact round the formation at 60 s
    ("paper-no-obstacle", ("G3", 60.0)),
    ("paper-one-obstacle", None),
    ("paper-two-obstacles", None),
    # G3 stands in row 1, stranded behind the box, at 60 s
    ("paper-one-obstacle", ("G3", 60.0)),
    # G12 is following in contact along row 2's outside at 40 s: its body
    # lies in the lane the next guiders are sent along
    ("paper-two-obstacles", ("G12", 40.0)),
    # e-puck sized: G1 is following in contact round row 1 at 30 s. 7 of the
    # 18 victims and times fail, 6 of them in row 2 (the box's side), whose
    # 2 guiders left wall 0.17 m of the 0.2 m object chain (README).
    ("paper-epuck-experiment", ("G1", 30.0)),
]


def _case(name: str, kill: tuple[str, float] | None) -> Case:
    return (name, {"faults.kill": [{"robot": kill[0], "at": kill[1]}]} if kill else None)


#: Range readings with 5 mm of Gaussian noise (seed 0): a free ray reads
#: short of s_max half the time. Read as seen, the pusher took it for flanks
#: at the start and drove into row 2; the objects never moved.
NOISY: Case = ("paper-one-obstacle", {"faults.sensor_noise": 0.005, "seed": 0})


#: Roughly how long each built-in runs (simulated s, 8 robots counted as
#: half of 16), the weight :func:`tests.scenarios._pool.prefetch` orders the
#: runs by.
WEIGHTS = {"paper-no-obstacle": 206.0, "paper-one-obstacle": 297.0,
           "paper-two-obstacles": 162.0, "paper-epuck-experiment": 60.0}


def _all() -> list[Case]:
    """Every case's run: CASES, then the noisy run, then the e-puck experiment."""
    return [_case(n, k) for n, k in CASES] + [NOISY, ("paper-epuck-experiment", None)]


def sim_cases(items: list[pytest.Item]) -> list[tuple[Case, float]]:
    """This module's runs, with their weights (for the shared pool)."""
    return [(c, WEIGHTS[c[0]]) for c in _all()]


@pytest.fixture(scope="module")
def summaries(request: pytest.FixtureRequest) -> list[dict[str, Any]]:
    """Every case's run (every scenario module's runs share one pool)."""
    prefetch(request.session)
    return run_all(_all())


@pytest.mark.parametrize(("i", "name", "kill"), [(i, n, k) for i, (n, k) in enumerate(CASES)])
def test_builtin_transport_succeeds(i: int, name: str, kill: tuple[str, float] | None,
                                    summaries: list[dict[str, Any]]) -> None:
    s = summaries[i]
    assert s["scenario"] == name
    assert s["success"], (s["reason"], s["objects"])
    assert not s["escaped"]
    assert s["robot_obstacle_contacts"] == 0
    if kill:
        assert s["final_states"][kill[0]] == "dead"


def test_transport_with_noisy_range_sensors(summaries: list[dict[str, Any]]) -> None:
    s = summaries[-2]
    assert s["scenario"] == "paper-one-obstacle"
    # the noise took effect: another trajectory than the noise-free run's
    plain = summaries[CASES.index(("paper-one-obstacle", None))]
    assert plain["scenario"] == "paper-one-obstacle" and plain["success"]
    assert s["trajectory_sha256"] != plain["trajectory_sha256"]
    assert s["success"], (s["reason"], s["objects"])
    assert not s["escaped"] and s["robot_obstacle_contacts"] == 0


def test_epuck_experiment(summaries: list[dict[str, Any]]) -> None:
    s = summaries[-1]
    assert s["scenario"] == "paper-epuck-experiment"
    assert s["success"] and not s["escaped"] and s["robot_obstacle_contacts"] == 0

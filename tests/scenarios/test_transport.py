"""Built-in scenarios run inproc and succeed by eq. (2): every object's centre
within the goal radius, no object escaping (centre farther than 3 robot
diameters from every robot), no robot touching an obstacle; also with one
guider's controller killed mid-run (section V-B), in every built-in: some
killed while they travel (following in contact round the formation), some
while they stand in a row. The leader stops hearing the dead guider's gossip, drops it
from its rows after ``dead_after`` (2 s), from its travellers after
``dead_after_moving`` (7.5 s), and orders the next tail; the body stays
where it stopped and is a wall like any other (a guider following a lane
passes a waypoint it lies on). paper-two-obstacles runs once more with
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
    # 2 guiders left wall 0.17 m of the 0.2 m object chain.
    ("paper-epuck-experiment", ("G1", 30.0)),
]


def _case(name: str, kill: tuple[str, float] | None) -> Case:
    return (name, {"faults.kill": [{"robot": kill[0], "at": kill[1]}]} if kill else None)


#: The kills run only with ``pytest -m slow`` (for the suite's time): one
#: kill of a standing guider and one of a travelling guider stay in.
SLOW = {("paper-no-obstacle", ("G3", 60.0)), ("paper-one-obstacle", ("G3", 60.0))}


#: Range readings with 5 mm of Gaussian noise (seed 0): a free ray reads
#: short of s_max half the time. Read as seen, the pusher took it for flanks
#: at the start and drove into row 2; the objects never moved.
NOISY: Case = ("paper-two-obstacles", {"faults.sensor_noise": 0.005, "seed": 0})


#: Roughly how long each built-in runs (simulated s, 8 robots counted as
#: half of 16), the weight :func:`tests.scenarios._pool.prefetch` orders the
#: runs by.
WEIGHTS = {"paper-no-obstacle": 206.0, "paper-one-obstacle": 297.0,
           "paper-two-obstacles": 162.0, "paper-epuck-experiment": 60.0}


def _chosen(items: list[pytest.Item]) -> list[Case]:
    """The runs the selected items need: their CASES, the plain run of
    ``paper-two-obstacles`` and the noisy one for the noise test, the e-puck
    experiment for its test."""
    names = {getattr(item, "originalname", item.name) for item in items
             if item.module is not None and item.module.__name__ == __name__}
    cases = [_case(n, k) for i, (n, k) in enumerate(CASES)
             if any(getattr(item, "callspec", None) is not None
                    and item.callspec.params.get("i") == i for item in items
                    if getattr(item, "originalname", "") == "test_builtin_transport_succeeds")]
    if "test_transport_with_noisy_range_sensors" in names:
        cases += [_case("paper-two-obstacles", None), NOISY]
    if "test_epuck_experiment" in names:
        cases.append(("paper-epuck-experiment", None))
    return list({repr(c): c for c in cases}.values())


def sim_cases(items: list[pytest.Item]) -> list[tuple[Case, float]]:
    """This module's selected runs, with their weights (for the shared pool)."""
    return [(c, WEIGHTS[c[0]]) for c in _chosen(items)]


@pytest.fixture(scope="module")
def summaries(request: pytest.FixtureRequest) -> dict[str, dict[str, Any]]:
    """The selected runs by case (every scenario module's runs share one pool)."""
    prefetch(request.session)
    cases = _chosen(request.session.items)
    return dict(zip((repr(c) for c in cases), run_all(cases), strict=True))


@pytest.mark.parametrize(("i", "name", "kill"), [
    pytest.param(i, n, k, marks=pytest.mark.slow) if (n, k) in SLOW else (i, n, k)
    for i, (n, k) in enumerate(CASES)])
def test_builtin_transport_succeeds(i: int, name: str, kill: tuple[str, float] | None,
                                    summaries: dict[str, dict[str, Any]]) -> None:
    s = summaries[repr(_case(name, kill))]
    assert s["scenario"] == name
    assert s["success"], (s["reason"], s["objects"])
    assert not s["escaped"]
    assert s["robot_obstacle_contacts"] == 0
    if kill:
        assert s["final_states"][kill[0]] == "dead"


def test_transport_with_noisy_range_sensors(summaries: dict[str, dict[str, Any]]) -> None:
    s = summaries[repr(NOISY)]
    assert s["scenario"] == "paper-two-obstacles"
    # the noise took effect: another trajectory than the noise-free run's
    plain = summaries[repr(_case("paper-two-obstacles", None))]
    assert plain["scenario"] == "paper-two-obstacles" and plain["success"]
    assert s["trajectory_sha256"] != plain["trajectory_sha256"]
    assert s["success"], (s["reason"], s["objects"])
    assert not s["escaped"] and s["robot_obstacle_contacts"] == 0


def test_epuck_experiment(summaries: dict[str, dict[str, Any]]) -> None:
    s = summaries[repr(("paper-epuck-experiment", None))]
    assert s["scenario"] == "paper-epuck-experiment"
    assert s["success"] and not s["escaped"] and s["robot_obstacle_contacts"] == 0

"""The summary's controller timing (:func:`world_server.loop.step_report`)."""

from __future__ import annotations

from world_server.loop import step_report
from world_server.scenario import load_scenario


def test_the_worst_step_and_the_overruns_are_reported_per_role() -> None:
    s = load_scenario("paper-epuck-experiment")
    stats = {"L": {"worst_step_ms": 12.5, "overruns": 1},
             "P": {"worst_step_ms": 0.4, "overruns": 0},
             "G1": {"worst_step_ms": 0.9, "overruns": 0},
             "G2": {"worst_step_ms": 1.7, "overruns": 2},
             "X9": {"worst_step_ms": 99.0, "overruns": 5}}  # not in the scenario: ignored
    r = step_report(s, stats)
    assert r["worst_step_ms"] == {"leader": 12.5, "pusher": 0.4, "guider": 1.7}
    assert r["overruns"] == 3 and r["overruns_by_role"] == {"leader": 1, "pusher": 0,
                                                           "guider": 2}
    assert r["step_stats_robots"] == 4


def test_a_role_nobody_reported_has_no_worst_step() -> None:
    r = step_report(load_scenario("paper-epuck-experiment"), {"L": {"worst_step_ms": 3.0}})
    assert r["worst_step_ms"] == {"leader": 3.0, "pusher": None, "guider": None}
    assert r["overruns"] == 0

"""Sensor directions come from configuration: controllers look sensors up by angle.

The same directions listed in another order give the same readings at other
indices. A controller that read a sensor by a hard-coded index would behave
differently; one that looks them up by direction behaves the same, up to the
last bit of sums taken in another order (a controller may sum over its ring).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from world_server.loop import LoopOptions, run_inproc
from world_server.scenario import ROBOT_DEFAULTS, load_scenario
from world_server.sink import TickFrame


class Capture:
    def __init__(self) -> None:
        self.poses: list[np.ndarray] = []
        self.states: list[tuple[str, ...]] = []

    def start(self, *args: Any) -> None:
        pass

    def tick(self, frame: TickFrame) -> None:
        self.poses.append(frame.robot_poses.copy())
        self.states.append(frame.states)

    def event(self, time: float, kind: str, fields: Mapping[str, Any]) -> None:
        pass

    def close(self, summary: Mapping[str, Any]) -> None:
        pass


def test_reordering_the_sensor_ring_leaves_every_decision_unchanged() -> None:
    ring = list(ROBOT_DEFAULTS["sensor_angles_deg"])  # type: ignore[arg-type]
    shuffled = ring[::-1][:5] + ring[::-1][5:][::2] + ring[::-1][5:][1::2]
    assert sorted(shuffled) == sorted(ring) and shuffled != ring
    runs = []
    for angles in (ring, shuffled):
        cap = Capture()
        sc = load_scenario("paper-one-obstacle",
                           overrides={"max_time": 40.0, "robot.sensor_angles_deg": angles})
        run_inproc(sc, LoopOptions(sinks=[cap]))
        runs.append(cap)
    a, b = runs
    assert len(a.states) == len(b.states) == 800
    assert a.states == b.states
    assert {"following-in-contact", "pushing"} <= {s for tick in a.states for s in tick}
    assert max(float(np.abs(x - y).max()) for x, y in zip(a.poses, b.poses, strict=True)) < 1e-9

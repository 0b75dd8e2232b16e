"""The paper's simulated robot (the project's [robot] defaults), for unit tests."""

from __future__ import annotations

import math

from robot_agent.interfaces import RobotParams

#: r = 10 cm, 24 range sensors every 15 degrees: world_server.scenario.ROBOT_DEFAULTS.
PAPER_ROBOT = RobotParams(
    radius=0.1, max_speed=0.25, max_turn_rate=2.5, max_accel=0.5, max_turn_accel=5.0,
    sensing_range=0.15, sensor_angles=tuple(math.radians(a) for a in range(-165, 181, 15)),
    neighbour_range=1.0, comm_range=0.6, margin=0.05,
)

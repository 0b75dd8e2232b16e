"""Hand-built scenarios for the world server's tests (the TOML loader is tested elsewhere)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from robot_agent.interfaces import RobotParams
from world_server.scenario import Faults, ObjectSpec, RobotSpec, Scenario

#: Every 15 degrees, -165..180, as the project's default ring.
RING_24 = tuple(math.radians(a) for a in range(-165, 181, 15))


def robot_params(**overrides: Any) -> RobotParams:
    """The project's default robot (``world_server.scenario.ROBOT_DEFAULTS``), with overrides."""
    fields: dict[str, Any] = {
        "radius": 0.10,
        "max_speed": 0.25,
        "max_turn_rate": 2.5,
        "max_accel": 0.5,
        "max_turn_accel": 5.0,
        "sensing_range": 0.15,
        "sensor_angles": RING_24,
        "neighbour_range": 1.0,
        "comm_range": 0.6,
        "margin": 0.05,
    }
    fields.update(overrides)
    return RobotParams(**fields)


def robot(id: str, x: float, y: float, theta: float = 0.0, role: str | None = None) -> RobotSpec:
    """A robot spec; the role follows the id (``L``, ``P``, ``G<k>``) unless given."""
    if role is None:
        role = {"L": "leader", "P": "pusher"}.get(id, "guider")
    return RobotSpec(id=id, role=role, row=0, rank=0, x=x, y=y, theta=theta)


def box(cx: float, cy: float, w: float, h: float) -> tuple[tuple[float, float], ...]:
    """An axis-aligned box as a counter-clockwise polygon."""
    return ((cx - w / 2, cy - h / 2), (cx + w / 2, cy - h / 2),
            (cx + w / 2, cy + h / 2), (cx - w / 2, cy + h / 2))


def make_scenario(
    robots: Sequence[RobotSpec],
    objects: Sequence[ObjectSpec] = (),
    obstacles: Sequence[tuple[tuple[float, float], ...]] = (),
    *,
    size: tuple[float, float] = (7.0, 2.0),
    seed: int = 1,
    dt: float = 0.05,
    substeps: int = 10,
    faults: Faults | None = None,
    **robot_overrides: Any,
) -> Scenario:
    """A resolved scenario built by hand, defaults as the paper's one-box case."""
    return Scenario(
        name="test",
        source="test",
        description="hand-built for tests",
        seed=seed,
        max_time=200.0,
        size=size,
        dt=dt,
        physics_substeps=substeps,
        goal=(6.5, 1.0),
        goal_radius=0.3,
        robot=robot_params(**robot_overrides),
        formation_leader=(robots[0].x, robots[0].y) if robots else (0.0, 0.0),
        formation_heading=0.0,
        guiders=sum(r.role == "guider" for r in robots),
        robots=tuple(robots),
        objects=tuple(objects),
        obstacles=tuple(obstacles),
        faults=faults if faults is not None else Faults(),
    )


def paper_scenario(**kwargs: Any) -> Scenario:
    """The paper's one-box simulation (section VI): 16 robots, two objects, one box."""
    robots = [robot("L", 2.3, 1.0), robot("P", 0.8, 1.0)]
    for rank in range(7):
        x = 2.3 - 0.25 * rank
        robots.append(RobotSpec(f"G{2 * rank + 1}", "guider", 1, rank, x, 0.75, 0.0))
        robots.append(RobotSpec(f"G{2 * rank + 2}", "guider", 2, rank, x, 1.25, 0.0))
    objects = [ObjectSpec("O1", 0.14, 2.01, 1.0, 0.3), ObjectSpec("O2", 0.12, 1.70, 1.0, 0.3)]
    return make_scenario(robots, objects, [box(2.95, 0.475, 1.0, 0.65)], **kwargs)

"""Each robot's :class:`~robot_agent.interfaces.AgentConfig`, built from a scenario.

The world side decides what a controller may know (section II-A): the robot
parameters, the roster (ids, roles, rows and ranks: who is on the team, not
where), the objects' sizes, the control period, the run's method, and -- for
the leader only, in a method with a path-planning leader (``METHOD_PRIORS``
in ``robot_agent.interfaces``) -- the static map. Nobody gets positions; that
leader gets its own pose at run time through ``SensePacket.pose``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

from robot_agent.interfaces import METHOD_PRIORS, AgentConfig, StaticMap, TeamMember
from world_server.scenario import Scenario


def static_map(scenario: Scenario) -> StaticMap:
    """The leader's prior: arena, obstacles and goal."""
    return StaticMap(
        size=(float(scenario.size[0]), float(scenario.size[1])),
        obstacles=tuple(tuple((float(x), float(y)) for x, y in poly)
                        for poly in scenario.obstacles),
        goal=(float(scenario.goal[0]), float(scenario.goal[1])),
        goal_radius=float(scenario.goal_radius),
    )


def agent_configs(scenario: Scenario, run: str | None = None,
                  gains: Mapping[str, float] | None = None) -> dict[str, AgentConfig]:
    """One config per robot id, in scenario order."""
    team = tuple(sorted((TeamMember(r.id, r.role, r.row, r.rank) for r in scenario.robots),
                        key=lambda m: m.id))
    radii = tuple(float(o.radius) for o in scenario.objects)
    smap = static_map(scenario)
    # the range sensors' noise is the robots' own figure (their firmware's
    # calibration), not knowledge of the world
    noise = float(scenario.faults.sensor_noise)
    robot = replace(scenario.robot, range_noise=noise) if noise > 0.0 else scenario.robot
    out: dict[str, AgentConfig] = {}
    # the map is a prior of the methods with a path-planning leader only
    mapped = "leader_map" in METHOD_PRIORS[scenario.method]
    for r in scenario.robots:
        out[r.id] = AgentConfig(
            run=run or scenario.name,
            robot_id=r.id,
            role=r.role,
            dt=float(scenario.dt),
            robot=robot,
            team=team,
            object_radii=radii,
            static_map=smap if r.role == "leader" and mapped else None,
            gains=dict(gains) if gains else None,
            method=scenario.method,
        )
    return out

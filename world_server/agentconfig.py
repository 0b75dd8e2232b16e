"""What each robot's controller is told at start: its AgentConfig.

The leader alone gets the static map (the paper's path-planning leader);
everyone gets the prepared formation's roster (roles are predefined,
section II-A) and the objects' sizes (known in advance, section II-A).
No pose of anybody is in a config.
"""

from __future__ import annotations

from robot_agent.interfaces import AgentConfig, StaticMap, TeamMember
from world_server.scenario import Scenario


def agent_configs(scenario: Scenario, run: str | None = None) -> dict[str, AgentConfig]:
    team = tuple(sorted((TeamMember(r.id, r.role, r.row, r.rank) for r in scenario.robots),
                        key=lambda m: m.id))
    smap = StaticMap(size=scenario.size, obstacles=scenario.obstacles, goal=scenario.goal,
                     goal_radius=scenario.goal_radius)
    radii = tuple(o.radius for o in scenario.objects)
    return {
        r.id: AgentConfig(
            run=run or scenario.name,
            robot_id=r.id,
            role=r.role,
            dt=scenario.dt,
            robot=scenario.robot,
            team=team,
            object_radii=radii,
            static_map=smap if r.role == "leader" else None,
        )
        for r in scenario.robots
    }

"""Serve one run over Zenoh: used by ``world-server`` and by ``swarm run``."""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import zenoh

from robot_agent import keys
from world_server.agentconfig import agent_configs
from world_server.loop import DropCounter, LoopOptions, Simulation, step_report
from world_server.scenario import Scenario
from world_server.sink import TickFrame
from world_server.zenoh_world import ZenohLink

log = logging.getLogger("world_server")

#: Seconds to wait for every robot's agent to come alive before giving up.
STARTUP_TIMEOUT = 60.0


class StartupError(Exception):
    """Some robots never came alive."""


def serve(
    scenario: Scenario,
    session: zenoh.Session,
    run: str,
    options: LoopOptions,
    on_ready: Callable[[], None] | None = None,
    startup_timeout: float = STARTUP_TIMEOUT,
    monitor: bool = True,
) -> dict[str, Any]:
    """Run ``scenario`` for the agents that connect to ``session``.

    ``on_ready`` is called once the world answers config queries (the launcher
    spawns the agents then). Returns the summary; raises StartupError if some
    robots never came alive.
    """
    drops = DropCounter("world")
    link = ZenohLink(session, run, agent_configs(scenario, run), scenario.robot_ids(), drops)
    state_pub = event_pub = listener = None
    try:
        if monitor:
            from world_server import monitor as mon

            state_pub = session.declare_publisher(keys.state_key(run))
            event_pub = session.declare_publisher(keys.event_key(run))

            watching = [False]
            listener = state_pub.declare_matching_listener(
                lambda status: watching.__setitem__(0, status.matching))

            def publish(frame: TickFrame) -> None:
                # Encode and send only while someone listens (swarm replay, a monitor).
                if watching[0]:
                    state_pub.put(mon.encode_state(frame))  # type: ignore[union-attr]

            options.monitor = publish
        if on_ready:
            on_ready()
        missing = link.wait_for_robots(startup_timeout, options.should_stop)
        if missing and not options.should_stop():
            raise StartupError(
                f"{len(missing)} robot(s) never came alive in {startup_timeout:.0f} s: "
                + ", ".join(sorted(missing))
            )
        sim = Simulation(scenario, link, drops, options)
        summary = sim.run()
        # the agents' own step timing, asked before the launcher stops them
        summary.update(step_report(scenario, link.step_stats()))
        if event_pub is not None:
            from world_server import monitor as mon

            event_pub.put(mon.encode_event(sim.world.time, "end", {"success": summary["success"],
                                                                    "reason": summary["reason"]}))
        return summary
    finally:
        for entity in (listener, state_pub, event_pub):
            if entity is not None:
                entity.undeclare()
        link.close()

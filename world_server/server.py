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
    tracker: Any = None,
) -> dict[str, Any]:
    """Run ``scenario`` for the agents that connect to ``session``.

    ``on_ready`` is called once the world answers config queries (the launcher
    spawns the agents then). ``tracker`` (``world_server.tracker.TrackerOptions``)
    makes the world publish every robot's pose on the tracker topic, as an
    overhead camera would, for hardware runs. Returns the summary; raises StartupError if some
    robots never came alive.
    """
    drops = DropCounter("world")
    link = ZenohLink(session, run, agent_configs(scenario, run), scenario.robot_ids(), drops,
                     options.should_stop, realtime=options.clock == "realtime")
    state_pub = event_pub = listener = None
    closing: list[Callable[[], None]] = []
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
        if tracker is not None:
            from world_server.tracker import TrackerPublisher

            tpub = TrackerPublisher(session, run, list(scenario.robot_ids()), scenario.seed,
                                    scenario.dt, tracker)
            closing.append(tpub.close)
            inner = options.monitor

            def publish_tracked(frame: TickFrame) -> None:
                tpub.tick(frame)
                if inner is not None:
                    inner(frame)

            options.monitor = publish_tracked
        if on_ready:
            on_ready()
        missing = link.wait_for_robots(startup_timeout, options.should_stop, options.connected)
        if missing and not options.should_stop():
            raise StartupError(
                f"{len(missing)} robot(s) never came alive in {startup_timeout:.0f} s: "
                + ", ".join(sorted(missing))
            )
        if not missing:
            log.info("all %d robots of run %s are connected; running", len(scenario.robots), run)
        sim = Simulation(scenario, link, drops, options)
        try:
            summary = sim.run()
        except BaseException:
            link.announce_end(False, "crashed")
            raise
        # the agents' own step timing, asked before the end lets them go; not
        # after a signal: the user is waiting, and a stuck agent never answers
        if summary["reason"] != "interrupted":
            summary.update(step_report(scenario, link.step_stats()))
        link.announce_end(summary["success"], summary["reason"])
        if event_pub is not None:
            from world_server import monitor as mon

            event_pub.put(mon.encode_event(sim.world.time, "end", {"success": summary["success"],
                                                                    "reason": summary["reason"]}))
        return summary
    finally:
        for close in closing:
            close()
        for entity in (listener, state_pub, event_pub):
            if entity is not None:
                entity.undeclare()
        link.close()

"""Serve one run over Zenoh: used by ``world-server`` and by ``swarm run``."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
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


@dataclass
class _Publishers:
    """The monitor's publishers and listener, each set once declared, undeclared together."""

    state: Any = None
    event: Any = None
    listener: Any = None

    def undeclare(self) -> None:
        for entity in (self.listener, self.state, self.event):
            if entity is not None:
                entity.undeclare()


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
    pubs = _Publishers()
    closing: list[Callable[[], None]] = []
    try:
        if monitor:
            _publish_states(session, run, options, pubs)
        if tracker is not None:
            _publish_tracker(session, run, scenario, tracker, options, closing)
        if on_ready:
            on_ready()
        _wait_for_robots(link, scenario, run, options, startup_timeout)
        return _run(scenario, link, drops, options, pubs.event)
    finally:
        for close in closing:
            close()
        pubs.undeclare()
        link.close()


def _publish_states(
    session: zenoh.Session, run: str, options: LoopOptions, pubs: _Publishers
) -> None:
    """Declare the state and event publishers in ``pubs``; every tick's state goes out
    (``options.monitor``) while someone listens."""
    from world_server import monitor as mon

    state_pub = pubs.state = session.declare_publisher(keys.state_key(run))
    pubs.event = session.declare_publisher(keys.event_key(run))

    watching = [False]
    pubs.listener = state_pub.declare_matching_listener(
        lambda status: watching.__setitem__(0, status.matching))

    def publish(frame: TickFrame) -> None:
        # Encode and send only while someone listens (swarm replay, a monitor).
        if watching[0]:
            state_pub.put(mon.encode_state(frame))

    options.monitor = publish


def _publish_tracker(
    session: zenoh.Session, run: str, scenario: Scenario, tracker: Any, options: LoopOptions,
    closing: list[Callable[[], None]],
) -> None:
    """Publish every robot's tracked pose each tick, before ``options.monitor``'s
    own work; its close goes on ``closing``."""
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


def _wait_for_robots(
    link: ZenohLink, scenario: Scenario, run: str, options: LoopOptions, startup_timeout: float
) -> None:
    """Wait until every robot is alive; raise StartupError if some never came (unless
    the run was stopped meanwhile)."""
    missing = link.wait_for_robots(startup_timeout, options.should_stop, options.connected)
    if missing and not options.should_stop():
        raise StartupError(
            f"{len(missing)} robot(s) never came alive in {startup_timeout:.0f} s: "
            + ", ".join(sorted(missing))
        )
    if not missing:
        log.info("all %d robots of run %s are connected; running", len(scenario.robots), run)


def _run(
    scenario: Scenario, link: ZenohLink, drops: DropCounter, options: LoopOptions,
    event_pub: Any,
) -> dict[str, Any]:
    """Run the simulation, tell the agents it is over (and a monitor, on ``event_pub``),
    and return the summary."""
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

"""``swarm replay RECORD [--speed X] [--run NAME] [--connect ENDPOINT] [--live [PORT]]``.

Republishes a run record on Zenoh as a live run publishes it for monitors:
one ``world_server.monitor`` state packet per tick on ``keys.state_key(run)``
and every event on ``keys.event_key(run)``, paced at ``speed`` simulated
seconds per wall second. The run name is the scenario's unless ``--run``
says otherwise. Without ``--connect`` it opens a Zenoh peer session;
``--connect`` makes it a client of that router. ``--live`` also streams the
scene to Foxglove over WebSocket.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from swarm_tools.record import Record, load

from robot_agent import keys
from world_server.monitor import encode_event, encode_state
from world_server.sink import TickFrame

#: Seconds to wait for a subscriber before warning that there is none (discovery
#: over an existing router takes a moment).
SUBSCRIBER_GRACE = 1.0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "replay",
        help="republish a record on Zenoh (and Foxglove) as a live run would",
        description="Republish a run record's state and event packets on the monitoring keys "
        "at a chosen speed; optionally stream the scene to Foxglove.",
    )
    p.add_argument("record", help="run record (.mcap)")
    p.add_argument(
        "--speed", type=float, default=1.0, help="simulated seconds per wall second (default 1)"
    )
    p.add_argument("--run", dest="run_name", help="run name in the keys (default: the scenario's)")
    p.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="Zenoh router to connect to as a client, e.g. tcp/127.0.0.1:7447 "
        "(default: a peer session)",
    )
    p.add_argument("--zenoh-config", metavar="FILE", help="Zenoh config file (JSON5)")
    p.add_argument(
        "--live",
        nargs="?",
        const=8765,
        type=int,
        metavar="PORT",
        help="also stream to Foxglove over WebSocket (default port 8765)",
    )
    p.add_argument(
        "--wait",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="first wait up to this long for a subscriber on the state key",
    )
    p.set_defaults(func=run)


def frame_at(record: Record, i: int) -> TickFrame:
    return TickFrame(
        tick=int(record.ticks[i]),
        time=float(record.times[i]),
        robot_poses=record.robot_poses[i],
        object_poses=record.object_poses[i],
        states=record.states[i],
        commands=record.commands[i],
        radio=record.radio[i],
    )


def replay(
    record: Record,
    publish_state: Callable[[bytes], Any],
    publish_event: Callable[[bytes], Any],
    speed: float = 1.0,
    sinks: Sequence[Any] = (),
    sleep: Callable[[float], Any] = time.sleep,
    clock: Callable[[], float] = time.monotonic,
    stop: threading.Event | None = None,
) -> int:
    """Publish every tick and event in time order, paced by ``speed``; returns ticks sent.

    Derived ``state`` events are republished as recorded; each event goes out
    right after the state packet of the tick it happened in.
    """
    for s in sinks:
        s.start(
            record.scenario_text,
            record.scenario_name,
            record.robot_ids,
            record.roles,
            record.object_ids,
        )
    events = sorted(record.events, key=lambda e: e.time)
    j = 0
    t0 = float(record.times[0]) if record.n_ticks else 0.0
    wall0 = clock()
    sent = 0
    for i in range(record.n_ticks):
        if stop is not None and stop.is_set():
            break
        t = float(record.times[i])
        pause = wall0 + (t - t0) / speed - clock()
        if pause > 0:
            sleep(pause)
        frame = frame_at(record, i)
        publish_state(encode_state(frame))
        for s in sinks:
            s.tick(frame)
        sent += 1
        while j < len(events) and events[j].time <= t + 1e-9:
            e = events[j]
            publish_event(encode_event(e.time, e.kind, e.fields))
            for s in sinks:
                s.event(e.time, e.kind, e.fields)
            j += 1
    if stop is None or not stop.is_set():
        for e in events[j:]:
            publish_event(encode_event(e.time, e.kind, e.fields))
    for s in sinks:
        s.close(record.summary or {})
    return sent


def run(args: argparse.Namespace) -> int:
    if args.speed <= 0:
        print("swarm replay: --speed must be positive", file=sys.stderr)
        return 2
    record, err = load(args.record)
    if record is None:
        print(f"swarm replay: {err}", file=sys.stderr)
        return 2
    if record.damage:
        print(
            f"swarm replay: warning: {record.damage}; replaying the {record.n_ticks} readable "
            "ticks",
            file=sys.stderr,
        )
    name = args.run_name or record.scenario_name
    try:
        state_key, event_key = keys.state_key(name), keys.event_key(name)
    except ValueError as exc:
        print(f"swarm replay: {exc}; give another with --run", file=sys.stderr)
        return 2

    import zenoh

    from robot_agent.zenoh_link import ZenohConfigError, make_config

    try:
        if args.connect:
            conf = make_config("client", connect=args.connect, config_file=args.zenoh_config)
        else:
            conf = make_config("peer", config_file=args.zenoh_config)
    except ZenohConfigError as exc:
        print(f"swarm replay: {exc}", file=sys.stderr)
        return 2
    sinks: list[Any] = []
    if args.live is not None:
        from world_server.live import FoxgloveLive

        sinks.append(FoxgloveLive(args.live, derive_states=False))
    try:
        session = zenoh.open(conf)
    except Exception as exc:  # zenoh raises ZError with the reason
        print(f"swarm replay: cannot open a Zenoh session: {exc}", file=sys.stderr)
        return 1
    try:
        # A replay is for looking at: block rather than drop when a monitor lags.
        block = zenoh.CongestionControl.BLOCK
        pub_state = session.declare_publisher(state_key, congestion_control=block)
        pub_event = session.declare_publisher(event_key, congestion_control=block)
        where = (f"through the router at {', '.join(args.connect)}" if args.connect else
                 "from a Zenoh peer session with no endpoint (reachable only through a "
                 "--zenoh-config of yours; give --connect ENDPOINT for a router)")
        print(f"swarm replay: publishing {state_key} (a state per tick) and {event_key} "
              f"(events) {where}", file=sys.stderr)
        heard = threading.Event()
        listener = pub_state.declare_matching_listener(
            lambda status: heard.set() if status.matching else None)
        if _wait_for_subscriber(pub_state, args.wait if args.wait > 0 else SUBSCRIBER_GRACE):
            heard.set()
        elif not sinks:
            print(f"swarm replay: warning: nothing subscribes to {state_key} yet; the replay "
                  "goes to nobody unless a subscriber joins (--wait S waits for one)",
                  file=sys.stderr)
        print(
            f"replaying {record.n_ticks} ticks of {record.scenario_name} on {state_key} "
            f"at {args.speed:g}x",
            file=sys.stderr,
        )
        n = replay(record, pub_state.put, pub_event.put, args.speed, sinks)
        listener.undeclare()
        if not heard.is_set() and not sinks:
            print(f"swarm replay: warning: no subscriber to {state_key} joined; nothing "
                  "received the replay", file=sys.stderr)
    except KeyboardInterrupt:
        return 130
    finally:
        session.close()
    print(f"replayed {n} ticks, {record.duration:.2f} s simulated")
    return 0


def _wait_for_subscriber(publisher: Any, timeout: float) -> bool:
    """Block until a subscriber matches ``publisher`` or ``timeout`` s pass."""
    matched = threading.Event()
    listener = publisher.declare_matching_listener(
        lambda status: matched.set() if status.matching else None
    )
    try:
        if publisher.matching_status.matching:
            return True
        return matched.wait(timeout)
    finally:
        listener.undeclare()

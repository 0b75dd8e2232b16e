"""``swarm router``: a standalone Zenoh router, for deployments across hosts.

    swarm router --listen tcp/0.0.0.0:7447
    world-server paper-one-obstacle --connect tcp/<router-host>:7447
    robot-agent --run paper-one-obstacle --id G3 --connect tcp/<router-host>:7447

Python Zenoh in router mode: no zenohd to install. Runs until SIGINT/SIGTERM.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser("router", help="run a Zenoh router (for multi-host runs)",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                   help="endpoint to listen on (default tcp/0.0.0.0:7447)")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="another router to join")
    p.add_argument("--zenoh-config", metavar="FILE", help="Zenoh config file (JSON5)")
    p.set_defaults(func=cmd_router)


def cmd_router(args: argparse.Namespace) -> int:
    import zenoh

    from robot_agent.zenoh_link import ZenohConfigError, init_zenoh_log, make_config

    listen = args.listen or ([] if args.zenoh_config else ["tcp/0.0.0.0:7447"])
    try:
        conf = make_config("router", connect=args.connect, listen=listen,
                           config_file=args.zenoh_config)
    except ZenohConfigError as exc:
        print(f"swarm router: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.set())
    init_zenoh_log()
    try:
        session = zenoh.open(conf)
    except Exception as exc:
        print(f"swarm router: cannot start: {exc}", file=sys.stderr)
        return 1
    print(f"swarm router: listening on {', '.join(listen) or 'the configured endpoints'}",
          file=sys.stderr, flush=True)
    try:
        stop.wait()
    finally:
        session.close()
    return 0

"""``world-server``: the world of one run, for agents started elsewhere.

    world-server paper-one-obstacle --listen tcp/0.0.0.0:7447
    # on each robot host, one per robot id the world lists:
    robot-agent --run paper-one-obstacle --id G3 --connect tcp/<world-host>:7447

It prints the run's robot ids and its endpoint, waits until every robot holds
its liveliness token, runs the scenario with progress on stderr, tells the
agents the run is over (they exit), and prints the summary (``--json``: as the
last line of stdout) and where the record went.
Exit status: 0 success, 1 the transport failed, 2 usage or scenario error.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from world_server.scenario import Scenario


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="world-server",
                                description=__doc__.split("\n\n")[0].replace("``", ""))
    p.add_argument("scenario", help="a built-in scenario name or a path to a scenario TOML file")
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                   help="where the embedded router listens (default tcp/127.0.0.1:7447)")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="join an existing Zenoh router as a client instead")
    p.add_argument("--zenoh-config", metavar="FILE", help="Zenoh config file (JSON5)")
    p.add_argument("--run", dest="run_name", help="run name (default: the scenario's name)")
    p.add_argument("--clock", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--record", metavar="PATH", help="write an MCAP record there")
    p.add_argument("--startup-timeout", type=float, default=120.0, metavar="S",
                   help="seconds to wait for every robot to come alive (default 120)")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="override a scenario field, e.g. --set max_time=30 (TOML value)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="world-server: %(levelname)s %(message)s")
    from swarm_tools.run import load_for_cli

    from world_server.scenario import ScenarioError

    try:
        scenario = load_for_cli(args.scenario, args.set)
    except ScenarioError as exc:
        print(f"world-server: {exc}", file=sys.stderr)
        return 2
    import zenoh

    from robot_agent.zenoh_link import ZenohConfigError, init_zenoh_log, open_session
    from world_server.loop import LoopOptions
    from world_server.server import StartupError, serve

    try:
        conf = _zenoh_config(args)
    except ZenohConfigError as exc:
        print(f"world-server: {exc}", file=sys.stderr)
        return 2
    from world_server.stopping import StopOnSignal

    stop = StopOnSignal("world-server").install()
    init_zenoh_log()  # with RUST_LOG set: Zenoh's log (an embedded router's denials) on stderr
    sinks = _record_sinks(args, scenario)
    summary: dict[str, Any] | None = None
    try:
        # A client may start before its router (Compose starts services in order,
        # not once each is ready): keep trying, as the agents do.
        session = (open_session(conf, args.startup_timeout, stop.is_set) if args.connect
                   else zenoh.open(conf))
    except Exception as exc:
        print(f"world-server: cannot open a Zenoh session: {exc}", file=sys.stderr)
        return 1
    from swarm_tools.progress import RunProgress

    run = args.run_name or scenario.name
    _log_waiting(args, scenario, run)
    progress = RunProgress(scenario.max_time, [o.id for o in scenario.objects], quiet=args.quiet)
    try:
        summary = serve(scenario, session, run,
                        LoopOptions(clock=args.clock, sinks=sinks, should_stop=stop.is_set,
                                    progress=progress, connected=progress.connected),
                        startup_timeout=args.startup_timeout)
    except StartupError as exc:
        progress.done()
        print(f"world-server: {exc}", file=sys.stderr)
        return 1
    finally:
        progress.done()
        for sink in sinks:
            sink.close(summary or {"success": False, "reason": "crashed"})
        session.close()
    summary.update(mode="processes", clock=args.clock, processes=0, record=args.record)
    _print_summary(args, scenario, summary)
    return stop.leave_if_stopped(0 if summary["success"] else 1)


def _zenoh_config(args: argparse.Namespace) -> Any:
    """A client's config with ``--connect``, else an embedded router's."""
    from robot_agent.zenoh_link import make_config

    if args.connect:
        return make_config("client", connect=args.connect, config_file=args.zenoh_config)
    return make_config("router", listen=args.listen or ["tcp/127.0.0.1:7447"],
                       config_file=args.zenoh_config)


def _record_sinks(args: argparse.Namespace, scenario: Scenario) -> list[Any]:
    """With ``--record``: the recorder, its run started; else none."""
    sinks: list[Any] = []
    if args.record:
        from world_server.recorder import McapRecorder

        Path(args.record).parent.mkdir(parents=True, exist_ok=True)
        rec = McapRecorder(Path(args.record))
        rec.start(scenario.text, scenario.name, [r.id for r in scenario.robots],
                  [r.role for r in scenario.robots], [o.id for o in scenario.objects])
        sinks.append(rec)
    return sinks


def _log_waiting(args: argparse.Namespace, scenario: Scenario, run: str) -> None:
    """Say which robots the world waits for, where, and how to start them."""
    endpoints = args.connect or args.listen or ["tcp/127.0.0.1:7447"]
    ids = scenario.robot_ids()
    logging.info("run %s: waiting for %d robots on %s: %s", run, len(ids),
                 ", ".join(endpoints), " ".join(ids))
    logging.info("start each with: robot-agent --run %s --id ID --connect %s", run,
                 endpoints[0].replace("0.0.0.0", "<this-host>"))


def _print_summary(args: argparse.Namespace, scenario: Scenario, summary: dict[str, Any]) -> None:
    """The summary on stdout: JSON with ``--json``, else the outcome and the record."""
    if args.json:
        print(json.dumps(summary))
    else:
        ok = "SUCCESS" if summary["success"] else "FAILED"
        print(f"{scenario.name}: {ok} ({summary['reason']}) after {summary['sim_time_s']:.2f} s, "
              f"trajectory_sha256 {summary['trajectory_sha256']}")
        print(f"  record: {args.record}" if args.record else "  record: none (--record PATH)")


if __name__ == "__main__":
    sys.exit(main())

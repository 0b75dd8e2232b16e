"""``swarm run SCENARIO``: the world server and one OS process per robot.

    swarm run paper-one-obstacle            # 16 agent processes, lockstep
    swarm run paper-one-obstacle --mode inproc --json
    swarm run my.toml --clock realtime --live 8765

The launcher embeds the world server (its Zenoh session is the router the
agents connect to), spawns every agent with ``python -m robot_agent.main``
(a fresh interpreter: a forked child of a process with an open Zenoh session
hangs), shows progress on stderr, stops at success, ``max_time`` or Ctrl-C,
kills every agent it started, and prints a summary (``--json``: the summary
as the last line of stdout). Exit status: 0 success, 1 the transport failed
(or was interrupted), 2 usage or scenario error.
"""

from __future__ import annotations

import argparse
import datetime
import json
import logging
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from robot_agent.zenoh_link import ZenohConfigError
from world_server.loop import LoopOptions, Progress
from world_server.scenario import Scenario, ScenarioError, load_scenario

log = logging.getLogger("swarm")

#: Seconds an agent gets to exit after SIGTERM before it is SIGKILLed.
TERM_GRACE = 3.0


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="a built-in scenario name or a path to a scenario TOML file")
    p.add_argument(
        "--mode",
        choices=("processes", "inproc"),
        default="processes",
        help="one OS process per robot (default), or every controller in this process",
    )
    p.add_argument(
        "--clock",
        choices=("lockstep", "realtime"),
        default="lockstep",
        help="lockstep (default): the world waits for every robot each tick; "
        "realtime: it steps at wall-clock pace",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON, last line")
    p.add_argument(
        "--run", dest="run_name", help="run name in key expressions (default: the scenario's name)"
    )
    p.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="use an existing Zenoh router instead of the embedded one",
    )
    p.add_argument(
        "--listen",
        metavar="ENDPOINT",
        help="endpoint of the embedded router (default tcp/127.0.0.1:<free port>)",
    )
    p.add_argument("--zenoh-config", metavar="FILE", help="Zenoh config file (JSON5)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a scenario field, e.g. --set formation.guiders=8 (TOML value)",
    )
    p.add_argument("--no-record", action="store_true", help="write no record")
    p.add_argument("--out", metavar="DIR", help="run directory (default runs/<scenario>-<time>/)")
    p.add_argument(
        "--live",
        nargs="?",
        const=8765,
        type=int,
        metavar="PORT",
        help="stream the scene to Foxglove over WebSocket (default port 8765)",
    )
    p.add_argument(
        "--controller",
        action="append",
        default=[],
        metavar="ROLE_OR_ID=MODULE:NAME",
        help=argparse.SUPPRESS,
    )
    p.add_argument("--quiet", action="store_true", help="no progress line")


def register(sub: Any) -> None:
    p = sub.add_parser("run", help="run a scenario", description=__doc__.split("\n\n")[0])
    add_run_arguments(p)
    p.set_defaults(func=cmd_run)


def parse_overrides(items: Sequence[str]) -> dict[str, object]:
    """``--set a.b=VALUE`` items, VALUE parsed as a TOML value (bare words as strings)."""
    import tomllib

    out: dict[str, object] = {}
    for item in items:
        name, sep, raw = item.partition("=")
        if not sep or not name:
            raise ScenarioError("--set", item, "expected FIELD=VALUE")
        try:
            out[name] = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            out[name] = raw
    return out


def load_for_cli(name: str, overrides: Sequence[str] = ()) -> Scenario:
    """Load a scenario for a command; ScenarioError carries the user message."""
    ov = parse_overrides(overrides)
    return load_scenario(name, overrides=ov or None)


class ProgressLine:
    """One line on stderr: sim time, ticks/s, each object's distance to the goal."""

    def __init__(self, scenario: Scenario, quiet: bool) -> None:
        self.quiet = quiet
        self.tty = sys.stderr.isatty()
        self.ids = [o.id for o in scenario.objects]
        self._last: tuple[float, int] | None = None
        self._last_print = 0.0

    def __call__(self, p: Progress) -> None:
        if self.quiet:
            return
        rate = 0.0
        if self._last is not None and p.wall_time > self._last[0]:
            rate = (p.tick - self._last[1]) / (p.wall_time - self._last[0])
        self._last = (p.wall_time, p.tick)
        dist = "  ".join(f"{i} {d:5.2f} m" for i, d in zip(self.ids, p.distances, strict=True))
        line = f"t = {p.sim_time:7.2f} s  {rate:7.0f} ticks/s  to goal: {dist}"
        if self.tty:
            sys.stderr.write("\r" + line + "\x1b[K")
            sys.stderr.flush()
        elif p.wall_time - self._last_print >= 5.0:
            self._last_print = p.wall_time
            print(line, file=sys.stderr)

    def done(self) -> None:
        if self.tty and not self.quiet:
            sys.stderr.write("\n")


class AgentProcesses:
    """The robot agents this launcher started; never leaves one behind."""

    def __init__(self) -> None:
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self._lock = threading.Lock()

    def spawn(
        self,
        run: str,
        robot_id: str,
        endpoints: Sequence[str],
        zenoh_config: str | None,
        controller: str | None,
        log_path: Path | None,
    ) -> None:
        cmd = [
            sys.executable,
            "-m",
            "robot_agent.main",
            "--run",
            run,
            "--id",
            robot_id,
            "--exit-with-parent",
            str(os.getpid()),
        ]
        for ep in endpoints:
            cmd += ["--connect", ep]
        if zenoh_config:
            cmd += ["--zenoh-config", zenoh_config]
        if controller:
            cmd += ["--controller", controller]
        out = open(log_path, "ab") if log_path else subprocess.DEVNULL  # noqa: SIM115
        try:
            # Own process group: a Ctrl-C on the terminal reaches the launcher, which
            # stops the agents itself, in order, after the world has stopped ticking.
            proc = subprocess.Popen(
                cmd, stdin=subprocess.DEVNULL, stdout=out, stderr=out, start_new_session=True
            )
        finally:
            if log_path:
                out.close()  # type: ignore[union-attr]
        with self._lock:
            self.procs[robot_id] = proc

    def kill(self, robot_id: str) -> None:
        with self._lock:
            proc = self.procs.get(robot_id)
        if proc is not None and proc.poll() is None:
            proc.send_signal(signal.SIGKILL)

    def exit_codes(self) -> dict[str, int | None]:
        """Each agent's exit status (negative: killed by that signal)."""
        return {rid: p.poll() for rid, p in self.procs.items()}

    def pids(self) -> list[int]:
        return [p.pid for p in self.procs.values()]

    def stop_all(self) -> None:
        with self._lock:
            procs = list(self.procs.values())
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + TERM_GRACE
        for p in procs:
            try:
                p.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def run_dir_for(scenario: Scenario, out: str | None) -> Path:
    if out:
        return Path(out)
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S-%f")
    return Path("runs") / f"{scenario.name}-{stamp}"


def make_sinks(
    args: argparse.Namespace, scenario: Scenario, run_dir: Path | None
) -> tuple[list[Any], Path | None]:
    sinks: list[Any] = []
    record = None
    if run_dir is not None:
        from world_server.recorder import McapRecorder

        record = run_dir / "record.mcap"
        sinks.append(McapRecorder(record))
    if args.live is not None:
        from world_server.live import FoxgloveLive

        sinks.append(FoxgloveLive(args.live))
    for s in sinks:
        s.start(
            scenario.text,
            scenario.name,
            [r.id for r in scenario.robots],
            [r.role for r in scenario.robots],
            [o.id for o in scenario.objects],
        )
    return sinks, record


def controllers_from_args(items: Sequence[str]) -> dict[str, str]:
    out = {}
    for item in items:
        who, sep, spec = item.partition("=")
        if not sep:
            raise ScenarioError("--controller", item, "expected ROLE_OR_ID=MODULE:NAME")
        out[who] = spec
    return out


def run_processes(
    scenario: Scenario, args: argparse.Namespace, options: LoopOptions, logs: Path | None
) -> dict[str, Any]:
    import zenoh

    from robot_agent.zenoh_link import make_config
    from world_server.server import StartupError, serve

    run = args.run_name or scenario.name
    specs = controllers_from_args(args.controller)
    if args.connect:
        conf = make_config("client", connect=args.connect, config_file=args.zenoh_config)
        agent_eps = list(args.connect)
    else:
        listen = args.listen or f"tcp/127.0.0.1:{free_tcp_port()}"
        conf = make_config("router", listen=[listen], config_file=args.zenoh_config)
        agent_eps = [listen.replace("0.0.0.0", "127.0.0.1")]
    if logs is None:
        logs = Path(tempfile.mkdtemp(prefix=f"swarm-{scenario.name}-logs-"))
    logs.mkdir(parents=True, exist_ok=True)
    agents = AgentProcesses()
    options.on_kill = agents.kill
    session = zenoh.open(conf)
    try:

        def spawn_all() -> None:
            for r in scenario.robots:
                agents.spawn(
                    run,
                    r.id,
                    agent_eps,
                    args.zenoh_config,
                    specs.get(r.id) or specs.get(r.role),
                    logs / f"{r.id}.log",
                )

        try:
            summary = serve(scenario, session, run, options, on_ready=spawn_all)
        except StartupError as exc:
            raise StartupError(f"{exc} (agent logs: {logs})") from None
    finally:
        agents.stop_all()
        session.close()
    summary.update(
        processes=len(agents.procs),
        agent_pids=agents.pids(),
        agent_exit_codes=agents.exit_codes(),
        logs=str(logs),
    )
    return summary


def run_inproc_cli(
    scenario: Scenario, args: argparse.Namespace, options: LoopOptions
) -> dict[str, Any]:
    from robot_agent.main import load_controller
    from world_server.agentconfig import agent_configs
    from world_server.loop import run_inproc

    specs = controllers_from_args(args.controller)
    ctrls = {}
    if specs:
        configs = agent_configs(scenario)
        for r in scenario.robots:
            spec = specs.get(r.id) or specs.get(r.role)
            if spec:
                ctrls[r.id] = load_controller(spec, configs[r.id])
    return run_inproc(scenario, options, ctrls or None)


def print_summary(summary: dict[str, Any], as_json: bool) -> None:
    if as_json:
        print(json.dumps(summary))
        return
    ok = "SUCCESS" if summary["success"] else "FAILED"
    print(
        f"{summary['scenario']}: {ok} ({summary['reason']}) after {summary['sim_time_s']:.2f} s "
        f"simulated, {summary['wall_time_s']:.2f} s wall, {summary['ticks']} ticks, "
        f"{summary['mode']}/{summary['clock']}, {summary['processes']} robot processes"
    )
    for o in summary["objects"]:
        esc = "  ESCAPED" if o["escaped"] else ""
        print(f"  {o['id']}: {o['distance_to_goal']:.3f} m from the goal{esc}")
    d = summary["dropped_packets"]
    print(
        f"  robot-obstacle contacts: {summary['robot_obstacle_contacts']}   dropped packets: "
        f"{d['malformed']} malformed, {d['stale']} stale, {d['timeouts']} timeouts"
    )
    print(f"  trajectory_sha256: {summary['trajectory_sha256']}")
    worst = summary.get("worst_step_ms")
    if worst:
        steps = ", ".join(f"{role} {'-' if ms is None else f'{ms:.1f}'}"
                          for role, ms in worst.items())
        print(f"  worst controller step (ms): {steps}; overruns: {summary.get('overruns', 0)}")
    if summary.get("record"):
        print(f"  record: {summary['record']}")
    if summary.get("plot"):
        print(f"  plot: {summary['plot']}")


def cmd_run(args: argparse.Namespace) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(levelname)s %(message)s")
    try:
        scenario = load_for_cli(args.scenario, args.set)
        controllers_from_args(args.controller)
    except ScenarioError as exc:
        print(f"swarm run: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()

    def on_signal(signum: int, frame: object) -> None:
        stop.set()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    run_dir = None if args.no_record else run_dir_for(scenario, args.out)
    if run_dir is not None:
        run_dir.mkdir(parents=True, exist_ok=True)
    progress = ProgressLine(scenario, args.quiet)
    sinks: list[Any] = []
    record = None
    summary: dict[str, Any] | None = None
    try:
        sinks, record = make_sinks(args, scenario, run_dir)
        options = LoopOptions(
            clock=args.clock, sinks=sinks, progress=progress, should_stop=stop.is_set
        )
        if args.mode == "inproc":
            summary = run_inproc_cli(scenario, args, options)
        else:
            summary = run_processes(
                scenario, args, options, (run_dir / "logs") if run_dir else None
            )
            summary.update(mode="processes", clock=args.clock)
    except ScenarioError as exc:
        print(f"swarm run: {exc}", file=sys.stderr)
        return 2
    except ZenohConfigError as exc:
        print(f"swarm run: zenoh config: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:
        from world_server.server import StartupError

        if isinstance(exc, StartupError | OSError):
            print(f"swarm run: {exc}", file=sys.stderr)
            return 1
        raise
    finally:
        progress.done()
        for s in sinks:
            try:
                s.close(summary or {"success": False, "reason": "crashed"})
            except Exception as exc:
                print(f"swarm run: closing {type(s).__name__}: {exc}", file=sys.stderr)
        for s, h in old.items():
            signal.signal(s, h)
    summary["record"] = str(record) if record else None
    if record is not None and run_dir is not None:
        summary["plot"] = write_plot(record, run_dir / "trajectories.png")
    print_summary(summary, args.json)
    return 0 if summary["success"] else 1


def write_plot(record: Path, png: Path) -> str | None:
    from swarm_tools.plot import render
    from swarm_tools.record import read_record

    try:
        render(read_record(record), png)
    except Exception as exc:  # a picture must never cost the user the run's summary
        print(f"swarm run: could not draw {png}: {exc}", file=sys.stderr)
        return None
    return str(png)


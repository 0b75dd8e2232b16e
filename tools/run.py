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
import shutil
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
from world_server.loop import LoopOptions
from world_server.scenario import Scenario, ScenarioError, load_scenario
from world_server.stopping import StopOnSignal

log = logging.getLogger("swarm")

#: Seconds an agent gets to exit after SIGTERM before it is SIGKILLed.
TERM_GRACE = 3.0
#: The same after a SIGINT/SIGTERM of the launcher: an agent stuck in its step
#: (or already leaving, which ignores SIGTERM) is SIGKILLed well inside 2 s.
INTERRUPTED_TERM_GRACE = 0.5
#: Seconds the agents get to leave on the world's end message before SIGTERM.
OWN_EXIT_GRACE = 2.0


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def add_run_arguments(p: argparse.ArgumentParser, *, bench: bool = False) -> None:
    """The arguments of ``swarm run``; ``bench``: only those a benchmark uses."""
    if not bench:  # swarm bench's is optional (see bench.register)
        p.add_argument("scenario",
                       help="a built-in scenario name or a path to a scenario TOML file")
        p.add_argument(
            "--mode",
            choices=("processes", "inproc"),
            default="processes",
            help="one OS process per robot (default), or every controller in this process",
        )
        p.add_argument(
            "--clock",
            choices=("lockstep", "realtime"),
            default=None,
            help="lockstep (default without --live): the world waits for every robot each "
            "tick; realtime (default with --live): it steps at wall-clock pace",
        )
    p.add_argument("--json", action="store_true", help="print the summary as JSON, last line")
    if not bench:
        from robot_agent.interfaces import METHODS

        p.add_argument(
            "--method", choices=METHODS, default=None,
            help="transport method, overriding the scenario's `method` (default: the file's, "
            "else eoh2022, the paper's); see docs/baselines.md",
        )
    _add_bus_arguments(p)
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a scenario field, e.g. --set formation.guiders=8 (TOML value)",
    )
    if not bench:
        p.add_argument("--no-record", action="store_true", help="write no record")
        p.add_argument(
            "--out", metavar="DIR", help="run directory (default runs/<scenario>-<time>/)"
        )
        p.add_argument(
            "--live",
            nargs="?",
            const=8765,
            type=int,
            metavar="PORT",
            help="stream the scene to Foxglove over WebSocket (default port 8765); "
            "implies --clock realtime unless --clock is given",
        )
    p.add_argument(
        "--controller",
        action="append",
        default=[],
        metavar="ROLE_OR_ID=MODULE:NAME",
        help=argparse.SUPPRESS,
    )
    p.add_argument("--quiet", action="store_true", help="no progress display")
    from swarm_tools.hardware import add_hardware_arguments

    add_hardware_arguments(p)


def _add_bus_arguments(p: argparse.ArgumentParser) -> None:
    """``swarm run``'s arguments for the Zenoh bus: run name, routers, security."""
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
        "--secure",
        action="store_true",
        help="mutual TLS and per-robot access rules on the bus (fresh credentials per run; "
        "see `swarm secure`)",
    )
    p.add_argument(
        "--credentials",
        metavar="DIR",
        help="with --secure: the credentials `swarm secure` wrote there, not fresh ones",
    )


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
        except RecursionError:
            raise ScenarioError("--set", name, "value nested too deeply") from None
    return out


def method_override(args: argparse.Namespace) -> list[str]:
    """``--method M`` as the override ``method=M`` (recorded with the run's others)."""
    method = getattr(args, "method", None)
    return [f'method="{method}"'] if method else []


def load_for_cli(name: str, overrides: Sequence[str] = ()) -> Scenario:
    """Load a scenario for a command; ScenarioError carries the user message.
    Values that look like a mistake are warned about on stderr."""
    ov = parse_overrides(overrides)
    scenario = load_scenario(name, overrides=ov or None)
    for w in scenario.warnings:
        print(f"warning: {w}", file=sys.stderr)
    return scenario


class AgentProcesses:
    """The robot agents this launcher started; never leaves one behind."""

    def __init__(self) -> None:
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self._lock = threading.Lock()
        _LAUNCHED.append(self)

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

    def stop_all(self, own_exit: float = OWN_EXIT_GRACE, term_grace: float = TERM_GRACE
                 ) -> None:
        """Wait ``own_exit`` s for the agents to leave on the world's end, then SIGTERM
        (and SIGKILL after ``term_grace`` s) the rest."""
        with self._lock:
            procs = list(self.procs.values())
        # The world has announced the end: most agents are leaving on their own.
        deadline = time.monotonic() + own_exit
        for p in procs:
            try:
                p.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                break
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + term_grace
        for p in procs:
            try:
                p.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


_LAUNCHED: list[AgentProcesses] = []


def kill_agents() -> None:
    """SIGKILL every agent still running: the last act of a launcher that must leave now."""
    for group in _LAUNCHED:
        for proc in list(group.procs.values()):
            if proc.poll() is None:
                proc.kill()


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

    from robot_agent.zenoh_link import init_zenoh_log, make_config
    from world_server.server import StartupError, serve

    run = args.run_name or scenario.name
    specs = controllers_from_args(args.controller)
    agent_confs: dict[str, str] = {}
    secure_dir = None
    if args.secure:
        from swarm_tools import secure

        secure_dir, listen, router_conf, agent_confs = secure.local_run(
            run, scenario.robot_ids(), args.listen, free_tcp_port(), args.credentials)
        init_zenoh_log()
        conf = make_config("router", listen=[listen], config_file=str(router_conf))
        agent_eps = [listen.replace("0.0.0.0", "127.0.0.1")]
    elif args.connect:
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
                    agent_confs.get(r.id, args.zenoh_config),
                    specs.get(r.id) or specs.get(r.role),
                    logs / f"{r.id}.log",
                )

        try:
            summary = serve(scenario, session, run, options, on_ready=spawn_all)
        except StartupError as exc:
            raise StartupError(f"{exc} (agent logs: {logs})") from None
    finally:
        if options.should_stop():  # interrupted: the run must end within 2 s of the signal
            agents.stop_all(own_exit=0.0, term_grace=INTERRUPTED_TERM_GRACE)
        else:
            agents.stop_all()
        session.close()
        if secure_dir is not None:
            shutil.rmtree(secure_dir, ignore_errors=True)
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
        d = o["distance_to_goal"]
        far = "an unknown distance" if d is None else f"{d:.3f} m"
        print(f"  {o['id']}: {far} from the goal{esc}")
    d = summary["dropped_packets"]
    print(
        f"  robot-obstacle contacts: {summary['robot_obstacle_contacts']}   dropped packets: "
        f"{d['malformed']} malformed, {d['stale']} stale, {d['timeouts']} timeouts"
    )
    print(f"  trajectory_sha256: {summary['trajectory_sha256']}")
    worst, cpu = summary.get("worst_step_ms"), summary.get("worst_step_cpu_ms") or {}
    if worst:
        steps = ", ".join(f"{role} {_ms(ms)} ({_ms(cpu.get(role))} CPU)"
                          for role, ms in worst.items())
        print(f"  worst controller step (ms): {steps}; overruns: {summary.get('overruns', 0)}")
    from swarm_tools.hardware import print_links

    print_links(summary)
    if summary.get("record"):
        print(f"  record: {summary['record']}")
    if summary.get("plot"):
        print(f"  plot: {summary['plot']}")


def _ms(ms: float | None) -> str:
    return "-" if ms is None else f"{ms:.1f}"


def live_url(port: int) -> str:
    return f"ws://localhost:{port}"


def clock_of(args: argparse.Namespace) -> str:
    """The clock asked for; a live view is paced in real time unless one is given."""
    if args.clock:
        return str(args.clock)
    return "realtime" if getattr(args, "live", None) is not None else "lockstep"


def cmd_run(args: argparse.Namespace) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(levelname)s %(message)s")
    args.clock = clock_of(args)
    try:
        from swarm_tools.hardware import scenario_overrides

        scenario = load_for_cli(args.scenario, scenario_overrides(args) + args.set
                                + method_override(args))
        controllers_from_args(args.controller)
        from swarm_tools.secure import check_run_args

        check_run_args(args)
    except ScenarioError as exc:
        print(f"swarm run: {exc}", file=sys.stderr)
        return 2
    with StopOnSignal("swarm run", before_exit=kill_agents) as stop:
        return stop.leave_if_stopped(run_scenario(args, scenario, stop))


def run_scenario(args: argparse.Namespace, scenario: Scenario, stop: StopOnSignal) -> int:
    run_dir = None if args.no_record else run_dir_for(scenario, args.out)
    if run_dir is not None:
        run_dir.mkdir(parents=True, exist_ok=True)
    from swarm_tools.progress import RunProgress

    progress = RunProgress(scenario.max_time, [o.id for o in scenario.objects], quiet=args.quiet)
    sinks: list[Any] = []
    record = None
    summary: dict[str, Any] | None = None
    try:
        sinks, record = make_sinks(args, scenario, run_dir)
        announce_live(sinks, args.clock)
        options = LoopOptions(
            clock=args.clock, sinks=sinks, progress=progress, should_stop=stop.is_set,
            connected=progress.connected,
        )
        if args.hardware or args.mode == "processes":
            progress.starting(f"starting {len(scenario.robots)} robot processes")
        if args.hardware:
            from swarm_tools.hardware import run_hardware

            summary = run_hardware(scenario, args, options, (run_dir / "logs") if run_dir else None)
        elif args.mode == "inproc":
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
    summary["record"] = str(record) if record else None
    if record is not None and run_dir is not None:
        from swarm_tools.figures import default_name

        summary["plot"] = write_plot(record, default_name(record, "trajectories"))
    print_summary(summary, args.json)
    return 0 if summary["success"] else 1


def announce_live(sinks: Sequence[Any], clock: str) -> None:
    """Say where the live view is, before anything else can scroll it away."""
    from world_server.live import FoxgloveLive

    for s in sinks:
        if isinstance(s, FoxgloveLive) and s.port:
            layout = Path(__file__).resolve().parent.parent / "deploy" / "foxglove-layout.json"
            pace = "" if clock == "realtime" else (
                " (lockstep: the run may end before you connect; --clock realtime paces it)")
            print(f"live view: in Foxglove, Open connection, {live_url(s.port)}{pace}",
                  file=sys.stderr)
            if layout.exists():
                print(f"  layout: Layouts > Import from file > {layout}", file=sys.stderr)


def write_plot(record: Path, png: Path) -> str | None:
    from swarm_tools.plot import render
    from swarm_tools.record import read_record

    try:
        render(read_record(record), png)
    except Exception as exc:  # a picture must never cost the user the run's summary
        print(f"swarm run: could not draw {png}: {exc}", file=sys.stderr)
        return None
    return str(png)


"""``swarm run SCENARIO --hardware emulated-epuck|emulated-pipuck``: the world,
one robot emulator and one hardware gateway per robot, on the wall clock; and
``swarm serve-config SCENARIO``: the robots' configurations for real robots.

The world runs in realtime and publishes the tracker topic; each emulator is
its robot's body in the world and its firmware on a pty (e-puck, advanced
sercom) or a fake I2C bus (Pi-puck); each gateway is ``robot-agent
--hardware`` on that port, the same controller as in simulation. No gateway
subscribes to a sense key. The summary gains each robot's link statistics.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from robot_agent.hardware.calibration import load_calibration
from robot_agent.hardware.models import HARDWARE_MODEL
from world_server.loop import LoopOptions
from world_server.scenario import Scenario

KINDS = {"emulated-epuck": "epuck", "emulated-pipuck": "pipuck"}


def add_hardware_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--hardware", choices=sorted(KINDS),
                   help="run every robot as an emulated robot behind a hardware gateway "
                        "(realtime; docs/hardware.md)")
    p.add_argument("--tracker-noise", type=float, nargs=2, metavar=("XY", "THETA"),
                   default=None, help="tracker pose noise std, m and rad (default 0.001 0.01)")
    p.add_argument("--tracker-latency", type=float, default=None, metavar="S",
                   help="tracker latency, s (default 0.05)")
    p.add_argument("--emulator-arg", action="append", default=[], metavar="ARG",
                   help="pass ARG to every robot emulator (e.g. --emulator-arg=--latency=0.03)")
    p.add_argument("--gateway-arg", action="append", default=[], metavar="ARG",
                   help="pass ARG to every gateway (e.g. --gateway-arg=--tracker-timeout=0.5)")


def scenario_overrides(args: argparse.Namespace) -> list[str]:
    """``--set`` items a hardware run needs: the world's ring on the robot's sensor directions."""
    if not getattr(args, "hardware", None):
        return []
    cal = load_calibration(None, HARDWARE_MODEL[KINDS[args.hardware]])
    return [f"robot.sensor_angles_deg=[{', '.join(str(a) for a in cal.sensor_angles_deg)}]"]


class _Spawner:
    def __init__(self, agents: Any) -> None:
        self.agents = agents
        self.procs: dict[str, subprocess.Popen[bytes]] = {}

    def spawn(self, name: str, cmd: list[str], log: Path) -> None:
        with open(log, "ab") as out:
            self.procs[name] = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=out,
                                                stderr=out, start_new_session=True)
        # the launcher's own bookkeeping stops them all, whatever happens
        self.agents.procs[name] = self.procs[name]


def run_hardware(scenario: Scenario, args: argparse.Namespace, options: LoopOptions,
                 logs: Path | None) -> dict[str, Any]:
    import zenoh
    from swarm_tools.run import AgentProcesses, free_tcp_port

    from robot_agent import keys
    from robot_agent.zenoh_link import make_config
    from world_server.server import StartupError, serve
    kind = KINDS[args.hardware]
    run = args.run_name or scenario.name
    listen = args.listen or f"tcp/127.0.0.1:{free_tcp_port()}"
    conf = make_config("router", listen=[listen], config_file=args.zenoh_config)
    ep = listen.replace("0.0.0.0", "127.0.0.1")
    if logs is None:
        logs = Path(tempfile.mkdtemp(prefix=f"swarm-{scenario.name}-logs-"))
    logs.mkdir(parents=True, exist_ok=True)
    ports = Path(tempfile.mkdtemp(prefix="swarm-hw-"))
    options.clock = "realtime"
    agents = AgentProcesses()
    sp = _Spawner(agents)
    options.on_kill = agents.kill
    me = str(os.getpid())
    session = zenoh.open(conf)
    stats: dict[str, Any] = {}
    try:

        def spawn_all() -> None:
            for r in scenario.robots:
                port = ports / (f"{r.id}.tty" if kind == "epuck" else f"{r.id}.i2c")
                emu = [sys.executable, "-m", "robot_emulator.main", "--run", run, "--id", r.id,
                       "--hardware", kind, "--connect", ep, "--exit-with-parent", me,
                       "--seed", str(scenario.seed),
                       "--pty" if kind == "epuck" else "--i2c-socket", str(port),
                       *args.emulator_arg]
                sp.spawn(f"emu-{r.id}", emu, logs / f"emu-{r.id}.log")
                gw = [sys.executable, "-m", "robot_agent.main", "--run", run, "--id", r.id,
                      "--hardware", kind, "--connect", ep, "--exit-with-parent", me]
                gw += ["--port", str(port)] if kind == "epuck" else ["--i2c-bus", f"unix:{port}"]
                gw += args.gateway_arg
                sp.spawn(r.id, gw, logs / f"{r.id}.log")

        try:
            summary = serve(scenario, session, run, options, on_ready=spawn_all,
                            tracker=tracker_options(args))
        except StartupError as exc:
            raise StartupError(f"{exc} (logs: {logs})") from None
        for r in scenario.robots:
            for reply in session.get(keys.stats_key(run, r.id), timeout=2.0):
                if reply.ok is not None:
                    stats[r.id] = json.loads(reply.ok.payload.to_bytes())
    finally:
        # the controllers first: each stops its robot while the robot still listens
        gateways = AgentProcesses()
        gateways.procs = {n: p for n, p in sp.procs.items() if not n.startswith("emu-")}
        gateways.stop_all()
        agents.stop_all()
        session.close()
    summary.update(
        mode="processes", clock="realtime", hardware=args.hardware,
        processes=len(sp.procs),
        emulator_pids=[p.pid for n, p in sp.procs.items() if n.startswith("emu-")],
        agent_pids=[p.pid for n, p in sp.procs.items() if not n.startswith("emu-")],
        agent_exit_codes=agents.exit_codes(), logs=str(logs),
        links={rid: s.get("link", {}) | {"stops": s.get("stops")} for rid, s in stats.items()},
    )
    return summary


def tracker_options(args: argparse.Namespace) -> Any:
    from world_server.tracker import TrackerOptions

    opt = TrackerOptions()
    if args.tracker_noise is not None:
        opt = TrackerOptions(args.tracker_noise[0], args.tracker_noise[1], opt.latency)
    if args.tracker_latency is not None:
        opt = TrackerOptions(opt.noise_xy, opt.noise_theta, args.tracker_latency)
    return opt


def print_links(summary: dict[str, Any]) -> None:
    links = summary.get("links")
    if not links:
        return
    print(f"  links ({summary.get('hardware')}): requests timeouts resyncs checksum-errors "
          "skipped stops  sense-to-act p50/p99 ms")
    for rid, s in links.items():
        print(f"    {rid:>4}: {s.get('requests')} {s.get('timeouts')} {s.get('resyncs')} "
              f"{s.get('checksum_errors')} {s.get('skipped')} {s.get('stops')}  "
              f"{s.get('latency_ms_p50')}/{s.get('latency_ms_p99')}")


# ---------------------------------------------------------------- swarm serve-config


def register(sub: Any) -> None:
    p = sub.add_parser(
        "serve-config", help="answer real robots' gateways with their configuration",
        description="Serve every robot's AgentConfig of SCENARIO (the leader's map, the "
        "roster, the robot parameters) on the config queryable, as the world server does in "
        "simulation, for gateways on real robots. Runs until Ctrl-C. docs/hardware.md.")
    p.add_argument("scenario", help="a built-in scenario name or a path to a scenario TOML file")
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                   help="where the embedded router listens (default tcp/0.0.0.0:7447)")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="join an existing Zenoh router as a client instead")
    p.add_argument("--zenoh-config", metavar="FILE")
    p.add_argument("--run", dest="run_name", help="run name (default: the scenario's name)")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    p.set_defaults(func=cmd_serve_config)


def cmd_serve_config(args: argparse.Namespace) -> int:
    import threading

    import zenoh
    from swarm_tools.run import load_for_cli

    from robot_agent import keys
    from robot_agent.protocol import encode_config
    from robot_agent.zenoh_link import ZenohConfigError, install_stop_signals, make_config
    from world_server.agentconfig import agent_configs
    from world_server.scenario import ScenarioError

    try:
        scenario = load_for_cli(args.scenario, args.set)
        if args.connect:
            conf = make_config("client", connect=args.connect, config_file=args.zenoh_config)
        else:
            conf = make_config("router", listen=args.listen or ["tcp/0.0.0.0:7447"],
                               config_file=args.zenoh_config)
    except (ScenarioError, ZenohConfigError) as exc:
        print(f"swarm serve-config: {exc}", file=sys.stderr)
        return 2
    run = args.run_name or scenario.name
    data = {rid: encode_config(c) for rid, c in agent_configs(scenario, run).items()}
    served: dict[str, int] = {}
    lock = threading.Lock()

    def on_query(query: zenoh.Query) -> None:
        rid = keys.robot_id_of(str(query.key_expr)) or ""
        if rid not in data:
            query.reply_err(f"no robot {rid!r} in run {run!r}")
            return
        query.reply(query.key_expr, data[rid])
        with lock:
            served[rid] = served.get(rid, 0) + 1
            if served[rid] == 1:
                print(f"served {rid}'s configuration", file=sys.stderr)

    stop = install_stop_signals()
    with zenoh.open(conf) as session:
        q = session.declare_queryable(keys.all_configs(run), on_query)
        print(f"serving the configurations of {', '.join(data)} for run {run!r}; Ctrl-C to stop",
              file=sys.stderr)
        stop.wait()
        q.undeclare()
    return 0

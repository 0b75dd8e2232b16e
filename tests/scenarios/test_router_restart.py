"""The router restarted mid-run: the run never hangs, and a failure says why.

A separate ``swarm router``, the world and 16 agents as its clients on loopback.
The router is SIGKILLed at tick 20 and restarted on the same port a second later.
Today's outcome, measured: the world loses every robot's liveliness token with
the router, marks them lost and ends the run at once with the reason
``no_robot_left`` (exit status 1); it does not wait for the sessions to
reconnect. The test holds the contract: the world ends within 60 s of the kill (a 20 s run),
with a summary that is a success or names the reason.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import msgpack
import pytest

from robot_agent import keys
from tests.support.procs import REPO, TEST_CONTROLLERS, env, free_port, open_client, wait_for


def start_router(port: int, log: Path) -> subprocess.Popen[bytes]:
    with open(log, "ab") as f:
        return subprocess.Popen([sys.executable, "-m", "swarm_tools.cli", "router", "--listen",
                                 f"tcp/127.0.0.1:{port}"], stderr=f, cwd=REPO, env=env())


@pytest.mark.slow  # minutes of real-time processes: `pytest -m slow`
def test_a_router_restart_ends_or_continues_the_run_never_hangs(tmp_path: Path) -> None:
    run, port = "router-restart", free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    short = tmp_path / "short.toml"
    short.write_text((REPO / "world_server/scenarios/paper-one-obstacle.toml").read_text()
                     .replace("max_time = 600.0", "max_time = 20.0"))
    router = start_router(port, tmp_path / "router.log")
    wait_for(lambda: "listening" in (tmp_path / "router.log").read_text(), 60, "the router")
    world = subprocess.Popen(
        [sys.executable, "-m", "world_server.main", str(short), "--connect", endpoint,
         "--json", "--run", run],
        stdout=subprocess.PIPE, stderr=open(tmp_path / "world.log", "w"),  # noqa: SIM115
        text=True, cwd=REPO, env=env())
    ids = ["L", "P", *[f"G{i}" for i in range(1, 15)]]
    agents = [subprocess.Popen(
        [sys.executable, "-m", "robot_agent.main", "--run", run, "--id", rid, "--connect",
         endpoint, "--controller", f"{TEST_CONTROLLERS}:wander"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO, env=env())
        for rid in ids]
    session = open_client(port)
    try:
        ticks: list[int] = []
        sub = session.declare_subscriber(
            keys.state_key(run),
            lambda s: ticks.append(msgpack.unpackb(s.payload.to_bytes())["tick"]))
        wait_for(lambda: len(ticks) > 20, 120, "the run to tick")
        router.kill()
        router.wait()
        killed_at = time.monotonic()
        time.sleep(1.0)  # the router is down for a second: that is the experiment
        router = start_router(port, tmp_path / "router.log")
        out, _ = world.communicate(timeout=120)
        ended_after = time.monotonic() - killed_at
        sub.undeclare()
    finally:
        session.close()
        for p in (world, router, *agents):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in (world, router, *agents):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
    summary = json.loads(out.strip().splitlines()[-1])
    print(f"\nrouter killed at tick {ticks[-1] if ticks else '?'}; the world ended "
          f"{ended_after:.1f} s later: success={summary['success']}, reason={summary['reason']}, "
          f"{summary['ticks']} ticks")
    assert ended_after < 60
    assert summary["success"] or summary["reason"] in ("no_robot_left", "max_time")
    assert world.returncode == (0 if summary["success"] else 1)

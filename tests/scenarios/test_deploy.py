"""Runs through an existing router, and across hosts (network namespaces)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.procs import REPO, TEST_CONTROLLERS, WANDER, env, free_port, swarm


def test_swarm_run_through_an_existing_router_gives_the_inproc_trajectory() -> None:
    port = free_port()
    router = subprocess.Popen([sys.executable, "-m", "swarm_tools.cli", "router", "--listen",
                               f"tcp/127.0.0.1:{port}"], stderr=subprocess.PIPE, text=True,
                              cwd=REPO, env=env())
    try:
        assert router.stderr is not None and "listening" in router.stderr.readline()
        via = swarm("run", "paper-one-obstacle", *WANDER, "--set", "max_time=5", "--no-record",
                    "--json", "--quiet", "--run", "dep-router", "--connect",
                    f"tcp/127.0.0.1:{port}")
    finally:
        router.send_signal(signal.SIGINT)
        router.wait(timeout=20)
    assert router.returncode == 0
    inproc = swarm("run", "paper-one-obstacle", *WANDER, "--set", "max_time=5", "--no-record",
                   "--json", "--quiet", "--mode", "inproc")
    assert via["processes"] == 16
    assert via["trajectory_sha256"] == inproc["trajectory_sha256"]


def test_a_bad_zenoh_config_file_exits_2(tmp_path: Path) -> None:
    bad = tmp_path / "zenoh.json5"
    bad.write_text("{ mode: 'router', listen: { endpoints: [ 42 ] }")
    out = swarm("run", "paper-one-obstacle", "--zenoh-config", str(bad), "--no-record",
                check_json=False)
    assert out["_returncode"] == 2 and "Traceback" not in out["_stderr"]
    assert "zenoh" in out["_stderr"].lower()


def can_make_netns() -> bool:
    return os.geteuid() == 0 and shutil.which("ip") is not None and subprocess.run(
        ["ip", "netns", "list"], capture_output=True).returncode == 0


class Hosts:
    """Two hosts on one machine: network namespaces joined by a veth pair."""

    def __init__(self, tag: str) -> None:
        self.world, self.robots = f"sw{tag}w", f"sw{tag}r"
        self.world_ip, self.robots_ip = "10.231.7.1", "10.231.7.2"

    def sh(self, *cmd: str) -> None:
        subprocess.run(cmd, check=True, capture_output=True)

    def __enter__(self) -> Hosts:
        self.sh("ip", "netns", "add", self.world)
        self.sh("ip", "netns", "add", self.robots)
        a, b = f"{self.world[:10]}a", f"{self.robots[:10]}b"
        self.sh("ip", "link", "add", a, "type", "veth", "peer", "name", b)
        self.sh("ip", "link", "set", a, "netns", self.world)
        self.sh("ip", "link", "set", b, "netns", self.robots)
        for ns, dev, ip in ((self.world, a, self.world_ip), (self.robots, b, self.robots_ip)):
            self.sh("ip", "netns", "exec", ns, "ip", "addr", "add", f"{ip}/24", "dev", dev)
            self.sh("ip", "netns", "exec", ns, "ip", "link", "set", dev, "up")
            self.sh("ip", "netns", "exec", ns, "ip", "link", "set", "lo", "up")
        return self

    def __exit__(self, *exc: object) -> None:
        for ns in (self.world, self.robots):
            subprocess.run(["ip", "netns", "pids", ns], capture_output=True)
            subprocess.run(["ip", "netns", "delete", ns], capture_output=True)


@pytest.mark.skipif(not can_make_netns(), reason="needs root and ip netns")
def test_world_and_robots_on_two_hosts_give_the_inproc_trajectory() -> None:
    with Hosts(str(os.getpid() % 100000)) as hosts:
        endpoint = f"tcp/{hosts.world_ip}:7447"
        scenario = REPO / "world_server" / "scenarios" / "paper-one-obstacle.toml"
        short = Path(f"/tmp/two-hosts-{os.getpid()}.toml")
        short.write_text(scenario.read_text().replace("max_time = 600.0", "max_time = 5.0"))
        world = subprocess.Popen(
            ["ip", "netns", "exec", hosts.world, sys.executable, "-m", "world_server.main",
             str(short), "--listen", endpoint, "--json", "--run", "two-hosts"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO, env=env())
        ids = ["L", "P", *[f"G{i}" for i in range(1, 15)]]
        agents = [
            subprocess.Popen(
                ["ip", "netns", "exec", hosts.robots, sys.executable, "-m", "robot_agent.main",
                 "--run", "two-hosts", "--id", rid, "--connect", endpoint,
                 "--controller", f"{TEST_CONTROLLERS}:wander"],
                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=REPO, env=env())
            for rid in ids
        ]
        try:
            out, err = world.communicate(timeout=180)
        finally:
            for a in agents:
                a.send_signal(signal.SIGTERM)
            for a in agents:
                a.wait(timeout=20)
            short.unlink()
    assert out.strip(), err[-3000:]
    summary = json.loads(out.strip().splitlines()[-1])
    assert all(a.returncode == 0 for a in agents)
    assert summary["dropped_packets"]["timeouts"] == 0
    inproc = swarm("run", "paper-one-obstacle", *WANDER, "--set", "max_time=5", "--no-record",
                   "--json", "--quiet", "--mode", "inproc")
    assert summary["trajectory_sha256"] == inproc["trajectory_sha256"]

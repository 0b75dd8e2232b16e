"""The Compose services' very commands, run on network-namespace hosts instead of containers.

Where no container runtime is installed this stands in for ``podman-compose up``:
the router and the world on one host, the 16 agents on another, name resolution
of ``router`` as Compose gives it (``/etc/netns/<host>/hosts``), the router's own
health check polled before the others start. Secured, the credentials come from
``swarm secure``; the commands' ``/run/secrets`` (Compose's mount) is that directory.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from swarm_tools.compose import SECRETS, compose_yaml

from tests.scenarios.test_deploy import Hosts, can_make_netns
from tests.support.procs import REPO, env, swarm
from world_server.scenario import load_scenario

BIN = Path(sys.executable).parent


def command(svc: dict, creds: Path, runs: Path) -> list[str]:
    out = []
    for i, part in enumerate(svc["command"]):
        part = part.replace(SECRETS, str(creds)).replace("/runs/", f"{runs}/")
        out.append(str(BIN / part) if i == 0 else part)
    return out


@pytest.mark.slow
@pytest.mark.skipif(not can_make_netns(), reason="needs root and ip netns")
@pytest.mark.parametrize("secure", [False, True], ids=["plain", "secure"])
def test_the_compose_services_run_paper_one_obstacle_across_hosts(secure: bool,
                                                                  tmp_path: Path) -> None:
    sc = load_scenario("paper-one-obstacle")
    creds, runs = tmp_path / "secure", tmp_path / "runs"
    runs.mkdir()
    if secure:
        assert swarm("secure", "paper-one-obstacle", "--out", str(creds), "--cert-dir",
                     str(creds), check_json=False)["_returncode"] == 0
    services = yaml.safe_load(compose_yaml(sc.name, list(sc.robot_ids()), sc.name,
                                           "swarm-transport", secure))["services"]
    procs: list[subprocess.Popen[bytes]] = []
    with Hosts(str(os.getpid() % 100000)) as hosts:
        etc = [Path("/etc/netns") / ns for ns in (hosts.world, hosts.robots)]
        for d in etc:
            d.mkdir(parents=True, exist_ok=True)
            (d / "hosts").write_text(f"127.0.0.1 localhost\n{hosts.world_ip} router world\n")
        try:
            def on(ns: str, cmd: list[str], **kw: object) -> subprocess.Popen[bytes]:
                p = subprocess.Popen(["ip", "netns", "exec", ns, *cmd], cwd=REPO, env=env(),
                                     **kw)  # type: ignore[call-overload]
                procs.append(p)
                return p

            router_log = open(tmp_path / "router.log", "wb")  # noqa: SIM115
            on(hosts.world, command(services["router"], creds, runs), stderr=router_log)
            health = [sys.executable, *services["router"]["healthcheck"]["test"][2:]]
            deadline = time.monotonic() + 60
            while subprocess.run(["ip", "netns", "exec", hosts.world, *health],
                                 capture_output=True).returncode != 0:
                assert time.monotonic() < deadline, "the router never became healthy"
                time.sleep(0.5)
            world = on(hosts.world, command(services["world"], creds, runs),
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE)
            for rid in sc.robot_ids():
                on(hosts.robots, command(services[f"robot-{rid.lower()}"], creds, runs),
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            out, err = world.communicate(timeout=1800)
        finally:
            for p in procs:
                if p.poll() is None:
                    p.send_signal(signal.SIGTERM)
            for p in procs:
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
            for d in etc:
                shutil.rmtree(d, ignore_errors=True)
    assert out.strip(), err[-3000:]
    summary = json.loads(out.decode().strip().splitlines()[-1])
    assert summary["success"], summary["reason"]
    assert (runs / f"{sc.name}.mcap").stat().st_size > 0
    assert summary["trajectory_sha256"].startswith("0d938986")

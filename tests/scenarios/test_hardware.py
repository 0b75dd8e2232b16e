"""Hardware mode against the robot emulators: the real processes over Zenoh on loopback.

The short runs (a few seconds of the e-puck experiment) are in the default
suite; the whole experiment on each emulated robot is ``slow``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from tests.support.procs import REPO, env, swarm, wait_for

SCENARIO = "paper-epuck-experiment"


def proc_pids(module: str, parent: int | None = None, robot: str | None = None) -> list[int]:
    """Live processes running ``python -m module`` (of launcher ``parent``, robot ``robot``)."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / "cmdline").read_bytes().split(b"\0")
            stat = (d / "stat").read_text()
        except OSError:
            continue
        if stat.split(") ", 1)[-1].startswith("Z") or module.encode() not in cmd:
            continue
        if parent is not None and str(parent).encode() not in cmd:
            continue
        if robot is not None and robot.encode() not in cmd:
            continue
        out.append(int(d.name))
    return out


def check_links(s: dict[str, Any], kind: str) -> None:
    assert s["hardware"] == kind
    assert len(s["emulator_pids"]) == 8 and len(s["agent_pids"]) == 8
    assert sorted(s["links"]) == sorted(s["final_states"])
    for link in s["links"].values():
        assert link["requests"] > 10
        assert link["latency_ms_p50"] is not None


@pytest.mark.parametrize("kind", ["emulated-epuck", "emulated-pipuck"])
def test_a_few_seconds_on_emulated_robots(kind: str) -> None:
    s = swarm("run", SCENARIO, "--hardware", kind, "--set", "max_time=4", "--json",
              "--no-record", "--quiet", timeout=120)
    assert s["reason"] == "max_time", s["_stderr"][-2000:]
    assert s["robot_obstacle_contacts"] == 0
    check_links(s, kind)
    # SIGTERM at the end: every gateway stops its robot and exits 0, then every emulator
    assert set(s["agent_exit_codes"].values()) == {0}, s["agent_exit_codes"]


def launch(tmp_path: Path, max_time: float) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "swarm_tools.cli", "run", SCENARIO, "--hardware", "emulated-epuck",
         "--set", f"max_time={max_time}", "--json", "--quiet", "--out", str(tmp_path / "run")],
        cwd=REPO, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_alive(tmp_path: Path, robot: str) -> None:
    """Until the robot's controller has stepped: the world is ticking (tracker poses come)."""
    log = tmp_path / "run" / "logs" / f"{robot}.log"
    wait_for(lambda: log.exists() and " -> " in log.read_text(), 120,
             f"{robot}'s controller to step")


@pytest.mark.slow  # minutes of real-time processes: `pytest -m slow`
def test_an_emulator_killed_stops_its_gateway_and_the_run_goes_on(tmp_path: Path) -> None:
    launcher = launch(tmp_path, 10.0)
    try:
        wait_alive(tmp_path, "G6")
        (emu,) = proc_pids("robot_emulator.main", launcher.pid, "G6")
        os.kill(emu, signal.SIGKILL)
        out, err = launcher.communicate(timeout=120)
    finally:
        if launcher.poll() is None:
            launcher.kill()
    assert out.strip(), f"no summary; stderr:\n{err[-3000:]}"
    s = json.loads(out.strip().splitlines()[-1])
    assert s["reason"] == "max_time"  # the transport went on
    assert s["final_states"]["G6"] == "dead"
    assert s["agent_exit_codes"]["G6"] == 1
    log = (tmp_path / "run" / "logs" / "G6.log").read_text()
    assert "robot link lost" in log and "robot stopped" in log


@pytest.mark.slow  # minutes of real-time processes: `pytest -m slow`
def test_the_world_killed_its_gateways_stop_their_robots_and_exit(tmp_path: Path) -> None:
    launcher = launch(tmp_path, 60.0)
    try:
        wait_alive(tmp_path, "L")
        assert len(proc_pids("robot_agent.main", launcher.pid)) == 8
        time.sleep(1.0)
        launcher.kill()  # SIGKILL: the world (it runs in the launcher) and its router die
        launcher.wait()
        wait_for(lambda: not proc_pids("robot_agent.main", launcher.pid)
                 and not proc_pids("robot_emulator.main", launcher.pid), 60,
                 "every gateway and emulator to exit")
    finally:
        for pid in (proc_pids("robot_agent.main", launcher.pid)
                    + proc_pids("robot_emulator.main", launcher.pid)):
            os.kill(pid, signal.SIGKILL)
    for rid in ("L", "P", "G1"):
        log = (tmp_path / "run" / "logs" / f"{rid}.log").read_text()
        # whichever it notices first: the launcher gone, or its emulator (which left with it)
        assert "the launcher is gone; stopping the robot" in log or "robot link lost" in log
        assert "robot stopped" in log


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["emulated-epuck", "emulated-pipuck"])
def test_the_epuck_experiment_on_emulated_robots(kind: str) -> None:
    s = swarm("run", SCENARIO, "--hardware", kind, "--json", "--no-record", "--quiet",
              timeout=1200)
    assert s["success"], s["_stderr"][-3000:]
    assert not s["escaped"] and s["robot_obstacle_contacts"] == 0
    check_links(s, kind)

"""Helpers for scenario tests that run the real processes over Zenoh on loopback."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]
TEST_CONTROLLERS = str(REPO / "tests" / "support" / "controllers.py")
#: Drive every robot with the deterministic test controller (not the product).
WANDER = [f"--controller={role}={TEST_CONTROLLERS}:wander" for role in ("leader", "pusher",
                                                                        "guider")]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def swarm(*args: str, timeout: float = 300.0, check_json: bool = True) -> dict[str, Any]:
    """Run ``swarm`` as a user would; return the summary JSON (last stdout line)."""
    out = subprocess.run([sys.executable, "-m", "swarm_tools.cli", *args], capture_output=True,
                         text=True, timeout=timeout, cwd=REPO)
    if check_json:
        assert out.stdout.strip(), f"no summary; stderr:\n{out.stderr[-3000:]}"
        summary: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
        summary["_returncode"] = out.returncode
        summary["_stderr"] = out.stderr
        return summary
    return {"_returncode": out.returncode, "_stderr": out.stderr, "_stdout": out.stdout}


def agent_pids(run: str) -> list[int]:
    """PIDs of live robot-agent processes of run ``run`` (as `ps` would show them)."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / "cmdline").read_bytes().split(b"\0")
            stat = (d / "stat").read_text()
        except OSError:
            continue
        if stat.split(") ", 1)[-1].startswith("Z"):
            continue  # a zombie is gone, only not yet reaped
        if b"robot_agent.main" in cmd and run.encode() in cmd:
            pids.append(int(d.name))
    return pids


def wait_for(pred: Any, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return
        time.sleep(0.05)
    pytest.fail(f"timed out waiting for {what}")


def env() -> dict[str, str]:
    return {**os.environ, "PYTHONUNBUFFERED": "1"}


def open_client(port: int, timeout: float = 30.0) -> Any:
    """A Zenoh client session to a router that may still be starting."""
    import zenoh

    from robot_agent.zenoh_link import make_config

    deadline = time.monotonic() + timeout
    while True:
        try:
            return zenoh.open(make_config("client", connect=[f"tcp/127.0.0.1:{port}"]))
        except zenoh.ZError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)

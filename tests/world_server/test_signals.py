"""SIGINT and SIGTERM end a run within 2 s, even one stuck inside a tick."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.support.procs import REPO, TEST_CONTROLLERS, env, wait_for

#: The issue's bound: a signal ends any run within 2 s (plus the slack of a
#: loaded 2-core machine for the interpreter's own exit).
BOUND = 2.0 + 0.5


def start_stuck_run(tmp_path: Path, *args: str) -> tuple[subprocess.Popen[str], Path]:
    mark = tmp_path / "stuck"
    proc = subprocess.Popen(
        [sys.executable, "-m", "swarm_tools.cli", "run", "paper-one-obstacle", "--no-record",
         "--json", "--quiet", f"--controller=leader={TEST_CONTROLLERS}:stuck",
         f"--controller=pusher={TEST_CONTROLLERS}:wander",
         f"--controller=guider={TEST_CONTROLLERS}:wander", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
        env={**env(), "SWARM_TEST_STUCK_MARK": str(mark)})
    return proc, mark


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("mode", ["inproc", "processes"])
def test_a_signal_ends_a_run_stuck_inside_a_tick(tmp_path: Path, sig: signal.Signals,
                                                 mode: str) -> None:
    proc, mark = start_stuck_run(tmp_path, "--mode", mode)
    try:
        wait_for(mark.exists, 60, "the leader to enter its endless tick")
        t0 = time.monotonic()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert took < BOUND, f"took {took:.2f} s; stderr:\n{err[-2000:]}"
    assert "Traceback" not in err, err[-3000:]
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["reason"] == "interrupted" and proc.returncode == 1


def test_a_signal_ends_world_server_while_it_waits_for_robots() -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "world_server.main", "paper-one-obstacle", "--listen",
         "tcp/127.0.0.1:0", "--run", "sig-wait"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO, env=env())
    try:
        assert proc.stderr is not None
        while "waiting for" not in proc.stderr.readline():
            assert proc.poll() is None
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert took < BOUND, f"took {took:.2f} s"

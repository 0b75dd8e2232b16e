"""A world server and its 16 agents started by hand, as the README says: nobody signals them."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from tests.support.procs import REPO, env, free_port

IDS = ["L", "P", *[f"G{i}" for i in range(1, 15)]]
#: A safety net for a hung process on a loaded machine, not a measurement.
TIMEOUT = 600.0


def _agent(run: str, rid: str, endpoint: str, log: Path) -> subprocess.Popen[bytes]:
    with open(log, "wb") as f:  # a file, not a pipe nobody reads until the end
        return subprocess.Popen(
            [sys.executable, "-m", "robot_agent.main", "--run", run, "--id", rid,
             "--connect", endpoint],
            stdout=subprocess.DEVNULL, stderr=f, cwd=REPO, env=env())


def test_world_and_agents_started_by_hand_all_exit_when_the_world_ends(tmp_path: Path) -> None:
    run = f"byhand-{os.getpid()}"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    world = subprocess.Popen(
        [sys.executable, "-m", "world_server.main", "paper-one-obstacle", "--listen", endpoint,
         "--run", run, "--set", "max_time=3", "--quiet", "--startup-timeout", str(TIMEOUT)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO, env=env())
    procs: list[subprocess.Popen[bytes]] = []
    try:
        # A wrong id is refused at once, with the run's ids, while the world waits.
        wrong = _agent(run, "G15", endpoint, tmp_path / "G15.log")
        wrong.wait(timeout=TIMEOUT)
        wrong_err = (tmp_path / "G15.log").read_text()
        assert wrong.returncode == 2, wrong_err
        assert "no robot 'G15'" in wrong_err and "L, P, G1" in wrong_err and "G14" in wrong_err
        procs = [_agent(run, rid, endpoint, tmp_path / f"{rid}.log") for rid in IDS]
        out, err = world.communicate(timeout=TIMEOUT)
        last_lines = {}
        for rid, p in zip(IDS, procs, strict=True):
            p.wait(timeout=TIMEOUT)
            agent_err = (tmp_path / f"{rid}.log").read_text()
            assert p.returncode == 0, f"{rid}: {agent_err[-2000:]}"
            last_lines[rid] = agent_err.strip().splitlines()[-1]
    finally:
        for p in [world, *procs]:
            if p.poll() is None:  # only after a failure above
                p.kill()
                p.wait()
    assert "all 16 robots" in err and "L P G1" in err, err[-3000:]
    assert "FAILED (max_time) after 3.00 s" in out
    for rid, line in last_lines.items():
        # "the world of run ... ended (max_time)", or, had the end message been lost,
        # "the world server of run ... is gone" from its liveliness token.
        assert "exiting: the world" in line and run in line, (rid, line)

"""A robot host's link cut for 3 s in a realtime run (network-namespace hosts).

The world (its router embedded) on one host, the 16 agents on another. A watcher
on the world's host follows the run's state; at tick 30 the robots' link goes
down for 3 s, then up; the watcher tells the world's tick once it is down.
From the record: every cut-off robot stops (the firmware
watchdog the world models in realtime: zero command after 5 silent periods)
within 6 periods of the cut, the world counts the missed acts, and after the
link returns every robot is heard (drives) again. The figures are printed.

Lockstep under a cut: the world waits ``ACT_TIMEOUT`` (2 s) per tick for the
silent robots, so a 3 s cut costs about two ticks of 2 s, never a hang (the
Zenoh lease, 10 s, outlives the cut; a longer one loses the robots' liveliness
and the world marks them dead, ``lost``).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from swarm_tools.record import read_record

from tests.scenarios.test_deploy import Hosts, can_make_netns
from tests.support.procs import REPO, TEST_CONTROLLERS, env

WATCHER = """
import sys, msgpack, zenoh
from robot_agent import keys
from robot_agent.zenoh_link import make_config, open_session
s = open_session(make_config("client", connect=[sys.argv[1]]), timeout=60.0)
last = [-1]
def on(sample):
    t = msgpack.unpackb(sample.payload.to_bytes())["tick"]
    if last[0] < 30 <= t:
        print("cut", t, flush=True)
    last[0] = t
sub = s.declare_subscriber(keys.state_key(sys.argv[2]), on)
for line in sys.stdin:
    print("at", last[0], flush=True)
"""


@pytest.mark.slow  # minutes of real-time processes: `pytest -m slow`
@pytest.mark.skipif(not can_make_netns(), reason="needs root and ip netns")
def test_a_3_s_cut_stops_the_robots_and_they_are_heard_again(tmp_path: Path) -> None:
    # A 0.2 s period: realtime on a loaded 2-core test machine still gives every
    # agent its turn, so the only silence is the cut's.
    run, cut_s, dt = "partition", 3.0, 0.2
    scenario = tmp_path / "partition.toml"
    scenario.write_text((REPO / "world_server/scenarios/paper-one-obstacle.toml").read_text()
                        .replace("[world]\n", f"[world]\ndt = {dt}\n"))
    with Hosts(str(os.getpid() % 100000 + 1)) as hosts:
        endpoint = f"tcp/{hosts.world_ip}:7447"
        record = tmp_path / "record.mcap"
        world = subprocess.Popen(
            ["ip", "netns", "exec", hosts.world, sys.executable, "-m", "world_server.main",
             str(scenario), "--listen", endpoint, "--json", "--run", run,
             "--clock", "realtime", "--record", str(record)],
            stdout=subprocess.PIPE, stderr=open(tmp_path / "world.log", "w"),  # noqa: SIM115
            text=True, cwd=REPO, env=env())
        ids = ["L", "P", *[f"G{i}" for i in range(1, 15)]]
        agents = [
            subprocess.Popen(
                ["ip", "netns", "exec", hosts.robots, sys.executable, "-m", "robot_agent.main",
                 "--run", run, "--id", rid, "--connect", endpoint,
                 "--controller", f"{TEST_CONTROLLERS}:wander"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO, env=env())
            for rid in ids
        ]
        watcher = subprocess.Popen(
            ["ip", "netns", "exec", hosts.world, sys.executable, "-c", WATCHER, endpoint, run],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=REPO, env=env())
        dev = f"{hosts.robots[:10]}b"
        try:
            assert watcher.stdout is not None and watcher.stdin is not None
            line = watcher.stdout.readline()
            assert line.startswith("cut"), line
            subprocess.run(["ip", "netns", "exec", hosts.robots, "ip", "link", "set", dev,
                            "down"], check=True)
            watcher.stdin.write("down\n")  # the tick the world is at once the link is down
            watcher.stdin.flush()
            cut_tick = int(watcher.stdout.readline().split()[1])
            time.sleep(cut_s)  # the cut itself: its length is the experiment
            subprocess.run(["ip", "netns", "exec", hosts.robots, "ip", "link", "set", dev,
                            "up"], check=True)
            watcher.stdin.write("up\n")
            watcher.stdin.flush()
            up_tick = int(watcher.stdout.readline().split()[1])
            time.sleep(5.0)  # let the run go on after the link is back
            world.send_signal(signal.SIGINT)
            out, _ = world.communicate(timeout=60)
        finally:
            for p in (watcher, world, *agents):
                if p.poll() is None:
                    p.send_signal(signal.SIGTERM)
            for p in (watcher, world, *agents):
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
    summary = json.loads(out.strip().splitlines()[-1])
    rec = read_record(record)
    missed = summary["dropped_packets"]["timeouts"]
    # The world's events: when its model of each robot's firmware watchdog stopped
    # it (5 silent periods), and when the robot was heard again.
    stops = {e.fields["robot"]: e.fields["tick"] for e in rec.events
             if e.kind == "watchdog" and cut_tick - 5 <= e.fields["tick"] <= up_tick}
    heard = {e.fields["robot"]: e.fields["tick"] for e in rec.events
             if e.kind == "heard" and e.fields["tick"] >= up_tick - 5}
    assert set(stops) == set(ids) and set(heard) == set(ids), (stops, heard)
    stop_periods = max(stops.values()) - cut_tick
    recover_s = (max(heard.values()) - up_tick) * dt
    speeds = np.abs(rec.commands[:, :, 0]) + np.abs(rec.commands[:, :, 1])
    rest = next(t for t, row in zip(rec.ticks, speeds, strict=True)
                if t > cut_tick and not row.any())
    print(f"\ncut at tick {cut_tick}: every robot stopped by its watchdog within "
          f"{stop_periods} periods ({stop_periods * dt:.2f} s), all at rest at tick {rest}; "
          f"{missed} missed acts in the run; link up at tick {up_tick}, every robot heard "
          f"again within {recover_s:.2f} s")
    assert stop_periods <= 6
    assert missed >= 16 * (cut_s / dt - 1)
    assert recover_s < 5.0

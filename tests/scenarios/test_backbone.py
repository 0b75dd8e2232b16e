"""The backbone end to end: real agent processes over real Zenoh on loopback.

Robots are driven by the deterministic test controller of tests/support, so
these tests pin the loop, the transport and the launcher, not the transport
strategy (tests/scenarios/test_transport.py does that).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import msgpack

from robot_agent import keys
from tests.support.procs import (
    REPO,
    WANDER,
    agent_pids,
    env,
    free_port,
    open_client,
    swarm,
    wait_for,
)

SHORT = ["--set", "max_time=8", "--no-record", "--json", "--quiet"]


def test_processes_lockstep_gives_the_inproc_trajectory_to_the_bit() -> None:
    proc = swarm("run", "paper-one-obstacle", *SHORT, *WANDER, "--run", "bb-det")
    inproc = swarm("run", "paper-one-obstacle", *SHORT, *WANDER, "--mode", "inproc")
    again = swarm("run", "paper-one-obstacle", *SHORT, *WANDER, "--mode", "inproc")
    assert proc["processes"] == 16 and len(set(proc["agent_pids"])) == 16
    assert inproc["processes"] == 0
    assert proc["ticks"] == inproc["ticks"] == 160
    assert proc["dropped_packets"] == {"malformed": 0, "stale": 0, "timeouts": 0}
    assert proc["trajectory_sha256"] == inproc["trajectory_sha256"] == again["trajectory_sha256"]
    assert proc["_returncode"] == 1 and proc["reason"] == "max_time"  # wandering never succeeds
    for summary in (proc, inproc):
        assert_summary_schema(summary)
    assert (proc["mode"], proc["clock"], inproc["mode"]) == ("processes", "lockstep", "inproc")


#: The summary of `swarm run --json`, as the backbone issue specifies it.
SCHEMA = {"scenario": str, "success": bool, "reason": str, "mode": str, "clock": str,
          "robots": int, "processes": int, "sim_time_s": float, "wall_time_s": float,
          "ticks": int, "objects": list, "escaped": bool, "robot_obstacle_contacts": int,
          "dropped_packets": dict, "trajectory_sha256": str, "record": (str, type(None))}


def assert_summary_schema(summary: dict[str, object]) -> None:
    for key, kind in SCHEMA.items():
        assert isinstance(summary[key], kind), (key, summary[key])  # type: ignore[arg-type]
    assert summary["robots"] == 16
    for obj in summary["objects"]:  # type: ignore[attr-defined]
        assert set(obj) == {"id", "distance_to_goal", "escaped"}
    assert set(summary["dropped_packets"]) == {"malformed", "stale", "timeouts"}  # type: ignore[arg-type]
    assert len(summary["trajectory_sha256"]) == 64  # type: ignore[arg-type]


def test_a_kill_fault_really_kills_the_process_and_keeps_the_run_deterministic() -> None:
    kill = ["--set", 'faults.kill=[{robot = "G5", at = 2.0}]']
    proc = swarm("run", "paper-one-obstacle", *SHORT, *WANDER, *kill, "--run", "bb-kill")
    inproc = swarm("run", "paper-one-obstacle", *SHORT, *WANDER, *kill, "--mode", "inproc")
    assert proc["agent_exit_codes"]["G5"] == -signal.SIGKILL
    assert all(code == 0 for rid, code in proc["agent_exit_codes"].items() if rid != "G5")
    assert proc["final_states"]["G5"] == "dead"
    assert proc["trajectory_sha256"] == inproc["trajectory_sha256"]
    assert proc["dropped_packets"]["timeouts"] == 0


def test_garbage_and_hostile_packets_are_dropped_counted_and_harmless() -> None:
    port = free_port()
    run = "bb-hostile"
    cmd = [sys.executable, "-m", "swarm_tools.cli", "run", "paper-one-obstacle", *WANDER,
           "--set", "max_time=20", "--no-record", "--json", "--quiet", "--run", run,
           "--listen", f"tcp/127.0.0.1:{port}"]
    launcher = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                cwd=REPO, env=env())
    session = open_client(port)
    try:
        wait_for(lambda: len(agent_pids(run)) == 16, 60, "16 agents")
        ticks: list[int] = []
        state_sub = session.declare_subscriber(
            keys.state_key(run),
            lambda s: ticks.append(msgpack.unpackb(s.payload.to_bytes())["tick"]))
        wait_for(lambda: len(ticks) > 5, 60, "the run to tick")
        good_act = {"ver": 1, "id": "G1", "tick": 0, "v": 0.2, "omega": 0.0, "outbox": [],
                    "state": "x"}
        hostile_acts = [
            b"\xc1\xc1\xc1 garbage",
            msgpack.packb({**good_act, "ver": 99}),
            msgpack.packb({**good_act, "v": float("nan")}),
            msgpack.packb({k: v for k, v in good_act.items() if k != "omega"}),
            msgpack.packb({**good_act, "id": "G2"}),  # spoofs G2 on G1's key
            msgpack.packb(good_act),  # tick 0 long past: stale
        ]
        for data in hostile_acts:
            session.put(keys.act_key(run, "G1"), data)
        session.put(keys.act_key(run, "ZZ9"), msgpack.packb({**good_act, "id": "ZZ9"}))
        good_sense = {"ver": 1, "tick": 0, "time": 0.0, "ranges": [0.1] * 24, "nbrs": [],
                      "heading": 0.0, "odom": [0.0, 0.0], "inbox": [], "pose": None}
        hostile_senses = [
            b"\x00\x01 not msgpack",
            msgpack.packb({**good_sense, "ver": 2}),
            msgpack.packb({**good_sense, "ranges": [float("inf")] * 24}),
            msgpack.packb(good_sense),  # tick 0: stale for a robot already past it
            msgpack.packb({**good_sense, "tick": 10**9}),  # far future: refused
        ]
        for data in hostile_senses:
            session.put(keys.sense_key(run, "G2"), data)
        time.sleep(0.5)  # let the agents see them while the run goes on
        replies = list(session.get(keys.robot_prefix(run, "G2") + "/stats", timeout=5.0))
        stats = [r.ok.payload.to_string() for r in replies if r.ok is not None]
        state_sub.undeclare()
    finally:
        session.close()
    out, err = launcher.communicate(timeout=120)
    summary = json.loads(out.strip().splitlines()[-1])
    assert launcher.returncode == 1 and summary["reason"] == "max_time", err[-2000:]
    assert summary["ticks"] == 400
    assert summary["dropped_packets"]["malformed"] >= 6
    assert summary["dropped_packets"]["stale"] >= 1
    assert summary["dropped_packets"]["timeouts"] == 0
    assert len(stats) == 1
    agent_drops = json.loads(stats[0])["drops"]
    assert agent_drops.get("malformed", 0) >= 1 and agent_drops.get("version", 0) >= 1
    assert agent_drops.get("nonfinite", 0) >= 1 and agent_drops.get("stale", 0) >= 2
    clean = swarm("run", "paper-one-obstacle", *WANDER, "--set", "max_time=20", "--no-record",
                  "--json", "--quiet", "--mode", "inproc")
    assert summary["trajectory_sha256"] == clean["trajectory_sha256"]


def test_ctrl_c_stops_the_run_and_leaves_no_process_behind() -> None:
    run = "bb-ctrlc"
    launcher = subprocess.Popen(
        [sys.executable, "-m", "swarm_tools.cli", "run", "paper-one-obstacle", *WANDER,
         "--set", "max_time=100000", "--no-record", "--json", "--quiet", "--run", run],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO, env=env())
    wait_for(lambda: len(agent_pids(run)) == 16, 60, "16 agents")
    time.sleep(1.0)
    launcher.send_signal(signal.SIGINT)
    out, err = launcher.communicate(timeout=30)
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["reason"] == "interrupted" and launcher.returncode == 1
    assert agent_pids(run) == []


def test_agents_exit_when_the_launcher_is_killed() -> None:
    run = "bb-orphans"
    launcher = subprocess.Popen(
        [sys.executable, "-m", "swarm_tools.cli", "run", "paper-one-obstacle", *WANDER,
         "--set", "max_time=100000", "--no-record", "--quiet", "--run", run],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO, env=env())
    wait_for(lambda: len(agent_pids(run)) == 16, 60, "16 agents")
    launcher.kill()
    launcher.wait()
    wait_for(lambda: agent_pids(run) == [], 20, "the orphaned agents to exit")

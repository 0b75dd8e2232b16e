"""Records of real runs: exact read-back, survival of a SIGKILLed world, the live view."""

from __future__ import annotations

import asyncio
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import websockets
from swarm_tools.record import read_record, recompute_hash

from tests.support.procs import REPO, WANDER, agent_pids, env, free_port, swarm, wait_for


def test_a_processes_run_writes_a_record_that_reads_back_to_its_exact_hash(
    tmp_path: Path,
) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "swarm_tools.cli", "run", "paper-one-obstacle", *WANDER,
         "--set", "max_time=10", "--json", "--quiet", "--run", "rec-exact"],
        capture_output=True, text=True, cwd=tmp_path, timeout=300, env=env())
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    record = Path(tmp_path / summary["record"])
    assert record.parent.parent == tmp_path / "runs"
    assert record.parent.name.startswith("paper-one-obstacle-")
    assert Path(tmp_path / summary["plot"]).stat().st_size > 10_000
    assert Path(summary["plot"]).name == "record-trajectories.png"  # as `swarm plot` names it
    rec = read_record(record)
    assert rec.damage is None and len(rec.ticks) == summary["ticks"] == 200
    assert recompute_hash(rec) == summary["trajectory_sha256"]
    assert rec.summary is not None and rec.summary["trajectory_sha256"] == summary[
        "trajectory_sha256"]


def test_a_record_survives_kill_9_of_the_world_server(tmp_path: Path) -> None:
    run = "rec-kill9"
    launcher = subprocess.Popen(
        [sys.executable, "-m", "swarm_tools.cli", "run", "paper-one-obstacle", *WANDER,
         "--set", "max_time=100000", "--quiet", "--run", run, "--out", str(tmp_path)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO, env=env())
    record = tmp_path / "record.mcap"
    wait_for(lambda: record.exists() and record.stat().st_size > 400_000, 120,
             "a few chunks of record")
    launcher.send_signal(signal.SIGKILL)
    launcher.wait()
    rec = read_record(record)
    assert rec.summary is None and rec.damage is not None
    assert len(rec.ticks) > 20
    assert list(rec.ticks) == list(range(len(rec.ticks)))
    inspect = subprocess.run([sys.executable, "-m", "swarm_tools.cli", "inspect", str(record)],
                             capture_output=True, text=True, timeout=60)
    assert inspect.returncode == 1
    assert f"{len(rec.ticks)} ticks" in inspect.stdout + inspect.stderr
    wait_for(lambda: agent_pids(run) == [], 20, "the agents of the killed world to exit")


async def first_scene_message(port: int, timeout: float) -> bytes:
    deadline = time.monotonic() + timeout
    while True:
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}",
                                          subprotocols=["foxglove.sdk.v1"])  # type: ignore[list-item]
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.2)
    async with ws:
        channels: dict[str, int] = {}
        while "/scene" not in channels:
            body = json.loads(await asyncio.wait_for(ws.recv(), timeout))
            if body.get("op") == "advertise":
                channels.update({c["topic"]: c["id"] for c in body["channels"]})
        await ws.send(json.dumps({"op": "subscribe",
                                  "subscriptions": [{"id": 1, "channelId": channels["/scene"]}]}))
        while True:
            msg = await asyncio.wait_for(ws.recv(), timeout)
            if isinstance(msg, bytes) and msg[0] == 0x01:
                return msg


def test_swarm_run_live_streams_the_scene_to_a_websocket_client(tmp_path: Path) -> None:
    port = free_port()
    launcher = subprocess.Popen(
        [sys.executable, "-m", "swarm_tools.cli", "run", "paper-one-obstacle", *WANDER,
         "--set", "max_time=100000", "--quiet", "--no-record", "--run", "rec-live",
         "--live", str(port), "--clock", "realtime"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=REPO, env=env())
    try:
        msg = asyncio.run(first_scene_message(port, 60.0))
        assert b"robot/L" in msg  # the leader's entity in a foxglove.SceneUpdate
    finally:
        launcher.send_signal(signal.SIGINT)
        launcher.communicate(timeout=30)
    assert launcher.returncode == 1  # interrupted


def test_realtime_clock_paces_the_world_and_matches_lockstep_when_nobody_is_late() -> None:
    rt = swarm("run", "paper-one-obstacle", *WANDER, "--set", "max_time=4", "--no-record",
               "--json", "--quiet", "--clock", "realtime", "--run", "rec-rt")
    assert rt["clock"] == "realtime" and rt["ticks"] == 80
    assert rt["wall_time_s"] >= 0.9 * 4.0  # never faster than the wall clock
    if rt["dropped_packets"]["timeouts"] == 0:
        lock = swarm("run", "paper-one-obstacle", *WANDER, "--set", "max_time=4", "--no-record",
                     "--json", "--quiet", "--mode", "inproc")
        assert rt["trajectory_sha256"] == lock["trajectory_sha256"]

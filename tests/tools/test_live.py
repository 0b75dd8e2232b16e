"""Live streaming: the Foxglove WebSocket sink with a real client, and swarm replay over Zenoh."""

from __future__ import annotations

import asyncio
import json
import socket
import struct
import threading

import pytest
import websockets
from swarm_tools.cli import main as swarm
from swarm_tools.record import demo_run, read_record, write_demo_record

from robot_agent import keys
from world_server import monitor
from world_server.live import FoxgloveLive

#: What foxglove-sdk 0.30 speaks; it refuses the older foxglove.websocket.v1.
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
#: Binary opcode of a server "message data" frame (Foxglove WebSocket protocol).
MESSAGE_DATA = 0x01
#: Upper bound for anything awaited below; a safety net, not a measurement.
TIMEOUT = 20.0


@pytest.fixture(scope="module")
def run():
    return demo_run(cycles=1)


async def _client(live: FoxgloveLive, run) -> tuple[dict, bytes]:
    uri = f"ws://127.0.0.1:{live.port}"
    async with websockets.connect(uri, subprotocols=SUBPROTOCOLS) as ws:  # type: ignore[arg-type]
        channels: dict[str, dict] = {}
        while "/scene" not in channels:
            msg = await asyncio.wait_for(ws.recv(), TIMEOUT)
            if isinstance(msg, str):
                body = json.loads(msg)
                if body.get("op") == "advertise":
                    channels.update({c["topic"]: c for c in body["channels"]})
        scene = channels["/scene"]
        await ws.send(
            json.dumps({"op": "subscribe", "subscriptions": [{"id": 42, "channelId": scene["id"]}]})
        )
        # Keep ticking until the subscription takes effect and a message arrives.
        for f in run.frames:
            live.tick(f)
            try:
                msg = await asyncio.wait_for(ws.recv(), 0.05)
            except TimeoutError:
                continue
            if isinstance(msg, bytes) and msg[0] == MESSAGE_DATA:
                return scene, msg
        msg = await asyncio.wait_for(ws.recv(), TIMEOUT)
        assert isinstance(msg, bytes)
        return scene, msg


def test_foxglove_client_gets_the_scene(run):
    live = FoxgloveLive(port=0, rate_hz=0)  # no throttle: every tick goes out
    live.start(run.scenario_text, run.name, run.robot_ids, run.roles, run.object_ids)
    try:
        assert live.port
        scene, msg = asyncio.run(_client(live, run))
    finally:
        live.close(run.summary)
    assert scene["schemaName"] == "foxglove.SceneUpdate"
    assert scene["encoding"] == "protobuf"
    opcode, sub_id, log_time = struct.unpack_from("<BIQ", msg)
    assert (opcode, sub_id) == (MESSAGE_DATA, 42)
    payload = msg[13:]
    assert len(payload) > 500  # arena, goal, 12 robots, 2 objects
    assert b"robot/L" in payload and b"object/O1" in payload
    assert log_time == round(run.frames[0].time * 1e9) or log_time > 0


def test_throttle_keeps_the_latest_tick(run):
    class Clock:
        t = 0.0

        def __call__(self) -> float:
            return self.t

    clock = Clock()
    live = FoxgloveLive(port=0, rate_hz=20.0, clock=clock)
    live.start(run.scenario_text, run.name, run.robot_ids, run.roles, run.object_ids)
    try:
        for k, f in enumerate(run.frames[:11]):  # 11 ticks, 10 ms of wall time apart
            clock.t = k / 100
            live.tick(f)
        assert live.sent == 3  # at 0, 50 and 100 ms
        live.tick(run.frames[11])
    finally:
        live.close({})
    assert live.sent == 4  # the held-back last tick went out at close


def test_a_busy_port_does_not_break_the_run(run):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        live = FoxgloveLive(port=s.getsockname()[1])
        live.start(run.scenario_text, run.name, run.robot_ids, run.roles, run.object_ids)
        live.tick(run.frames[0])  # logs, never raises
        live.event(1.0, "kill", {"robot": "G1"})
        live.close({})
    assert live.sent == 0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_replay_republishes_the_record_on_zenoh(tmp_path):
    import zenoh

    from robot_agent.zenoh_link import make_config

    path = tmp_path / "rec.mcap"
    write_demo_record(path, cycles=1, kill=None)
    record = read_record(path)
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    states: list[bytes] = []
    events: list[bytes] = []
    done = threading.Event()

    def on_state(sample: zenoh.Sample) -> None:
        states.append(sample.payload.to_bytes())
        if len(states) == record.n_ticks:
            done.set()

    run_name = "replay-test"
    with zenoh.open(make_config("peer", listen=[endpoint])) as session:
        sub_s = session.declare_subscriber(keys.state_key(run_name), on_state)
        sub_e = session.declare_subscriber(
            keys.event_key(run_name), lambda s: events.append(s.payload.to_bytes())
        )
        code = swarm(
            [
                "replay",
                str(path),
                "--speed",
                "1000",
                "--run",
                run_name,
                "--connect",
                endpoint,
                "--wait",
                str(TIMEOUT),
            ]
        )
        assert code == 0
        assert done.wait(TIMEOUT)
        sub_s.undeclare()
        sub_e.undeclare()

    got = [monitor.decode_state(b) for b in states]
    assert [f.tick for f in got] == [int(t) for t in record.ticks]
    for k, f in enumerate(got):
        assert f.robot_poses.tobytes() == record.robot_poses[k].tobytes()
        assert f.object_poses.tobytes() == record.object_poses[k].tobytes()
        assert f.states == record.states[k]
    kinds = [monitor.decode_event(b).kind for b in events]
    assert len(kinds) == len(record.events) and kinds[-1] == "success"


def test_replay_refuses_bad_input(tmp_path, capsys):
    assert swarm(["replay", str(tmp_path / "none.mcap")]) == 2
    assert "no such file" in capsys.readouterr().err
    path = tmp_path / "rec.mcap"
    write_demo_record(path, cycles=1)
    assert swarm(["replay", str(path), "--speed", "0"]) == 2
    assert swarm(["replay", str(path), "--run", "bad/name"]) == 2
    assert "run name" in capsys.readouterr().err


async def _watch(port: int, topics: set[str]) -> dict[str, int]:
    """Connect as soon as the server is up; count the messages per topic until it closes."""
    uri = f"ws://127.0.0.1:{port}"
    deadline = asyncio.get_running_loop().time() + 120.0
    while True:
        try:
            ws = await websockets.connect(uri, subprotocols=SUBPROTOCOLS)  # type: ignore[arg-type]
            break
        except OSError:
            if asyncio.get_running_loop().time() > deadline:
                raise
            await asyncio.sleep(0.1)
    counts = dict.fromkeys(topics, 0)
    by_sub: dict[int, str] = {}
    try:
        async with ws:
            while True:
                try:
                    msg = await asyncio.wait_for(ws.recv(), TIMEOUT)
                except (websockets.ConnectionClosed, TimeoutError):
                    return counts
                if isinstance(msg, str):
                    body = json.loads(msg)
                    if body.get("op") == "advertise":
                        subs = [c for c in body["channels"] if c["topic"] in topics]
                        for k, c in enumerate(subs, start=len(by_sub) + 1):
                            by_sub[k] = c["topic"]
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": k, "channelId": c["id"]}
                            for k, c in enumerate(subs, start=len(by_sub) - len(subs) + 1)]}))
                elif msg[0] == MESSAGE_DATA:
                    _, sub_id = struct.unpack_from("<BI", msg)
                    counts[by_sub[sub_id]] += 1
    finally:
        pass


def test_swarm_run_live_prints_its_url_is_paced_and_streams_scene_tf_and_log():
    import subprocess
    import sys

    from tests.support.procs import REPO

    port = _free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "swarm_tools.cli", "run", "paper-one-obstacle", "--mode", "inproc",
         "--live", str(port), "--set", "max_time=4", "--no-record", "--json", "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO)
    try:
        counts = asyncio.run(_watch(port, {"/scene", "/tf", "/log"}))
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert f"ws://localhost:{port}" in err
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["clock"] == "realtime"  # --live paces the run for a person to watch
    assert summary["wall_time_s"] >= 0.9 * summary["sim_time_s"]
    assert counts["/scene"] > 0 and counts["/tf"] > 0 and counts["/log"] > 0, counts


def test_the_foxglove_layout_shows_only_topics_the_live_view_sends(run):
    from pathlib import Path

    from world_server.live import TOPIC_STATUS
    from world_server.recorder import TOPIC_LOG, TOPIC_SCENE

    layout = json.loads((Path(__file__).parents[2] / "deploy" / "foxglove-layout.json")
                        .read_text())
    panels = layout["configById"]
    assert {p.split("!")[0] for p in panels} >= {"3D", "Log", "Plot", "StateTransitions"}
    assert TOPIC_SCENE in panels["3D!scene"]["topics"]
    assert panels["Log!log"]["topicToRender"] == TOPIC_LOG
    paths = [p["value"] for k in ("Plot!distance", "StateTransitions!fsm")
             for p in panels[k]["paths"]]
    assert paths and all(p.startswith(TOPIC_STATUS + ".") for p in paths)
    # and the live view's status message has those fields
    live = FoxgloveLive(port=0, rate_hz=0)
    live.start(run.scenario_text, run.name, run.robot_ids, run.roles, run.object_ids)
    try:
        status = live._status(run.frames[-1])
    finally:
        live.close({})
    assert set(status["state"]) == set(run.robot_ids)
    assert set(status["distance_to_goal"]) == set(run.object_ids)


def test_replay_says_where_it_publishes_and_warns_when_nobody_listens(tmp_path, capsys):
    path = tmp_path / "rec.mcap"
    write_demo_record(path, cycles=1, kill=None)
    assert swarm(["replay", str(path), "--speed", "1000", "--run", "nobody-listens"]) == 0
    err = capsys.readouterr().err
    assert "publishing swarm/nobody-listens/state" in err and "swarm/nobody-listens/event" in err
    assert "warning: nothing subscribes to swarm/nobody-listens/state" in err
    assert "--connect" in err

"""The run record: exact round trip, crash tolerance (a real SIGKILL), inspect's verdicts."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from swarm_tools.cli import main as swarm
from swarm_tools.record import (
    DEMO_SCENARIO,
    RecordError,
    demo_run,
    feed,
    read_record,
    recompute_hash,
)

from world_server import monitor
from world_server.recorder import McapRecorder
from world_server.sink import TickFrame
from world_server.trajhash import TrajectoryHash


def _hash(frames: list[TickFrame] | tuple[TickFrame, ...]) -> str:
    h = TrajectoryHash()
    for f in frames:
        h.update(f.robot_poses, f.object_poses)
    return h.hexdigest()


def _assert_prefix_equal(record, frames) -> None:
    """The record's ticks are the first frames, bit for bit."""
    n = record.n_ticks
    if n == 0:
        assert record.robot_poses.shape == (0, len(record.robot_ids), 3)
        return
    want_r = np.stack([f.robot_poses for f in frames[:n]])
    want_o = np.stack([f.object_poses for f in frames[:n]])
    assert record.robot_poses.tobytes() == want_r.astype("<f8").tobytes()
    assert record.object_poses.tobytes() == want_o.astype("<f8").tobytes()
    assert [int(t) for t in record.ticks] == [f.tick for f in frames[:n]]
    assert record.states == tuple(f.states for f in frames[:n])


@pytest.fixture(scope="module")
def run():
    return demo_run(cycles=2, kill="G3")


@pytest.fixture(scope="module")
def recorded(run, tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "run.mcap"
    rec = McapRecorder(path)
    feed(rec, run)
    return path, rec


def test_round_trip_is_bit_exact(run, recorded):
    path, rec = recorded
    r = read_record(path)
    assert r.complete and r.damage is None
    assert r.scenario_name == "demo-two-rows" and r.scenario_text == DEMO_SCENARIO
    assert r.robot_ids == run.robot_ids and r.roles == run.roles and r.object_ids == ("O1", "O2")
    assert r.n_ticks == len(run.frames) and r.chunks_read > 1
    _assert_prefix_equal(r, run.frames)
    assert r.commands.tobytes() == np.stack([f.commands for f in run.frames]).tobytes()
    assert r.radio == tuple(tuple(f.radio) for f in run.frames)
    assert r.summary == run.summary


def test_recomputed_hash_equals_the_hash_taken_while_writing(run, recorded):
    path, rec = recorded
    r = read_record(path)
    assert recompute_hash(r, covers="ticks") == _hash(run.frames) == rec.trajectory_sha256
    # The demo hashes its t = 0 poses first, as the world loop does; the
    # recorder noticed and the default recomputation reproduces the world's digest.
    assert r.hash_covers == "initial+ticks"
    assert recompute_hash(r) == run.summary["trajectory_sha256"] == r.recorded_hash


def test_awkward_floats_survive(tmp_path):
    rng = np.random.default_rng(7)
    special = np.array([-0.0, 5e-324, 1e-300, np.pi, -1 / 3, 1e308, 0.1 + 0.2])
    frames = []
    for k in range(30):
        rp = rng.standard_normal((3, 3)) * 10.0 ** rng.integers(-12, 12, (3, 3))
        rp[0, :] = special[[k % 7, (k + 1) % 7, (k + 2) % 7]]
        frames.append(
            TickFrame(
                k, (k + 1) * 0.05, rp, rng.random((1, 3)), ("a", "b", "c"), rng.random((3, 2)), ()
            )
        )
    path = tmp_path / "floats.mcap"
    rec = McapRecorder(path)
    rec.start("", "floats", ["A", "B", "C"], ["leader", "pusher", "guider"], ["O1"])
    for f in frames:
        rec.tick(f)
    rec.close({"success": False, "reason": "test"})
    r = read_record(path)
    _assert_prefix_equal(r, frames)
    assert np.signbit(r.robot_poses[0, 0, 0])  # -0.0 kept its sign
    assert recompute_hash(r) == _hash(frames) == r.recorded_hash


def test_events_are_recorded_and_state_changes_derived(run, recorded):
    r = read_record(recorded[0])
    kinds = [e.kind for e in r.events]
    assert kinds.count("order") == sum(1 for e in run.events if e[2] == "order")
    assert "kill" in kinds and kinds[-1] == "success"
    kill = next(e for e in r.events if e.kind == "kill")
    assert kill.fields == {"robot": "G3"}
    changes = [e for e in r.events if e.kind == "state"]
    # Every change between consecutive ticks is there, once, with its time.
    want = [("silent", s, rid) for rid, s in zip(run.robot_ids, run.frames[0].states, strict=True)]
    for a, b in zip(run.frames, run.frames[1:], strict=False):
        want += [
            (x, y, rid)
            for rid, x, y in zip(run.robot_ids, a.states, b.states, strict=True)
            if x != y
        ]
    assert [(e.fields["from"], e.fields["to"], e.fields["robot"]) for e in changes] == want
    g3 = [e for e in changes if e.fields["robot"] == "G3"]
    assert g3[-1].fields["to"] == "dead" and g3[-1].time == kill.time


def test_foxglove_channels_use_well_known_schemas(recorded):
    with open(recorded[0], "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    by_topic = {
        c.topic: (c.message_encoding, summary.schemas[c.schema_id].name)
        for c in summary.channels.values()
    }
    assert by_topic["/scene"] == ("protobuf", "foxglove.SceneUpdate")
    assert by_topic["/tf"] == ("protobuf", "foxglove.FrameTransforms")
    assert by_topic["/log"] == ("protobuf", "foxglove.Log")
    assert by_topic["/swarm/tick"][0] == "json"
    assert {a.name for a in make_reader(open(recorded[0], "rb")).iter_attachments()} == {
        "scenario.toml"
    }
    assert summary.statistics is not None
    counts = summary.statistics.channel_message_counts
    ids = {c.topic: c.id for c in summary.channels.values()}
    assert counts[ids["/scene"]] == counts[ids["/swarm/tick"]] == counts[ids["/tf"]]


def test_every_truncation_reads_back_a_prefix(run, recorded, tmp_path):
    data = recorded[0].read_bytes()
    cut = tmp_path / "cut.mcap"
    last = -1
    for size in np.linspace(9, len(data) - 1, 60).astype(int):
        cut.write_bytes(data[:size])
        try:
            r = read_record(cut)
        except RecordError as exc:  # only before the run start is in the file
            assert "cut short before the run started" in str(exc) and last == -1
            continue
        assert r.damage is not None
        assert r.summary is None or r.n_ticks == len(run.frames)  # cut in the index at the end
        assert r.n_ticks >= last  # a longer file never reads back less
        last = r.n_ticks
        _assert_prefix_equal(r, run.frames)
        assert recompute_hash(r, covers="ticks") == _hash(run.frames[: r.n_ticks])
    assert last > 0


def test_a_corrupt_chunk_stops_reading_there(run, recorded, tmp_path):
    data = bytearray(recorded[0].read_bytes())
    mid = len(data) // 2
    data[mid : mid + 64] = bytes(64)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    r = read_record(bad)
    assert r.damage is not None
    assert 0 < r.n_ticks < len(run.frames)
    _assert_prefix_equal(r, run.frames)
    assert swarm(["inspect", str(bad)]) == 1


CHILD = r"""
import sys
from swarm_tools.record import demo_run
from world_server.recorder import McapRecorder

run = demo_run(cycles=20)
rec = McapRecorder(sys.argv[1])
rec.start(run.scenario_text, run.name, run.robot_ids, run.roles, run.object_ids)
for f in run.frames:
    rec.tick(f)
    if rec.ticks % 20 == 0:
        print(rec.ticks, flush=True)
print("done", flush=True)
sys.stdin.read()  # never closes: the parent kills us
"""


def test_sigkill_mid_run_leaves_a_readable_record(tmp_path, capsys):
    path = tmp_path / "killed.mcap"
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(path)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    try:
        assert child.stdout is not None
        for line in child.stdout:
            if line.strip() == "done" or int(line) >= 200:
                break
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.kill()
        child.wait()
    assert child.returncode == -signal.SIGKILL

    r = read_record(path)
    assert r.summary is None and r.recorded_hash is None
    assert r.damage is not None
    # A chunk is flushed every simulated second (20 ticks) at the latest.
    assert r.n_ticks >= 180 and r.chunks_read >= 9
    frames = demo_run(cycles=20).frames
    _assert_prefix_equal(r, frames)
    assert recompute_hash(r) == _hash(frames[: r.n_ticks])

    capsys.readouterr()
    assert swarm(["inspect", str(path)]) == 1
    out = capsys.readouterr().out
    assert "DAMAGED" in out
    assert f"{r.n_ticks} ticks" in out and f"{r.duration:.2f} s simulated" in out


def test_inspect_exit_codes(recorded, tmp_path, capsys):
    assert swarm(["inspect", str(recorded[0])]) == 0
    out = capsys.readouterr().out
    assert "demo-two-rows" in out and "success" in out
    assert "matches the world's trajectory_sha256" in out
    assert "stale 3" in out  # the summary's drop counts
    assert "kill at" in out and "G3" in out

    assert swarm(["inspect", str(tmp_path / "missing.mcap")]) == 2
    assert "no such file" in capsys.readouterr().err

    text = tmp_path / "notes.txt"
    text.write_text("not a record\n")
    assert swarm(["inspect", str(text)]) == 2
    assert "not an MCAP file" in capsys.readouterr().err

    other = tmp_path / "other.mcap"
    with open(other, "wb") as f:
        w = Writer(f)
        w.start()
        ch = w.register_channel("/x", "json", 0)
        w.add_message(ch, 0, json.dumps({}).encode(), 0)
        w.finish()
    assert swarm(["inspect", str(other)]) == 2
    assert "no swarm run start" in capsys.readouterr().err
    with pytest.raises(RecordError):
        read_record(other)


def test_recorder_keeps_the_loop_safe(tmp_path):
    path = tmp_path / "r.mcap"
    rec = McapRecorder(path)
    rec.tick(demo_run(cycles=1).frames[0])  # before start: ignored
    rec.start("", "x", ["A"], ["leader"], [])
    # A frame of the wrong shape is the recorder's problem, not the loop's.
    rec.tick(TickFrame(0, 0.05, np.zeros((1, 3)), np.zeros((0, 3)), ("stop",), "bad", ()))  # type: ignore[arg-type]
    rec.close({})
    rec.close({})
    assert path.exists()


def test_unwritable_path_fails_before_the_run(tmp_path):
    with pytest.raises(OSError):
        McapRecorder(tmp_path / "no" / "such" / "dir" / "r.mcap")


def test_monitor_packets_round_trip(run):
    f = run.frames[40]
    g = monitor.decode_state(monitor.encode_state(f))
    assert (g.tick, g.time, g.states) == (f.tick, f.time, f.states)
    assert g.robot_poses.tobytes() == f.robot_poses.tobytes()
    assert g.object_poses.tobytes() == f.object_poses.tobytes()
    assert g.commands.tobytes() == f.commands.tobytes()
    e = monitor.decode_event(monitor.encode_event(3.5, "kill", {"robot": "G3"}))
    assert (e.time, e.kind, dict(e.fields)) == (3.5, "kill", {"robot": "G3"})


@pytest.mark.parametrize(
    "data",
    [b"", b"\xc1", b"\x93\x01\x02\x03", b"\x81\xa3ver\x02"],
    ids=["empty", "not-msgpack", "not-a-map", "version"],
)
def test_monitor_rejects_bad_packets(data):
    with pytest.raises(monitor.MonitorPacketError):
        monitor.decode_state(data)
    with pytest.raises(monitor.MonitorPacketError):
        monitor.decode_event(data)


def test_monitor_rejects_inconsistent_state():
    import msgpack

    bad = msgpack.packb(
        {
            "ver": 1,
            "tick": 0,
            "time": 0.0,
            "robots": [[0, 0, 0]],
            "objects": [],
            "states": ["a", "b"],
            "commands": [[0, 0]],
        }
    )
    with pytest.raises(monitor.MonitorPacketError, match="states"):
        monitor.decode_state(bad)
    with pytest.raises(ValueError, match="time"):
        monitor.encode_event(1.0, "x", {"time": 2.0})

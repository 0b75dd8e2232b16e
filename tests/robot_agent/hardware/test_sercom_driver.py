"""The e-puck sercom driver: documented bytes, and faults against the emulated firmware on a pty."""

from __future__ import annotations

import struct
import threading
from pathlib import Path

import pytest

from robot_agent.hardware.link import LinkError
from robot_agent.hardware.models import MODELS, step_delta, wrap_steps
from robot_agent.hardware.sercom import SercomDriver, drive_chain, parse_read_reply
from robot_emulator.pty_link import PtyLink
from robot_emulator.sercom import SercomFirmware
from tests.support.emulator import StubBody


def test_drive_chain_is_negated_D_two_le_int16_and_a_terminator() -> None:
    assert drive_chain(500, -300) == bytes([0xBC, 0xF4, 0x01, 0xD4, 0xFE, 0x00])


def test_read_reply_is_eight_proximity_then_two_step_counters() -> None:
    data = struct.pack("<10h", 10, 20, 30, 40, 50, 60, 70, 4095, -32768, 32767)
    r = parse_read_reply(data, 1.0)
    assert r.prox == (10, 20, 30, 40, 50, 60, 70, 4095) and r.steps == (-32768, 32767)


def test_step_counters_wrap_at_16_bits() -> None:
    assert step_delta(-32760, 32760) == 16
    assert step_delta(32760, -32760) == -16
    assert wrap_steps(32768) == -32768


def test_wheel_speeds_keep_the_curvature_when_clamped() -> None:
    m = MODELS["epuck"]
    left, right = m.wheel_steps(1.0, 0.0)
    assert (left, right) == (1000, 1000)
    left, right = m.wheel_steps(0.2, 2.0)
    assert max(abs(left), abs(right)) == 1000 and right > left
    v, w = m.body_velocity(left, right)
    assert w / v == pytest.approx(10.0, rel=0.01)


def emulated(tmp_path: Path, **faults: object) -> tuple[PtyLink, StubBody, str]:
    body = StubBody()
    path = str(tmp_path / "epuck.tty")
    link = PtyLink(path, SercomFirmware(body), threading.Lock(), latency=0.002, jitter=0.001,
                   **faults)  # type: ignore[arg-type]
    return link, body, path


def test_handshake_drains_the_banner_and_tolerates_a_garbled_first_reply(tmp_path: Path) -> None:
    link, body, path = emulated(tmp_path, garble_first=True)
    try:
        d = SercomDriver(path)
        assert d.version.startswith("Version 1.2.2")
        r = d.read()
        assert r is not None and r.prox == tuple(body.values)
        d.drive(1500, -20)
        d.read()  # the drive chain has no reply; a read after it still lines up
        assert body.speeds == (1000, -20)
        d.close()
    finally:
        link.close()


def test_a_short_reply_is_counted_and_resynchronised(tmp_path: Path) -> None:
    link, body, path = emulated(tmp_path, short_every=2)
    try:
        d = SercomDriver(path, reply_timeout=0.05)
        d.drive(300, 300)
        assert d.read() is not None
        assert d.read() is None  # the 2nd binary reply is cut short
        assert d.stats.timeouts == 1 and d.stats.resyncs == 1
        assert body.speeds == (0, 0)  # a failed period stops the robot first
        assert d.read() is not None  # and the link is back in step
        d.close()
    finally:
        link.close()


def test_a_link_that_goes_silent_stops_the_motors_and_is_reported(tmp_path: Path) -> None:
    link, body, path = emulated(tmp_path, mute_after=0.3)
    try:
        d = SercomDriver(path, reply_timeout=0.05)
        periods_after_mute = None
        with pytest.raises(LinkError, match="no reply for 5 periods"):
            for k in range(200):
                r = d.read()
                if r is not None:
                    d.drive(500, 500)
                elif periods_after_mute is None:
                    periods_after_mute = k
                    assert body.speeds == (0, 0)  # stopped in the period the reply went missing
        assert periods_after_mute is not None
    finally:
        link.close()


def test_the_port_vanishing_is_a_link_error_with_a_clear_message(tmp_path: Path) -> None:
    link, _, path = emulated(tmp_path)
    d = SercomDriver(path, reply_timeout=0.05)
    assert d.read() is not None
    link.close()
    with pytest.raises(LinkError, match="gone|no reply"):
        for _ in range(20):
            d.read()


def test_no_port_says_what_to_check(tmp_path: Path) -> None:
    with pytest.raises(LinkError, match="paired"):
        SercomDriver(str(tmp_path / "nothing"))

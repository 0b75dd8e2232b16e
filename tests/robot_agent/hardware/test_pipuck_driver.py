"""The Pi-puck I2C driver: documented frames, and faults on the emulator's fake bus."""

from __future__ import annotations

import struct
import threading
from functools import reduce
from pathlib import Path

import pytest

from robot_agent.hardware.link import LinkError
from robot_agent.hardware.pipuck import PiPuckDriver, decode_sensors, encode_actuators
from robot_emulator.i2c import FakeI2CBusServer, PiPuckFirmware
from tests.support.emulator import StubBody


def xor(b: bytes) -> int:
    return reduce(lambda a, c: a ^ c, b, 0)


def test_actuator_frame_is_20_bytes_with_the_xor_of_the_first_19() -> None:
    f = encode_actuators(512, -512)
    assert len(f) == 20
    assert f[:4] == bytes([0x00, 0x02, 0x00, 0xFE])  # the Pi-puck example's 512 / -512
    assert f[4:19] == bytes(15) and f[19] == xor(f[:19])


def test_sensor_frame_layout_and_checksum() -> None:
    body = struct.pack("<8h8h4hB2hB", *range(100, 108), *range(8), 1, 2, 3, 4, 0x1A, -7,
                       40000 - 65536, 5)
    frame = body + bytes([xor(body)])
    r = decode_sensors(frame, 0.0)
    assert r is not None and r.prox == tuple(range(100, 108)) and r.steps == (-7, 40000 - 65536)
    bad = bytearray(frame)
    bad[3] ^= 0x10
    assert decode_sensors(bytes(bad), 0.0) is None


def serve(tmp_path: Path, **kw: object) -> tuple[FakeI2CBusServer, StubBody, str]:
    body = StubBody()
    path = str(tmp_path / "bus.sock")
    return FakeI2CBusServer(path, PiPuckFirmware(body, **kw), threading.Lock()), body, path  # type: ignore[arg-type]


def test_exchange_over_the_fake_bus(tmp_path: Path) -> None:
    srv, body, path = serve(tmp_path)
    try:
        d = PiPuckDriver(f"unix:{path}")
        r = d.read()
        assert r is not None and r.prox == tuple(body.values)
        d.drive(2000, -50)
        assert body.speeds == (1100, -50)
        d.stop()
        assert body.speeds == (0, 0)
        d.close()
    finally:
        srv.close()


def test_a_bad_reply_is_skipped_and_counted(tmp_path: Path) -> None:
    srv, _, path = serve(tmp_path, corrupt_every=3)
    try:
        d = PiPuckDriver(f"unix:{path}")  # exchange 1
        got = [d.read() for _ in range(4)]  # exchanges 2-5: the 3rd is corrupted
        assert [g is None for g in got] == [False, True, False, False]
        assert d.stats.checksum_errors == 1 and d.stats.skipped == 1
    finally:
        srv.close()


def test_an_absent_device_is_reported_as_such(tmp_path: Path) -> None:
    srv, _, path = serve(tmp_path, selector=3)
    try:
        with pytest.raises(LinkError, match="EREMOTEIO.*selector at 10"):
            PiPuckDriver(f"unix:{path}")
    finally:
        srv.close()


def test_no_bus_says_where_to_look(tmp_path: Path) -> None:
    with pytest.raises(LinkError, match="bus 12"):
        PiPuckDriver(f"unix:{tmp_path / 'none'}")
    with pytest.raises(LinkError, match="bus 12"):
        PiPuckDriver("99")  # /dev/i2c-99: through smbus2, as on the robot


def test_the_bus_vanishing_is_a_link_error(tmp_path: Path) -> None:
    srv, _, path = serve(tmp_path)
    d = PiPuckDriver(f"unix:{path}")
    srv.close()
    with pytest.raises(LinkError, match="failed in a row"):
        for _ in range(10):
            d.read()

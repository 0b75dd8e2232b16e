"""The emulated e-puck2 I2C slave: 20/47-byte frames, checksums, NACK."""

from __future__ import annotations

import struct
from functools import reduce

from robot_emulator.i2c import PiPuckFirmware
from tests.support.emulator import StubBody


def xor(b: bytes) -> int:
    return reduce(lambda a, c: a ^ c, b, 0)


def frame(left: int, right: int) -> bytes:
    body = struct.pack("<hh", left, right) + bytes(15)
    return body + bytes([xor(body)])


def test_read_frame_layout() -> None:
    b = StubBody()
    b.counts = (-1, 513)
    f = PiPuckFirmware(b)
    r = f.read(47)
    assert len(r) == 47 and xor(r[:46]) == r[46]
    assert struct.unpack_from("<8h", r, 0) == (0, 1, 2, 3, 4000, 5, 6, 7)
    assert r[40] & 0x0F == 10
    assert struct.unpack_from("<2h", r, 41) == (-1, 513)


def test_write_sets_speeds_clamped_and_bad_checksum_is_ignored() -> None:
    b = StubBody()
    f = PiPuckFirmware(b)
    f.write(frame(1500, -100))
    assert b.speeds == (1100, -100)
    bad = bytearray(frame(300, 300))
    bad[19] ^= 1
    f.write(bytes(bad))
    assert b.speeds == (1100, -100) and f.bad_writes == 1
    assert len(f.read(47)) == 47  # still answers


def test_wrong_selector_or_address_is_not_acknowledged() -> None:
    f = PiPuckFirmware(StubBody(), selector=3)
    assert not f.acks(0x1F)
    assert not PiPuckFirmware(StubBody()).acks(0x20)


def test_corrupt_every_breaks_the_checksum() -> None:
    f = PiPuckFirmware(StubBody(), corrupt_every=2)
    a, b = f.read(47), f.read(47)
    assert xor(a[:46]) == a[46] and xor(b[:46]) != b[46]

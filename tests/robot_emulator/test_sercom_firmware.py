"""The emulated e-puck firmware against the bytes of Asercom.c (docs/hardware.md)."""

from __future__ import annotations

import struct

from robot_emulator.sercom import BANNER, SercomFirmware
from tests.support.emulator import StubBody


def neg(c: str) -> int:
    return (-ord(c)) & 0xFF


def fw() -> tuple[SercomFirmware, StubBody]:
    b = StubBody()
    return SercomFirmware(b), b


def replies(f: SercomFirmware, data: bytes) -> list[bytes]:
    return [r for r, _ in f.feed(data)]


def test_banner_is_the_firmwares() -> None:
    assert BANNER.startswith(b"\x0c\x07WELCOME to the SerCom protocol on e-Puck\r\n")


def test_ascii_version_is_two_lines_and_unknown_is_z() -> None:
    f, _ = fw()
    assert replies(f, b"V\n") == [b"v,Version 1.2.2 August 2008 GCtronic\r\n",
                                  b"HW version: FFFF\r\n"]
    assert replies(f, b"X\r") == [b"z,Command not found\r\n"]
    # lower case accepted; a leading \n (the rest of a \r\n) skipped
    assert replies(f, b"\nv\n")[0].startswith(b"v,")


def test_ascii_speed_proximity_steps_stop() -> None:
    f, b = fw()
    assert replies(f, b"D,1500,-200\r") == [b"d\r\n"]
    assert b.speeds == (1000, -200)  # clamped at +-1000
    assert replies(f, b"E\n") == [b"e,1500,-200\r\n"]  # E echoes the raw command
    assert replies(f, b"N\n") == [b"n,0,1,2,3,4000,5,6,7\r\n"]
    b.counts = (-5, 32767)
    assert replies(f, b"Q\n") == [b"q,-5,32767\r\n"]
    assert replies(f, b"S\n") == [b"s\r\n"] and b.speeds == (0, 0)


def test_binary_chain_has_one_little_endian_reply() -> None:
    f, b = fw()
    b.counts = (-2, 300)
    out = replies(f, bytes([neg("N"), neg("Q"), 0]))
    assert out == [struct.pack("<8h", 0, 1, 2, 3, 4000, 5, 6, 7) + bytes([0xFE, 0xFF, 0x2C, 0x01])]


def test_actuator_only_chain_gets_no_reply_and_clamps() -> None:
    f, b = fw()
    assert replies(f, bytes([neg("D")]) + struct.pack("<hh", 1200, -1300) + b"\x00") == []
    assert b.speeds == (1000, -1000)
    (e,) = replies(f, bytes([neg("E"), 0]))
    assert struct.unpack("<hh", e) == (1200, -1300)


def test_short_payload_blocks_and_takes_the_next_bytes() -> None:
    f, b = fw()
    assert replies(f, bytes([neg("D"), 0x10, 0x00])) == []
    assert f.waiting_for_payload
    # the next request's bytes are eaten as payload: the firmware desynchronises
    assert replies(f, bytes([neg("N"), neg("Q"), 0])) == []
    assert f.speed == (16, (neg("Q") << 8 | neg("N")) - 0x10000)
    # zeros complete any payload and end the chain; a 0 alone is ignored
    assert replies(f, bytes(6)) == []
    assert not f.waiting_for_payload
    assert len(replies(f, bytes([neg("N"), 0]))[0]) == 16


def test_unknown_binary_command_is_ignored() -> None:
    f, _ = fw()
    (r,) = replies(f, bytes([neg("Z"), neg("Q"), 0]))
    assert len(r) == 4

"""The e-puck's advanced sercom, byte for byte as the firmware does it.

Modelled on gctronic/e-puck-library ``program/DemoGCtronic-complete/Asercom.c``
(its Bluetooth branch): the firmware is a loop that blocks on every byte it
needs, so it is written here as a generator that yields to wait for the next
byte. :meth:`SercomFirmware.feed` pushes received bytes through it and
returns the replies it sent, in order.

What it reproduces: the banner; ASCII lines ended by ``\\r`` or ``\\n`` (a
leading ``\\r``/``\\n`` is skipped), lower-case replies, the two-line ``V``,
``z,Command not found``; binary chains of negated commands ended by 0, one
reply after the terminator and none for a chain without data; blocking on a
short payload (the next bytes are taken as payload, whatever they are); a 0
byte alone is ignored; speeds clamped to +-1000 while ``E`` echoes the raw
command; the 16-bit step counters.
"""

from __future__ import annotations

import struct
from collections.abc import Generator
from typing import Protocol

BANNER = (b"\x0c\x07WELCOME to the SerCom protocol on e-Puck\r\n"
          b"the EPFL education robot type \"H\" for help\r\n")
VERSION_LINE = b"v,Version 1.2.2 August 2008 GCtronic\r\n"
HW_LINE = b"HW version: FFFF\r\n"
#: e_set_speed_left/right clamp (gctronic/e-puck-library ``e_motors.c``).
MAX_SPEED = 1000


class Body(Protocol):
    def prox(self) -> list[int]: ...
    def steps(self) -> tuple[int, int]: ...
    def set_speeds(self, left: int, right: int) -> None: ...
    def set_steps(self, left: int, right: int) -> None: ...


def _s16(lo: int, hi: int) -> int:
    v = lo | (hi << 8)
    return v - 0x10000 if v & 0x8000 else v


def _clamp(v: int) -> int:
    return max(-MAX_SPEED, min(MAX_SPEED, v))


class SercomFirmware:
    def __init__(self, body: Body) -> None:
        self.body = body
        self.speed = (0, 0)
        """The commanded (raw, unclamped) speeds, as ``E`` reports them."""
        self._in: list[int] = []
        self._out: list[tuple[bytes, bool]] = []
        self._gen = self._run()
        next(self._gen)
        self.requests = 0

    def banner(self) -> bytes:
        return BANNER

    def feed(self, data: bytes) -> list[tuple[bytes, bool]]:
        """Bytes received; the replies sent while handling them, each with
        True for a binary reply, False for an ASCII one."""
        self._in.extend(data)
        while self._in:
            self._gen.send(self._in.pop(0))
        out, self._out = self._out, []
        return out

    @property
    def waiting_for_payload(self) -> bool:
        return self._state == "payload"

    # ------------------------------------------------------------ the firmware loop
    _state = "idle"

    def _getc(self, state: str = "payload") -> Generator[None, int, int]:
        self._state = state
        c = yield
        return c

    def _send(self, data: bytes, binary: bool = False) -> None:
        self._out.append((data, binary))

    def _set_speed(self, left: int, right: int) -> None:
        self.speed = (left, right)
        self.body.set_speeds(_clamp(left), _clamp(right))

    def _run(self) -> Generator[None, int, None]:
        while True:
            c = yield from self._getc("idle")
            signed = c - 256 if c > 127 else c
            if signed < 0:
                yield from self._binary(c)
            elif signed > 0:
                yield from self._ascii(c)
            # c == 0: neither branch of the firmware runs; the byte is dropped

    def _payload16(self) -> Generator[None, int, int]:
        lo = yield from self._getc()
        hi = yield from self._getc()
        return _s16(lo, hi)

    def _binary(self, c: int) -> Generator[None, int, None]:
        buf = bytearray()
        while True:
            cmd = (256 - c) & 0xFF
            ch = chr(cmd) if 0 < cmd < 128 else ""
            if ch == "D":
                left = yield from self._payload16()
                right = yield from self._payload16()
                self._set_speed(left, right)
            elif ch == "E":
                buf += struct.pack("<hh", *(((v + 0x8000) & 0xFFFF) - 0x8000 for v in self.speed))
            elif ch == "N":
                buf += struct.pack("<8h", *self.body.prox())
            elif ch == "Q":
                buf += struct.pack("<2h", *self.body.steps())
            elif ch == "P":
                left = yield from self._payload16()
                right = yield from self._payload16()
                self.body.set_steps(left, right)
            elif ch == "L":
                yield from self._getc()
                yield from self._getc()
            # other commands: silently ignored (no payload consumed)
            c = yield from self._getc("chain")
            if c == 0:
                break
        self.requests += 1
        if buf:
            self._send(bytes(buf), binary=True)

    def _ascii(self, c: int) -> Generator[None, int, None]:
        while c in (10, 13):
            c = yield from self._getc("line")
        line = bytearray([c])
        while True:
            c = yield from self._getc("line")
            line.append(c)
            if c in (10, 13):
                break
        self.requests += 1
        text = line.decode("latin-1")
        first = text[0]
        if first not in "bg":
            first = first.upper()
        fields = text[:-1].split(",")
        reply = self._ascii_reply(first, fields)
        for r in reply:
            self._send(r)

    def _ascii_reply(self, first: str, fields: list[str]) -> list[bytes]:
        def ints(n: int) -> list[int]:
            out = []
            for f in fields[1 : n + 1]:
                try:
                    out.append(int(f.strip()))
                except ValueError:
                    out.append(0)
            return out + [0] * (n - len(out))

        if first == "D":
            self._set_speed(*ints(2))
            return [b"d\r\n"]
        if first == "S":
            self._set_speed(0, 0)
            return [b"s\r\n"]
        if first == "P":
            left, right = ints(2)
            self.body.set_steps(left, right)
            return [b"p\r\n"]
        if first == "E":
            return [b"e,%d,%d\r\n" % self.speed]
        if first == "N":
            return [("n," + ",".join(str(max(0, v)) for v in self.body.prox()) + "\r\n").encode()]
        if first == "Q":
            return [b"q,%d,%d\r\n" % self.body.steps()]
        if first == "V":
            return [VERSION_LINE, HW_LINE]
        if first == "L":
            return [b"l\r\n"]
        if first == "C":
            return [b"c,3\r\n"]
        if first == "R":
            return [b"r\r\n", BANNER]
        return [b"z,Command not found\r\n"]

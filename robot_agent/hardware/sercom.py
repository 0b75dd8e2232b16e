"""e-puck (v1) driver: the advanced sercom protocol over Bluetooth serial (pyserial).

Protocol (gctronic/e-puck-library ``program/DemoGCtronic-complete/Asercom.c``;
``docs/hardware.md``): on connect the robot sends a banner; ASCII commands are
a line ending in ``\\n``, answered by the command's lower-case letter. Binary
requests are chains of negated command bytes with their payloads, ended by one
``0x00``; the robot sends ONE reply after the terminator (all answers
concatenated, int16 little-endian) and none if the chain holds no data command.

The driver per period:

- ``read``: the chain ``-N -Q 0`` and its 20-byte reply (8 proximity, 2 steps);
- ``drive``: the chain ``-D l r 0``, which gets no reply.

Two chains rather than one ``-D -N -Q`` chain: the command computed from a
reading leaves milliseconds after it instead of one period later.

The firmware has no timeout: a short request leaves it blocked waiting for
payload bytes. So every reply has a read timeout, and after a short or
missing reply the driver resynchronises: six zero bytes (they complete any
pending payload with zeros and end the chain; zeros at the top level are
ignored), drain, ASCII ``V`` until the version line comes back, then a
binary stop chain. ``LinkError`` once no resync works for ``lost_after``
consecutive periods, or when the port itself fails (the device vanished).
"""

from __future__ import annotations

import logging
import struct
import time
from typing import Any

from robot_agent.hardware.link import LinkError, LinkStats, Reading, clamp_steps
from robot_agent.hardware.models import MODELS, RobotModel

log = logging.getLogger("robot_agent.hardware")

BAUD = 115200
#: Seconds a reply may take: Bluetooth SPP adds 10-40 ms on a good link; two
#: periods at 20 Hz is generous without letting a dead link drive on for long.
REPLY_TIMEOUT = 0.1
#: Handshake: version request attempts (Webots' driver: "the first talk always fail").
HANDSHAKE_TRIES = 3
#: Consecutive failed periods before the link counts as lost.
LOST_AFTER = 5

_READ_CHAIN = bytes([(-ord("N")) & 0xFF, (-ord("Q")) & 0xFF, 0])
_READ_REPLY = 20
_SYNC_ZEROS = bytes(6)


def drive_chain(left: int, right: int) -> bytes:
    """The binary set-speed chain ``-D l r 0`` (no reply)."""
    return bytes([(-ord("D")) & 0xFF]) + struct.pack("<hh", left, right) + b"\x00"


def parse_read_reply(data: bytes, at: float) -> Reading:
    vals = struct.unpack("<8h2h", data)
    return Reading(tuple(vals[:8]), (vals[8], vals[9]), at)


class SercomDriver:
    """An e-puck on a serial port (``/dev/rfcomm0``, or an emulator's pty)."""

    def __init__(self, port: str, model: RobotModel | None = None,
                 reply_timeout: float = REPLY_TIMEOUT, lost_after: int = LOST_AFTER,
                 serial_factory: Any = None) -> None:
        self.model = model or MODELS["epuck"]
        self.stats = LinkStats()
        self.port = port
        self.reply_timeout = reply_timeout
        self.lost_after = lost_after
        self._failures = 0
        if serial_factory is None:
            import serial

            serial_factory = serial.Serial
        try:
            self.ser = serial_factory(port, BAUD, timeout=reply_timeout, write_timeout=1.0)
        except Exception as exc:  # pyserial raises SerialException (an OSError) with the reason
            raise LinkError(f"cannot open {port}: {exc}. Is the robot paired and bound "
                            "(rfcomm bind), switched on, selector at 3?") from None
        self.version = self._handshake()

    # ------------------------------------------------------------ bytes
    def _write(self, data: bytes) -> None:
        try:
            self.ser.write(data)
            self.ser.flush()
        except Exception as exc:
            raise LinkError(f"{self.port}: write failed ({exc}): the serial link is gone") from None

    def _read(self, n: int) -> bytes:
        try:
            return bytes(self.ser.read(n))
        except Exception as exc:
            raise LinkError(f"{self.port}: read failed ({exc}): the serial link is gone") from None

    def _drain(self, quiet: float = 0.05, limit: float = 1.0) -> bytes:
        """Read until the line has been quiet for ``quiet`` s (at most ``limit`` s)."""
        got = bytearray()
        end = time.monotonic() + limit
        old = self.ser.timeout
        try:
            self.ser.timeout = quiet  # pyserial reconfigures the port: it can fail too
            while time.monotonic() < end:
                chunk = self._read(256)
                if not chunk:
                    break
                got += chunk
            self.ser.timeout = old
        except LinkError:
            raise
        except Exception as exc:
            raise LinkError(f"{self.port}: {exc}: the serial link is gone") from None
        return bytes(got)

    def _readline(self, timeout: float) -> bytes:
        end = time.monotonic() + timeout
        line = bytearray()
        while time.monotonic() < end:
            b = self._read(1)
            if not b:
                continue
            line += b
            if b == b"\n":
                break
        return bytes(line)

    def _version(self) -> str | None:
        """ASCII ``V``: the two-line answer; the first line starts with ``v,``."""
        self._write(b"V\n")
        end = time.monotonic() + max(0.2, 5.0 * self.reply_timeout)
        while time.monotonic() < end:
            line = self._readline(end - time.monotonic())
            if line.startswith(b"v,"):
                self._readline(0.5)  # "HW version: ..."
                return line[2:].decode("ascii", "replace").strip()
        return None

    def _handshake(self) -> str:
        banner = self._drain(quiet=0.2, limit=2.0)
        log.debug("%s: banner %r", self.port, banner[:80])
        for attempt in range(HANDSHAKE_TRIES):
            v = self._version()
            if v is not None:
                self._drain()
                log.info("%s: e-puck firmware %s", self.port, v)
                return v
            log.info("%s: no version reply (attempt %d); retrying", self.port, attempt + 1)
            self._write(_SYNC_ZEROS)
            self._drain()
        raise LinkError(f"{self.port}: the robot does not answer the sercom version request "
                        "(is the selector at 3, advanced sercom?)")

    def resync(self) -> bool:
        self.stats.resyncs += 1
        self._write(_SYNC_ZEROS)
        self._drain()
        v = self._version()
        self._drain()
        if v is None:
            return False
        self._write(drive_chain(0, 0))
        return True

    # ------------------------------------------------------------ Driver
    def _failed(self, why: str) -> None:
        self._failures += 1
        self.stats.skipped += 1
        if self._failures == 1 or self._failures % 20 == 0:
            log.warning("%s: %s; resynchronising (%d failed in a row)", self.port, why,
                        self._failures)
        # stop first: whatever the robot was told last must not go on unchecked
        self._write(_SYNC_ZEROS + drive_chain(0, 0))
        ok = self.resync()
        if self._failures >= self.lost_after and not ok:
            raise LinkError(f"{self.port}: no reply for {self._failures} periods: the "
                            "robot is out of range, switched off or its battery is flat")

    def read(self) -> Reading | None:
        self.stats.requests += 1
        self._write(_READ_CHAIN)
        data = self._read(_READ_REPLY)
        at = time.monotonic()
        if len(data) != _READ_REPLY:
            self.stats.timeouts += 1
            self._failed(f"short reply ({len(data)} of {_READ_REPLY} bytes)")
            return None
        self._failures = 0
        return parse_read_reply(data, at)

    def drive(self, left: int, right: int) -> None:
        lim = self.model.max_steps
        self._write(drive_chain(clamp_steps(left, lim), clamp_steps(right, lim)))

    def stop(self) -> None:
        try:
            self._write(_SYNC_ZEROS + drive_chain(0, 0))
        except LinkError:
            pass

    def close(self) -> None:
        try:
            self.ser.close()
        except Exception as exc:
            log.debug("close: %s", exc)

"""e-puck2 driver through a Pi-puck board: one I2C exchange at address 0x1F (smbus2).

Frames (gctronic/Pi-puck ``e-puck2/e-puck2_test.py``; ``docs/hardware.md``),
every int16 little-endian:

- write, 20 bytes: left speed int16, right speed int16, speaker, LED1/3/5/7
  bits, four RGB LEDs (3 bytes each, 0-100), settings, XOR of bytes 0-18;
- read, 47 bytes: 8 proximity int16 (0-15), 8 ambient int16 (16-31), 4
  microphones int16 (32-39), selector (bits 0-3) and button (bit 4) (40),
  left and right steps int16 (41-44), TV remote (45), XOR of bytes 0-45.

One ``i2c_rdwr(write, read)`` per call, as the Pi-puck's own example does.
``read`` sends the wheel speeds last commanded; ``drive`` sends new ones and
keeps the reply's checksum honest (a bad one is counted, its data dropped).
A reply with a bad checksum is skipped and counted; the robot itself ignores
a write with a bad checksum but still answers. ``EREMOTEIO`` (nobody
acknowledges 0x1F) is a :class:`LinkError` that says what to check.
"""

from __future__ import annotations

import errno
import logging
import struct
import time
from functools import reduce
from typing import Any

from robot_agent.hardware.fakebus import open_bus
from robot_agent.hardware.link import LinkError, LinkStats, Reading, clamp_steps
from robot_agent.hardware.models import MODELS, RobotModel

log = logging.getLogger("robot_agent.hardware")

ADDRESS = 0x1F
WRITE_SIZE = 20
READ_SIZE = 47
#: Consecutive failed exchanges (bus errors, bad frames) before the link counts as lost.
LOST_AFTER = 5


def xor(data: bytes) -> int:
    return reduce(lambda a, b: a ^ b, data, 0)


def encode_actuators(left: int, right: int, settings: int = 0) -> bytes:
    body = struct.pack("<hhBB12sB", left, right, 0, 0, bytes(12), settings)
    return body + bytes([xor(body)])


def decode_sensors(data: bytes, at: float) -> Reading | None:
    """A reading from a 47-byte frame, or None if its checksum is wrong."""
    if len(data) != READ_SIZE or xor(data[:46]) != data[46]:
        return None
    prox = struct.unpack_from("<8h", data, 0)
    steps = struct.unpack_from("<2h", data, 41)
    return Reading(tuple(prox), (steps[0], steps[1]), at)


class PiPuckDriver:
    def __init__(self, bus: str, model: RobotModel | None = None, address: int = ADDRESS,
                 lost_after: int = LOST_AFTER) -> None:
        from smbus2 import i2c_msg

        self._msg = i2c_msg
        self.model = model or MODELS["epuck2"]
        self.stats = LinkStats()
        self.address = address
        self.lost_after = lost_after
        self.where = bus if bus.startswith(("unix:", "/")) else f"/dev/i2c-{bus}"
        self._cmd = (0, 0)
        self._failures = 0
        try:
            self.bus: Any = open_bus(bus)
        except OSError as exc:
            raise LinkError(f"cannot open I2C bus {self.where}: {exc.strerror or exc}. On a "
                            "Pi-puck the e-puck2 is on bus 12 (4 on older kernels)") from None
        if self._exchange() is None and self._failures:
            log.warning("%s: first exchange failed; going on", self.where)

    def _exchange(self) -> Reading | None:
        out = encode_actuators(*self._cmd)
        wr = self._msg.write(self.address, out)
        rd = self._msg.read(self.address, READ_SIZE)
        self.stats.requests += 1
        try:
            self.bus.i2c_rdwr(wr, rd)
        except OSError as exc:
            if exc.errno == errno.EREMOTEIO:
                raise LinkError(f"{self.where}: no device answers at 0x{self.address:02X} "
                                "(EREMOTEIO): is the e-puck2 on, its selector at 10, and "
                                "its firmware the one with the I2C slave?") from None
            self._fail(f"bus error ({exc})")
            return None
        r = decode_sensors(bytes(rd), time.monotonic())
        if r is None:
            self.stats.checksum_errors += 1
            self._fail("reply with a bad checksum skipped")
            return None
        self._failures = 0
        return r

    def _fail(self, why: str) -> None:
        self._failures += 1
        self.stats.skipped += 1
        if self._failures == 1 or self._failures % 20 == 0:
            log.warning("%s: %s (%d in a row)", self.where, why, self._failures)
        if self._failures >= self.lost_after:
            raise LinkError(f"{self.where}: {self._failures} exchanges failed in a row: "
                            f"the robot is gone ({why})")

    def read(self) -> Reading | None:
        return self._exchange()

    def drive(self, left: int, right: int) -> None:
        lim = self.model.max_steps
        self._cmd = (clamp_steps(left, lim), clamp_steps(right, lim))
        self._exchange()

    def stop(self) -> None:
        self._cmd = (0, 0)
        try:
            self._exchange()
        except LinkError:
            pass

    def close(self) -> None:
        try:
            self.bus.close()
        except Exception as exc:
            log.debug("close: %s", exc)

"""The e-puck2's I2C slave at 0x1F, and a fake bus that serves it on a Unix socket.

Frames as ``robot_agent.hardware.pipuck`` documents them (gctronic/Pi-puck
``e-puck2/e-puck2_test.py``). Behaviour reproduced: a write with a bad XOR is
ignored (the actuators keep their values) but the read still answers; an
address other than 0x1F, or the selector not at 10, is not acknowledged
(``EREMOTEIO``); ``corrupt_every`` flips a byte of every n-th reply (the
gateway must skip it and count it); the step counters wrap at 16 bits.
"""

from __future__ import annotations

import errno
import logging
import os
import socket
import struct
import threading
from functools import reduce

from robot_agent.hardware.fakebus import I2C_M_RD
from robot_emulator.sercom import Body

log = logging.getLogger("robot_emulator")

ADDRESS = 0x1F
WRITE_SIZE = 20
READ_SIZE = 47
#: e-puck2 motor speed limit, steps/s (e-puck2/e-puck2_main-processor ``src/motors.h``).
MAX_SPEED = 1100


def _xor(data: bytes) -> int:
    return reduce(lambda a, b: a ^ b, data, 0)


class PiPuckFirmware:
    def __init__(self, body: Body, selector: int = 10, corrupt_every: int = 0) -> None:
        self.body = body
        self.selector = selector
        self.corrupt_every = corrupt_every
        self.replies = 0
        self.bad_writes = 0
        self.transfers = 0

    def acks(self, addr: int) -> bool:
        return addr == ADDRESS and self.selector == 10

    def write(self, data: bytes) -> None:
        if len(data) != WRITE_SIZE or _xor(data[:19]) != data[19]:
            self.bad_writes += 1
            return
        left, right = struct.unpack_from("<hh", data, 0)
        if data[18] & 0x04:  # settings bit 2: bytes 0-3 set the step counters
            self.body.set_steps(left, right)
            return
        lim = MAX_SPEED
        self.body.set_speeds(max(-lim, min(lim, left)), max(-lim, min(lim, right)))

    def read(self, n: int) -> bytes:
        self.replies += 1
        prox = self.body.prox()
        frame = bytearray(struct.pack("<8h8h4hB2hB", *prox, *([0] * 8), 0, 0, 0, 0,
                                      self.selector & 0x0F, *self.body.steps(), 0))
        frame.append(_xor(bytes(frame)))
        if self.corrupt_every and self.replies % self.corrupt_every == 0:
            frame[5] ^= 0x5A
        return bytes(frame[:n]) + bytes(max(0, n - len(frame)))


class FakeI2CBusServer:
    """Serves one :class:`PiPuckFirmware` on a Unix socket (``fakebus`` wire format)."""

    def __init__(self, path: str, firmware: PiPuckFirmware, lock: threading.Lock) -> None:
        self.path = path
        self.fw = firmware
        self.lock = lock
        if os.path.exists(path):
            os.unlink(path)
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.bind(path)
        self.sock.listen(2)
        self.on_first: list[object] = []
        self._conns: list[socket.socket] = []
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self._conns.append(conn)
            threading.Thread(target=self._serve, args=(conn,), daemon=True).start()

    def _serve(self, conn: socket.socket) -> None:
        rf = conn.makefile("rb")  # buffered: one transfer is one read, not four recv calls

        def take(n: int) -> bytes:
            data = rf.read(n)
            if data is None or len(data) < n:
                raise ConnectionError("bus closed")
            return bytes(data)

        with conn, rf:
            while True:
                try:
                    n = take(1)[0]
                    msgs = []
                    for _ in range(n):
                        addr, flags, length = struct.unpack("<HHH", take(6))
                        data = b"" if flags & I2C_M_RD else take(length)
                        msgs.append((addr, flags, length, data))
                except (ConnectionError, OSError, ValueError):
                    return
                with self.lock:
                    self.fw.transfers += 1
                    if not all(self.fw.acks(a) for a, *_ in msgs):
                        reply = bytes([errno.EREMOTEIO])
                    else:
                        out = bytearray([0])
                        for _addr, flags, length, data in msgs:
                            if flags & I2C_M_RD:
                                out += self.fw.read(length)
                            else:
                                self.fw.write(data)
                        reply = bytes(out)
                for cb in self.on_first:
                    cb()  # type: ignore[operator]
                self.on_first.clear()
                try:
                    conn.sendall(reply)
                except OSError:
                    return

    def close(self) -> None:
        """Close the bus and every open connection (the robot is gone)."""
        self.sock.close()
        for c in self._conns:
            try:
                c.shutdown(socket.SHUT_RDWR)
                c.close()
            except OSError:
                pass
        try:
            os.unlink(self.path)
        except OSError:
            pass

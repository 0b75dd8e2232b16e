"""An I2C bus at the smbus2 layer over a Unix socket: the robot emulator's bus.

:class:`SocketI2CBus` has smbus2's ``i2c_rdwr(*msgs)`` and ``close()``, so the
Pi-puck driver opens ``unix:/path`` through :func:`open_bus` exactly as it
opens ``/dev/i2c-12`` and runs the same code after. Linux's ``i2c-stub``
cannot stand in (SMBus only, no plain I2C transfers).

Wire format of one transfer (all little-endian): request ``u8 n`` then per
message ``u16 addr, u16 flags, u16 len`` and, for a write, ``len`` bytes;
reply ``u8 errno`` (0: done) then, when 0, every read message's bytes in
order. A non-zero errno is raised as ``OSError(errno)``, as the kernel's
``ioctl(I2C_RDWR)`` would (``EREMOTEIO`` for an address nobody acknowledges).
"""

from __future__ import annotations

import ctypes
import errno
import os
import socket
import struct
from typing import Any

I2C_M_RD = 0x0001


def recv_exact(sock: socket.socket, n: int) -> bytes:
    buf = bytearray()
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError("bus closed")
        buf += chunk
    return bytes(buf)


class SocketI2CBus:
    def __init__(self, path: str, timeout: float = 1.0) -> None:
        self.path = path
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.settimeout(timeout)
        try:
            self.sock.connect(path)
        except OSError as exc:
            self.sock.close()
            raise OSError(exc.errno or errno.ENODEV,
                          f"no emulated I2C bus at {path}: {exc.strerror}") from None

    def i2c_rdwr(self, *msgs: Any) -> None:
        req = bytearray([len(msgs)])
        for m in msgs:
            req += struct.pack("<HHH", m.addr, m.flags, m.len)
            if not m.flags & I2C_M_RD:
                req += bytes(m)
        try:
            self.sock.sendall(req)
            status = recv_exact(self.sock, 1)[0]
            if status:
                raise OSError(status, os.strerror(status))
            for m in msgs:
                if m.flags & I2C_M_RD:
                    data = recv_exact(self.sock, m.len)
                    ctypes.memmove(m.buf, data, m.len)
        except (TimeoutError, ConnectionError, BrokenPipeError) as exc:
            raise OSError(errno.EIO, f"emulated I2C bus {self.path}: {exc}") from None

    def close(self) -> None:
        self.sock.close()


def open_bus(spec: str) -> Any:
    """``12`` or ``/dev/i2c-12``: the kernel's bus through smbus2; ``unix:PATH``:
    an emulator's bus. Raises OSError with the reason."""
    if spec.startswith("unix:"):
        return SocketI2CBus(spec[5:])
    from smbus2 import SMBus

    bus: int | str = int(spec) if spec.isdigit() else spec
    return SMBus(bus)

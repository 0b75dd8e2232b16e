"""The e-puck's Bluetooth serial link, emulated on a pty.

The gateway opens the pty's slave (a symlink at ``--pty PATH``) with pyserial
as it would open ``/dev/rfcomm0``. Replies leave after a Bluetooth latency
(``latency`` +- uniform ``jitter`` s) plus their bytes' time at 115200 baud
(10 bits a byte, 8N1), in order. Faults: ``garble_first`` corrupts the first
reply (Webots' driver: "the first talk always fail"); ``short_every`` drops
the last bytes of every n-th binary reply; ``mute_after`` s after the first
request, replies are lost (a link that fails one way).
"""

from __future__ import annotations

import errno
import logging
import os
import queue
import threading
import time
import tty
from collections.abc import Callable

import numpy as np

from robot_emulator.sercom import SercomFirmware

log = logging.getLogger("robot_emulator")

BYTE_TIME = 10.0 / 115200.0


class PtyLink:
    def __init__(self, path: str, firmware: SercomFirmware, lock: threading.Lock,
                 latency: float = 0.01, jitter: float = 0.005, seed: int = 0,
                 garble_first: bool = False, short_every: int = 0,
                 mute_after: float | None = None,
                 on_first_request: Callable[[], None] | None = None) -> None:
        self.path = path
        self.fw = firmware
        self.lock = lock
        self.latency, self.jitter = latency, jitter
        self.rng = np.random.default_rng(seed)
        self.garble_first = garble_first
        self.short_every = short_every
        self.mute_after = mute_after
        self.on_first_request = on_first_request
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no line discipline: bytes as on a UART
        name = os.ttyname(self._slave)
        if os.path.lexists(path):
            os.unlink(path)
        os.symlink(name, path)
        self._out: queue.Queue[tuple[float, bytes]] = queue.Queue()
        self._first_at: float | None = None
        self.replies = 0
        self.binary_replies = 0
        self._closed = False
        self._send_at(time.monotonic(), firmware.banner())
        threading.Thread(target=self._reader, daemon=True).start()
        threading.Thread(target=self._writer, daemon=True).start()

    def _send_at(self, when: float, data: bytes) -> None:
        self._out.put((when, data))

    def _reader(self) -> None:
        while not self._closed:
            try:
                data = os.read(self.master, 256)
            except OSError as exc:
                if exc.errno == errno.EIO:  # no slave open just now
                    time.sleep(0.05)
                    continue
                return
            if not data:
                continue
            now = time.monotonic()
            with self.lock:
                replies = self.fw.feed(data)
            if self._first_at is None:
                self._first_at = now
                if self.on_first_request:
                    self.on_first_request()
            for r, binary in replies:
                self._reply(now, r, binary)

    def _reply(self, now: float, data: bytes, binary: bool) -> None:
        self.replies += 1
        if self.garble_first and self.replies == 1:
            data = bytes([0xFE, 0x13]) + data[::-1][2:]
        if binary:
            self.binary_replies += 1
            if self.short_every and self.binary_replies % self.short_every == 0:
                data = data[:-3]
        if (self.mute_after is not None and self._first_at is not None
                and now - self._first_at > self.mute_after):
            return
        delay = max(0.0, self.latency + self.jitter * float(self.rng.uniform(-1.0, 1.0)))
        self._send_at(now + delay + len(data) * BYTE_TIME, data)

    def _writer(self) -> None:
        last = 0.0
        while not self._closed:
            try:
                when, data = self._out.get(timeout=0.2)
            except queue.Empty:
                continue
            when = max(when, last)  # one UART: replies leave in order
            pause = when - time.monotonic()
            if pause > 0:
                time.sleep(pause)
            try:
                os.write(self.master, data)
            except OSError:
                return
            last = when

    def close(self) -> None:
        self._closed = True
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
        try:
            os.unlink(self.path)
        except OSError:
            pass

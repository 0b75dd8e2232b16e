"""The emulated robot's body: the world's truth turned into what its sensors report.

The world server's sense packet carries the true range ring (m from the
surface, capped at the world's ``sensing_range``) on the robot's own sensor
directions, and the body's odometry. :class:`EmulatedBody` turns each range
into a raw IR value through the calibration curve (the inverse of what the
gateway applies), adds Gaussian noise of ``noise_raw`` raw units from its own
seeded generator, and integrates the step counters from the body's wheel
travel continuously in time, so a reading at any instant is what a stepper's
counter would hold then. The wheel speeds the firmware was given become the
(v, omega) act the world applies.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from robot_agent.hardware.calibration import Calibration
from robot_agent.hardware.models import RobotModel, wrap_steps
from robot_agent.interfaces import SensePacket

RAW_MAX = 4095


class EmulatedBody:
    def __init__(self, model: RobotModel, calibration: Calibration, sensing_range: float,
                 seed: int, noise_raw: float | None = None) -> None:
        self.model = model
        self.cal = calibration
        self.sensing_range = sensing_range
        self.noise_raw = calibration.noise_raw if noise_raw is None else noise_raw
        self.rng = np.random.default_rng(seed)
        self.lock = threading.Lock()
        self._ranges: tuple[float, ...] = (sensing_range,) * len(model.sensor_angles_deg)
        self._rate = (0.0, 0.0)  # wheel steps/s of the body's motion
        self._count = [0.0, 0.0]
        self._t = time.monotonic()
        self.command = (0, 0)
        self.senses = 0

    # ------------------------------------------------------------ from the world
    def on_sense(self, p: SensePacket) -> None:
        with self.lock:
            self._advance()
            self._ranges = p.ranges
            mps = self.model.metres_per_step
            half = 0.5 * self.model.axle * p.omega
            self._rate = ((p.v - half) / mps, (p.v + half) / mps)
            self.senses += 1

    def act(self) -> tuple[float, float]:
        """(v, omega) of the commanded wheel speeds."""
        with self.lock:
            return self.model.body_velocity(*self.command)

    def _advance(self) -> None:
        now = time.monotonic()
        dt = now - self._t
        self._t = now
        self._count[0] += self._rate[0] * dt
        self._count[1] += self._rate[1] * dt

    # ------------------------------------------------------------ Body (the firmware's view)
    def prox(self) -> list[int]:
        with self.lock:
            ranges = self._ranges
            noise = self.rng.normal(0.0, self.noise_raw, len(ranges)) if self.noise_raw else None
        out = []
        for k, r in enumerate(ranges):
            seen = r < self.sensing_range - 1e-9
            raw = self.cal.raw_at(r) if seen else float(self.cal.floor_raw)
            if noise is not None:
                raw += noise[k]
            out.append(int(min(RAW_MAX, max(0, round(raw)))))
        return out

    def steps(self) -> tuple[int, int]:
        with self.lock:
            self._advance()
            return wrap_steps(int(self._count[0])), wrap_steps(int(self._count[1]))

    def set_speeds(self, left: int, right: int) -> None:
        with self.lock:
            self.command = (left, right)

    def set_steps(self, left: int, right: int) -> None:
        with self.lock:
            self._count = [float(left), float(right)]

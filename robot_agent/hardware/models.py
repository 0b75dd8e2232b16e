"""The robot-model table: wheel geometry and speed limits per robot model.

Values and sources (``docs/hardware.md``):

- e-puck (v1): 1000 steps per wheel turn, wheel radius 20.5 mm, axle 53 mm,
  firmware clamps speeds to +-1000 steps/s (gctronic/e-puck-library
  ``e_motors.c``; cyberbotics/webots ``docs/guide/epuck.md``).
- e-puck2: same wheels and ring, 1100 steps/s at most
  (e-puck2/e-puck2_main-processor ``src/motors.h``).
- IR sensors clockwise from front-right at about -17, -46, -90, -151, +151,
  +90, +46, +17 degrees (webots ``docs/guide/epuck.md``), counter-clockwise
  positive as in ``robot_agent.interfaces``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Step counters are 16-bit two's complement on both robots.
STEP_WRAP = 1 << 16


@dataclass(frozen=True, slots=True)
class RobotModel:
    name: str
    wheel_radius: float
    """m."""
    axle: float
    """Distance between the wheels' contact points, m."""
    steps_per_rev: int
    """Motor steps per wheel revolution."""
    max_steps: int
    """Largest wheel speed the firmware accepts, steps/s (it clamps beyond)."""
    body_radius: float
    """m."""
    sensor_angles_deg: tuple[float, ...]
    """IR sensor directions in the robot frame, degrees, in the firmware's order."""

    @property
    def metres_per_step(self) -> float:
        return 2.0 * math.pi * self.wheel_radius / self.steps_per_rev

    @property
    def sensor_angles(self) -> tuple[float, ...]:
        return tuple(math.radians(a) for a in self.sensor_angles_deg)

    def wheel_steps(self, v: float, omega: float) -> tuple[int, int]:
        """(left, right) wheel speeds in steps/s for (v m/s, omega rad/s).

        Both are scaled down together when one exceeds ``max_steps``, so the
        robot keeps its curvature and only goes slower."""
        half = 0.5 * self.axle * omega
        mps = self.metres_per_step
        left, right = (v - half) / mps, (v + half) / mps
        peak = max(abs(left), abs(right))
        if peak > self.max_steps:
            left, right = left * self.max_steps / peak, right * self.max_steps / peak
        return int(round(left)), int(round(right))

    def body_velocity(self, left: float, right: float) -> tuple[float, float]:
        """(v m/s, omega rad/s) of wheel speeds (left, right) in steps/s."""
        mps = self.metres_per_step
        return 0.5 * (left + right) * mps, (right - left) * mps / self.axle


_RING = (-17.0, -46.0, -90.0, -151.0, 151.0, 90.0, 46.0, 17.0)

MODELS: dict[str, RobotModel] = {
    "epuck": RobotModel("epuck", 0.0205, 0.053, 1000, 1000, 0.035, _RING),
    "epuck2": RobotModel("epuck2", 0.0205, 0.053, 1000, 1100, 0.035, _RING),
}

#: Which model each ``--hardware`` kind drives.
HARDWARE_MODEL = {"epuck": "epuck", "pipuck": "epuck2"}


def step_delta(new: int, old: int) -> int:
    """Steps moved between two 16-bit counter readings, across a wrap."""
    return (new - old + STEP_WRAP // 2) % STEP_WRAP - STEP_WRAP // 2


def wrap_steps(count: int) -> int:
    """A step count as the 16-bit counter holds it, in [-32768, 32767]."""
    return (count + STEP_WRAP // 2) % STEP_WRAP - STEP_WRAP // 2

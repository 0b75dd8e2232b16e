"""What every driver shares: a reading, link statistics, the link's errors."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Protocol

from robot_agent.hardware.models import RobotModel


class LinkError(Exception):
    """The robot cannot be reached (any more): the message says what to check."""


@dataclass(frozen=True, slots=True)
class Reading:
    prox: tuple[int, ...]
    """Raw proximity values, firmware order."""
    steps: tuple[int, int]
    """(left, right) 16-bit step counters."""
    at: float
    """Monotonic s when the reply was complete."""


@dataclass
class LinkStats:
    """Counters of one robot link, for the run summary."""

    requests: int = 0
    timeouts: int = 0
    resyncs: int = 0
    checksum_errors: int = 0
    skipped: int = 0
    """Periods without a usable reading (a timeout, a bad frame)."""
    latencies: deque[float] = field(default_factory=lambda: deque(maxlen=20000))
    """Sense-to-act latency samples, s: reply complete to wheel command sent."""

    def as_dict(self) -> dict[str, object]:
        lat = sorted(self.latencies)

        def pct(q: float) -> float | None:
            return round(lat[min(len(lat) - 1, int(q * len(lat)))] * 1e3, 2) if lat else None

        return {"requests": self.requests, "timeouts": self.timeouts, "resyncs": self.resyncs,
                "checksum_errors": self.checksum_errors, "skipped": self.skipped,
                "latency_ms_p50": pct(0.5), "latency_ms_p99": pct(0.99)}


class Driver(Protocol):
    """One robot behind its own protocol. Methods raise :class:`LinkError`
    when the robot is gone; a single bad exchange is handled inside."""

    model: RobotModel
    stats: LinkStats

    def read(self) -> Reading | None:
        """Proximity and steps now; None if this period's exchange failed."""
        ...

    def drive(self, left: int, right: int) -> None:
        """Set wheel speeds, steps/s (clamped to the model's limit here)."""
        ...

    def stop(self) -> None:
        """Best effort: wheels to zero. Never raises."""
        ...

    def close(self) -> None: ...


def clamp_steps(value: int, limit: int) -> int:
    return max(-limit, min(limit, int(value)))

"""What the world loop tells recorders and live viewers, once per tick.

The world server calls a :class:`Sink` from its own thread, after physics,
in tick order. Implementations: the MCAP recorder and the Foxglove live view.
A sink must never raise into the loop for a problem of its own; it logs it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from robot_agent.interfaces import Payload


@dataclass(frozen=True, slots=True)
class TickFrame:
    """One tick as the world saw it, after physics."""

    tick: int
    time: float
    """Simulated seconds at the end of this tick."""
    robot_poses: np.ndarray
    """(N, 3) float64: x, y, theta per robot, in scenario order."""
    object_poses: np.ndarray
    """(M, 3) float64: x, y, theta per object, in scenario order."""
    states: tuple[str, ...]
    """FSM state per robot (``dead`` for a killed one, ``silent`` before its first act)."""
    commands: np.ndarray
    """(N, 2) float64: the (v, omega) applied this tick per robot."""
    radio: tuple[tuple[str, Payload], ...]
    """Every (sender, payload) sent over the neighbour radio this tick."""


class Sink(Protocol):
    def start(self, scenario_text: str, scenario_name: str, robot_ids: Sequence[str],
              roles: Sequence[str], object_ids: Sequence[str]) -> None: ...

    def tick(self, frame: TickFrame) -> None: ...

    def event(self, time: float, kind: str, fields: Mapping[str, Any]) -> None: ...

    def close(self, summary: Mapping[str, Any]) -> None: ...

"""What the baselines' controllers share: reading the object sensor, and driving
a differential-drive robot along a velocity vector given in its own frame."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from robot_agent.interfaces import AgentConfig, Command, ObjectSighting


class Seen(NamedTuple):
    """An object in view, in the robot's frame: centre (m) and its known radius (m)."""

    id: str
    x: float
    y: float
    radius: float


def object_radius(config: AgentConfig, object_id: str) -> float | None:
    """The prior size of object ``O<k>`` (``AgentConfig.object_radii[k - 1]``),
    ``None`` for an id that is not one of the run's objects."""
    if not object_id.startswith("O") or not object_id[1:].isdigit():
        return None
    k = int(object_id[1:]) - 1
    radii = config.object_radii
    return float(radii[k]) if 0 <= k < len(radii) else None


def seen_objects(sightings: Sequence[ObjectSighting] | None, config: AgentConfig
                 ) -> tuple[Seen, ...]:
    """The object sensor's readings as points in the robot's frame, with their
    sizes; a sighting of an unknown id is ignored, and no sensor reads as none."""
    out = []
    for s in sightings or ():
        r = object_radius(config, s.id)
        if r is not None:
            out.append(Seen(s.id, s.distance * math.cos(s.bearing),
                            s.distance * math.sin(s.bearing), r))
    return tuple(out)


def drive(vx: float, vy: float, turn_gain: float, config: AgentConfig) -> Command:
    """A wheel command that moves the robot along (vx, vy) (m/s, its own frame).

    A differential drive cannot move sideways: it turns towards the vector at
    ``turn_gain`` (rad/s per rad of heading error) and drives at the
    vector's component along its heading, backwards when the vector points
    behind it (so a ring robot that must step outwards need not turn round)."""
    speed = math.hypot(vx, vy)
    if speed < 1e-9:
        return Command(0.0, 0.0)
    a = math.atan2(vy, vx)
    if abs(a) > 0.5 * math.pi:  # behind: reverse, turning the back towards it
        a = math.remainder(a - math.pi, 2.0 * math.pi)
        v = -speed * math.cos(a)
    else:
        v = speed * math.cos(a)
    p = config.robot
    return Command(max(-p.max_speed, min(p.max_speed, v)),
                   max(-p.max_turn_rate, min(p.max_turn_rate, turn_gain * a)))


def clip_norm(vx: float, vy: float, most: float) -> tuple[float, float]:
    """(vx, vy) shortened to at most ``most`` long."""
    n = math.hypot(vx, vy)
    if n <= most or n == 0.0:
        return vx, vy
    return vx * most / n, vy * most / n


"""Small helpers shared by the three controllers (no state, no world knowledge)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

from robot_agent.interfaces import AgentConfig, Neighbour, SensePacket
from robot_agent.params import Gains, gains

_TAU = 2.0 * math.pi

# Resolved gains and sensor sectors per config object. A cache keyed by the
# config's identity (configs are frozen and live for the whole run); the entry
# keeps the config itself so an id is never reused for another one.
_CACHE: dict[int, tuple[AgentConfig, Gains]] = {}


def cached_gains(config: AgentConfig) -> Gains:
    hit = _CACHE.get(id(config))
    if hit is not None and hit[0] is config:
        return hit[1]
    g = gains(config)
    if len(_CACHE) > 256:
        _CACHE.clear()
    _CACHE[id(config)] = (config, g)
    return g


def wrap(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    r = math.remainder(a, _TAU)
    return math.pi if r <= -math.pi else r


def clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def sector(angles: Sequence[float], lo: float, hi: float) -> tuple[int, ...]:
    """Indices of sensors whose direction lies in [lo, hi] (rad, robot frame).

    If none does, the single sensor nearest the sector's middle (so a sparse
    ring such as the e-puck's eight still answers every query)."""
    out = tuple(i for i, a in enumerate(angles) if lo - 1e-9 <= wrap(a) <= hi + 1e-9)
    if out:
        return out
    mid = 0.5 * (lo + hi)
    best = min(range(len(angles)), key=lambda i: abs(wrap(angles[i] - mid)))
    return (best,)


def min_over(ranges: Sequence[float], idx: Sequence[int], default: float) -> float:
    m = default
    for i in idx:
        v = ranges[i]
        if v < m:
            m = v
    return m


def detected(percept: SensePacket, g: Gains) -> SensePacket:
    """``percept`` with every range reading at or above ``Gains.s_detect`` set
    to s_max, nothing seen (a noisy sensor's firmware threshold); ``percept``
    itself when the sensor is exact (``range_noise`` 0)."""
    thr, s = g.s_detect, g.s_max
    if thr >= s:
        return percept
    return replace(percept, ranges=tuple(s if v >= thr else v for v in percept.ranges))


def neighbour(nbrs: Sequence[Neighbour], robot_id: str) -> Neighbour | None:
    for n in nbrs:
        if n.id == robot_id:
            return n
    return None

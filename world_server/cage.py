"""The observer's measure of an enclosing formation: the largest ring gap.

For each object, the directions of the robots round it (centres within
:data:`RING_REACH_R` robot radii of its outline: close enough to be part of
a ring that encloses it), as seen from its centre, sorted; the largest angle
between two consecutive ones is its *largest ring gap* (rad, in (0, 2 pi];
2 pi with fewer than two robots round it). The object is *enclosed* while
the gap is below pi: a point lies inside the convex hull of a set of points
exactly when no half-plane through it is empty of them, that is, when no
gap between their directions reaches pi. Past pi it has left the robots'
formation (caging's "O2 escapes" of the paper's Fig. 7), though an obstacle
may still hold it.

An observer's figure (the world computes it from true poses): no controller
reads it. ``docs/baselines.md`` gives its use.
"""

from __future__ import annotations

import math

import numpy as np

#: An object is outside the formation when its largest ring gap exceeds this, rad.
OPEN_GAP = math.pi
#: The robots round an object: centres within this many robot radii of its
#: outline. A ring touching the object stands at 1 r; 3 r leaves a robot
#: diameter of slack for a ring that breathes.
RING_REACH_R = 3.0


def largest_gaps(robot_xy: np.ndarray, object_xy: np.ndarray, object_r: np.ndarray,
                 robot_r: float) -> list[float]:
    """The largest ring gap (rad) round each object ((M, 2) m, radii (M,) m)
    of the robots ((N, 2) m, radius ``robot_r`` m) round it."""
    out = []
    robots = robot_xy.tolist()
    for (ox, oy), ro in zip(object_xy.tolist(), object_r.tolist(), strict=True):
        reach = ro + RING_REACH_R * robot_r
        angles = sorted(math.atan2(y - oy, x - ox) for x, y in robots
                        if math.hypot(x - ox, y - oy) <= reach)
        if len(angles) < 2:
            out.append(2.0 * math.pi)
            continue
        gaps = [b - a for a, b in zip(angles, angles[1:], strict=False)]
        gaps.append(angles[0] + 2.0 * math.pi - angles[-1])
        out.append(max(gaps))
    return out


class GapLog:
    """Each object's largest ring gap over a run: its worst, when, a 1 Hz
    series, and when it first left the formation (gap > :data:`OPEN_GAP`)."""

    def __init__(self, object_ids: tuple[str, ...], object_r: np.ndarray, robot_r: float,
                 dt: float) -> None:
        self.ids = object_ids
        self.object_r = np.asarray(object_r, dtype=np.float64)
        self.robot_r = float(robot_r)
        self.every = max(1, int(round(1.0 / dt)))
        self.worst = [0.0] * len(object_ids)
        self.worst_at = [0.0] * len(object_ids)
        self.opened_at: list[float | None] = [None] * len(object_ids)
        self.series: list[list[float]] = [[] for _ in object_ids]

    def update(self, tick: int, time: float, robot_xy: np.ndarray, object_xy: np.ndarray
               ) -> None:
        for j, gap in enumerate(largest_gaps(robot_xy, object_xy, self.object_r, self.robot_r)):
            if gap > self.worst[j]:
                self.worst[j], self.worst_at[j] = gap, time
            if gap > OPEN_GAP and self.opened_at[j] is None:
                self.opened_at[j] = time
            if tick % self.every == 0:
                self.series[j].append(round(math.degrees(gap), 1))

    def summary(self, series: bool) -> dict[str, dict[str, object]]:
        """Per object id: ``max_deg``, ``max_at_s``, ``left_formation_s`` (None:
        never), and with ``series`` the 1 Hz ``series_deg``."""
        out: dict[str, dict[str, object]] = {}
        for j, oid in enumerate(self.ids):
            opened = self.opened_at[j]
            out[oid] = {"max_deg": round(math.degrees(self.worst[j]), 1),
                        "max_at_s": round(self.worst_at[j], 3),
                        "left_formation_s": None if opened is None else round(opened, 3)}
            if series:
                out[oid]["series_deg"] = list(self.series[j])
        return out

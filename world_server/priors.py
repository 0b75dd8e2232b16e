"""The baselines' extra sensors: what a method's paper lets its robots sense.

``robot_agent.interfaces.METHOD_PRIORS`` says which method gets which; the
world computes them here, once a tick, only for a run whose method has them,
so the paper's method's packets are what they always were.

* **Goal beacon** (``SensePacket.goal_bearing``): the bearing of the goal
  point p_GOAL in each robot's frame, rad, in (-pi, pi]. A beacon (a light,
  as Chen et al.'s robots look for; or the goal direction that caging's
  transport field of Pereira et al. needs) seen from anywhere, through
  obstacles, without its distance.
* **Object sensor** (``SensePacket.objects``): each object whose centre lies
  within ``neighbour_range`` (centre to centre, the range-and-bearing board's
  reach) of the robot's centre, as (id, distance m, bearing rad), in id
  order. Exact: ``faults.sensor_noise`` is the range ring's and leaves these
  alone; obstacles do not hide an object (a camera above the clutter).

Angles by ``math.atan2`` element by element (the C library's, as the other
sensors): a few dozen a tick.
"""

from __future__ import annotations

import math

import numpy as np

from robot_agent.interfaces import ObjectSighting

_TAU = 2.0 * math.pi


def _wrap(a: float) -> float:
    r = math.remainder(a, _TAU)
    return math.pi if r <= -math.pi else r


def goal_bearings(xy: np.ndarray, theta: np.ndarray, goal: tuple[float, float]
                  ) -> list[float]:
    """The goal's bearing from each robot ((N, 2) m, (N,) rad), rad in (-pi, pi]."""
    gx, gy = float(goal[0]), float(goal[1])
    return [_wrap(math.atan2(gy - y, gx - x) - t)
            for (x, y), t in zip(xy.tolist(), theta.tolist(), strict=True)]


def object_sightings(xy: np.ndarray, theta: np.ndarray, object_xy: np.ndarray,
                     object_ids: tuple[str, ...], reach: float
                     ) -> list[tuple[ObjectSighting, ...]]:
    """Per robot, the objects ((M, 2) m, ids in id order) within ``reach`` m
    of its centre: (id, centre distance m, bearing rad in (-pi, pi])."""
    objs = object_xy.tolist()
    out = []
    for (x, y), t in zip(xy.tolist(), theta.tolist(), strict=True):
        seen = []
        for oid, (ox, oy) in zip(object_ids, objs, strict=True):
            d = math.hypot(ox - x, oy - y)
            if d <= reach:
                seen.append(ObjectSighting(oid, d, _wrap(math.atan2(oy - y, ox - x) - t)))
        out.append(tuple(seen))
    return out

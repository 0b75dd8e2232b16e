"""Virtual electric dipole field (VEDF), eq. (3) of Eoh 2022, section III-B.

In the field's local frame (origin at the line-up point p1L or p2L, x axis
along the direction the guider must face on arrival)::

    f(x, y) = [cos^2 phi - alpha sin^2 phi, (1 + alpha) sin phi cos phi],  phi = atan2(y, x)

In polar form f has radial part cos phi and tangential part alpha sin phi, so
its field lines are r = k |sin phi|^(1/alpha): closed loops, one in each half
plane, that leave and re-enter the origin tangent to the x axis (alpha = 1/2
is the physical dipole; larger alpha gives rounder loops).

Which sign to follow. Along +f, dr/dt = cos phi and dphi/dt = alpha sin phi / r,
so phi runs away from 0 and towards +-pi in both half planes: every loop is
traversed from its front end (leaving the origin along +x) round to its back
end, where it re-enters the origin *from behind* (x < 0) with f -> (1, 0).
Along -f the same loops are traversed the other way and re-enter the origin
from ahead (x > 0) heading -x. Hence, to arrive heading +x:

* behind (x < 0), above or below: follow +f; the robot closes in directly
  (dr/dt = cos phi < 0) and slides onto the x axis from its own side.
* beside (x = 0): follow +f, which points straight back (-x); the robot
  swings behind the origin and comes in from there.
* ahead (x > 0): still +f. -f would reach the origin sooner but head-on
  (heading -x), so the robot must first drive outward round its loop. The loop
  through (x, y) has radius k = r / |sin phi|^(1/alpha) at its widest, which
  grows without bound as the start nears the +x axis: callers that may start
  a guider ahead of its target should check :func:`line_constant` (or place
  the field so guiders come from behind, as the tail-to-head shift of the
  paper does).

So :func:`approach_heading` is the direction of +f everywhere; the field is
symmetric under y -> -y and phi -> phi + pi, so no side needs its own rule.

Singular and degenerate points:

* the origin: phi is undefined; we return heading 0 (+x), the arrival heading
  every line shares, so a robot that reaches the point keeps its line-up pose.
* the x axis behind (y = 0, x < 0): f = (1, 0), straight in. Correct, and it is
  where the loops of both half planes end.
* the x axis ahead (y = 0, x > 0): f = (1, 0), straight *away*: this is the
  degenerate line k = infinity. We keep the field's value (heading 0, so the
  heading is continuous as y -> 0) and report k = inf from :func:`line_constant`.

All functions are pure, scalar and allocation-light: they run once per tick
per robot.
"""

from __future__ import annotations

import math

_TAU = 2.0 * math.pi


def _wrap(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    r = math.remainder(a, _TAU)
    return math.pi if r <= -math.pi else r


def field(x: float, y: float, alpha: float) -> tuple[float, float]:
    """The field vector f(x, y) of eq. (3) in the local frame, not normalised.

    Its norm is sqrt(cos^2 phi + alpha^2 sin^2 phi), between min(1, alpha) and
    max(1, alpha); it does not depend on r. At the origin phi is taken as 0.
    """
    if x == 0.0 and y == 0.0:
        return (1.0, 0.0)
    r = math.hypot(x, y)
    c = x / r
    s = y / r
    return (c * c - alpha * s * s, (1.0 + alpha) * s * c)


def direction(x: float, y: float, alpha: float) -> float:
    """Angle of f(x, y) in the local frame, rad, in (-pi, pi]."""
    fx, fy = field(x, y, alpha)
    return _wrap(math.atan2(fy, fx))


def approach_heading(x: float, y: float, alpha: float) -> float:
    """Heading (local frame, rad, in (-pi, pi]) to steer to from local (x, y).

    Following it slides the robot along its field line into the origin,
    arriving tangent to and heading along +x. It is the direction of +f (see
    the module docstring for why +f serves every side, and for the origin and
    the x axis): 0 at the origin and anywhere on the x axis.
    """
    return direction(x, y, alpha)


def line_constant(x: float, y: float, alpha: float) -> float:
    """k of the field line r = k |sin phi|^(1/alpha) through (x, y), m.

    k is also the farthest the line gets from the origin (at phi = +-pi/2), so
    it bounds the detour a robot following :func:`approach_heading` makes.
    0 at the origin, infinite on the x axis (the degenerate straight line).
    """
    if y == 0.0:
        return 0.0 if x == 0.0 else math.inf
    r = math.hypot(x, y)
    return r / (abs(y) / r) ** (1.0 / alpha)


def to_local(px: float, py: float, ox: float, oy: float, rot: float) -> tuple[float, float]:
    """Point (px, py) in the field's local frame.

    The field's origin is (ox, oy) and its x axis is rotated by ``rot`` (rad,
    counter-clockwise), all in one common frame of the caller's choosing (the
    map, or a guider's own body frame built from range and bearing).
    """
    dx = px - ox
    dy = py - oy
    c = math.cos(rot)
    s = math.sin(rot)
    return (c * dx + s * dy, -s * dx + c * dy)


def from_local_angle(a: float, rot: float) -> float:
    """An angle ``a`` of the local frame expressed in the common frame, in (-pi, pi]."""
    return _wrap(a + rot)

"""Bang-bang path tracking (Koh and Cho 1999), eqs. (4)-(7) of Eoh 2022, III-C.

The robot (pose x, y, theta; speed v, turn rate omega) tracks a virtual target
moving along the path (:class:`Target`). Each tick :func:`track` returns the
new commanded speed and turn rate; both change by at most one tick of the
acceleration limits and stay within the speed limits.

Errors (:func:`errors`) are the target's position relative to the robot,
resolved along the target's heading (e_x, along track, > 0 when the target is
ahead) and its left (e_y, cross track, > 0 when the target's path lies to the
robot's LEFT, i.e. the robot is right of the path), and e_theta = theta_t - theta
wrapped to (-pi, pi].

Sign of e_y. The method notes write e_y = (x_t - x) sin th_t - (y_t - y) cos th_t,
which is the *robot's* lateral offset (> 0 when the robot is left of the path).
Combined with theta_p = theta_t + sgn(e_y) atan(...) that steers a robot left
of the path further left, and it also flips the sign of the omega_t e_y term:
differentiating e_x gives de_x/dt = v_t - v cos e_theta + omega_t e_y only for
e_y = -(x_t - x) sin th_t + (y_t - y) cos th_t. We use that e_y (the notes'
negated), which makes both eq. (6) and the landing curve correct as written:
a robot left of the path gets e_y < 0, theta_p < theta_t, and turns right.

Driving law, eqs. (6)-(7): v_s = (v_t - v cos e_theta + omega_t e_y)
+ sgn(e_x) sqrt(2 a_max |e_x|) is the change of v that puts de_x/dt on the
time-optimal switching curve of the double integrator; v moves towards it by
at most a_max dt.

Steering law, eqs. (4)-(5): the landing curve e_y = c s^3 meets the path
tangentially; its heading relative to the path at offset e_y is
atan(3 c (|e_y|/c)^(2/3)), so theta_p = theta_t + sgn(e_y) atan(...). The
desired turn rate is omega_s = omega_p + sgn(theta_p - theta) sqrt(2 alpha_max
|theta_p - theta|), the switching curve on the heading error. Unlike v_s, the
notes' omega_s is a rate, not a change of rate (it has no -omega term), so
the update moves omega *towards* it: omega <- omega + clamp((omega_s - omega)/dt,
+-alpha_max) dt. Adding omega_s itself, as a literal reading would, integrates
the desired rate and makes the heading oscillate without damping (measured:
+-0.8 rad still after 27 s on a straight line).

omega_p, the rate of theta_p, is taken as omega_t: on the path (e_y = 0)
theta_p = theta_t turns at exactly omega_t, and the feed-forward removes the
steady heading lag omega_t^2 / (2 alpha_max) a circle would otherwise need.
The term d/dt atan(3 c (|e_y|/c)^(2/3)) is left to the feedback: it is
unbounded at e_y = 0 (the 2/3 power) and would need de_y/dt.

Both square roots are evaluated in their discrete-time form (see
``_switch``): the same curve as dt -> 0, but exact for a command held over
one tick, so braking ends on the target instead of overshooting by about
u_peak dt / 2 and limit-cycling by +-a_max dt / 2 every tick (measured at
dt = 0.05 s: v chattered 0.0675/0.0925 m/s around v_t = 0.08, omega by
+-0.2 rad/s; with the correction both settle).

Fixes over the one public implementation (see the method notes): the clamp
keeps the sign, the exponent is the float 2/3, and velocities, not
increments, are returned.

Reversing: the steering law assumes forward motion along the landing curve;
a target behind the robot (e_x < 0) makes it brake and reverse along track.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

_TAU = 2.0 * math.pi
_TWO_THIRDS = 2.0 / 3.0


@dataclass(frozen=True, slots=True)
class Limits:
    """A robot's dynamic limits (all > 0)."""

    max_speed: float
    """|v| limit, m/s."""
    max_turn_rate: float
    """|omega| limit, rad/s."""
    max_accel: float
    """a_max, |dv/dt| limit, m/s^2."""
    max_turn_accel: float
    """alpha_max, |domega/dt| limit, rad/s^2."""


@dataclass(frozen=True, slots=True)
class Target:
    """The virtual target on the path, in the same frame as the robot's pose."""

    x: float
    """Position, m."""
    y: float
    """Position, m."""
    theta: float
    """Heading (path tangent), rad, counter-clockwise."""
    v: float
    """Speed along the path, m/s."""
    omega: float
    """Turn rate, rad/s (v / path radius; > 0 turning left)."""


def wrap_angle(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    r = math.remainder(a, _TAU)
    return math.pi if r <= -math.pi else r


def _clamp(a: float, b: float) -> float:
    """a limited to [-b, b], sign kept."""
    return b if a > b else -b if a < -b else a


def _switch(e: float, accel: float, dt: float) -> float:
    """The switching curve sgn(e) sqrt(2 accel |e|) in its discrete-time form.

    The command is applied for the next dt, so decelerating by accel dt per
    tick from rate u covers u (u + accel dt) / (2 accel): the curve that stops
    exactly on e = 0 is sqrt(2 accel |e| + q^2) - q with q = accel dt / 2
    (the notes' curve as dt -> 0). Once on it, each tick drops the rate by
    exactly accel dt. Below |e| = accel dt^2 it would ask for more than the
    whole error in one tick, so |e| / dt (dead-beat) is used there. Without
    these two O(dt) corrections the loop overshoots by about u_peak dt / 2
    and then limit-cycles by +-accel dt / 2 every tick.
    """
    m = abs(e)
    q = 0.5 * accel * dt
    return math.copysign(min(math.sqrt(2.0 * accel * m + q * q) - q, m / dt), e)


def errors(x: float, y: float, theta: float, target: Target) -> tuple[float, float, float]:
    """(e_x, e_y, e_theta): the target relative to the robot, in the target's frame.

    e_x > 0: target ahead along its path; e_y > 0: target's path to the
    robot's left (robot right of the path); e_theta = theta_t - theta in
    (-pi, pi]. Units m, m, rad. (e_y is the method notes' negated: see the
    module docstring.)
    """
    dx = target.x - x
    dy = target.y - y
    c = math.cos(target.theta)
    s = math.sin(target.theta)
    return (dx * c + dy * s, -dx * s + dy * c, wrap_angle(target.theta - theta))


def landing_heading(e_y: float, theta_t: float, c: float) -> float:
    """theta_p: the heading of the cubic landing curve e_y = c s^3 at offset e_y, rad.

    c > 0 (1/m^2) sets how steeply the curve lands: larger c turns harder
    towards the path. Tends to theta_t +- pi/2 far from the path.
    """
    if e_y == 0.0:
        return wrap_angle(theta_t)
    slope = 3.0 * c * (abs(e_y) / c) ** _TWO_THIRDS
    return wrap_angle(theta_t + math.copysign(math.atan(slope), e_y))


def track(
    x: float,
    y: float,
    theta: float,
    v: float,
    omega: float,
    target: Target,
    limits: Limits,
    dt: float,
    c: float,
) -> tuple[float, float]:
    """New commanded (v, omega) after one tick of dt s (m/s, rad/s).

    Inputs: the robot's pose (m, m, rad), its current speed and turn rate,
    the target, the limits, and the landing-curve constant c (1/m^2, > 0).
    Each output differs from the input by at most max_accel dt (max_turn_accel
    dt) and lies within +-max_speed (+-max_turn_rate); if the input already
    exceeds a speed limit, the speed limit wins.
    """
    e_x, e_y, e_theta = errors(x, y, theta, target)

    # eqs. (6)-(7)
    a = limits.max_accel
    v_s = (target.v - v * math.cos(e_theta) + target.omega * e_y) + _switch(e_x, a, dt)
    v_new = _clamp(v + _clamp(v_s / dt, a) * dt, limits.max_speed)

    # eqs. (4)-(5), omega_p = omega_t
    al = limits.max_turn_accel
    d_theta = wrap_angle(landing_heading(e_y, target.theta, c) - theta)
    omega_s = target.omega + _switch(d_theta, al, dt)
    omega_new = _clamp(omega + _clamp((omega_s - omega) / dt, al) * dt, limits.max_turn_rate)
    return v_new, omega_new

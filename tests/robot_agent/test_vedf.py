"""Tests for the virtual electric dipole field, eq. (3)."""

from __future__ import annotations

import math

import pytest

from robot_agent.controllers import vedf

SQRT3 = math.sqrt(3.0)

# (point at the given phi, alpha, expected f, expected angle of f), worked by hand:
# alpha = 0.5:
#   phi = 0:     c=1, s=0                      -> f = (1, 0),            angle 0
#   phi = pi/2:  c=0, s=1                      -> f = (-0.5, 0),         angle pi
#   phi = pi/4:  c^2 = s^2 = sc = 1/2          -> f = (0.25, 0.75),      angle atan(3)
#   phi = 3pi/4: c^2 = s^2 = 1/2, sc = -1/2    -> f = (0.25, -0.75),     angle -atan(3)
#   phi = -pi/3: c^2 = 1/4, s^2 = 3/4, sc = -sqrt3/4
#                -> f = (1/4 - 3/8, -1.5 sqrt3/4) = (-1/8, -3 sqrt3/8),  angle -(pi - atan(3 sqrt3))
# alpha = 1: f = (cos^2 - sin^2, 2 sin cos) = (cos 2phi, sin 2phi), angle 2 phi (wrapped):
#   0 -> (1, 0); pi/2 -> (-1, 0), pi; pi/4 -> (0, 1), pi/2; 3pi/4 -> (0, -1), -pi/2;
#   -pi/3 -> (-1/2, -sqrt3/2), -2pi/3
CASES = [
    ((2.0, 0.0), 0.5, (1.0, 0.0), 0.0),
    ((0.0, 3.0), 0.5, (-0.5, 0.0), math.pi),
    ((1.0, 1.0), 0.5, (0.25, 0.75), math.atan(3.0)),
    ((-1.0, 1.0), 0.5, (0.25, -0.75), -math.atan(3.0)),
    ((1.0, -SQRT3), 0.5, (-0.125, -3.0 * SQRT3 / 8.0), -(math.pi - math.atan(3.0 * SQRT3))),
    ((2.0, 0.0), 1.0, (1.0, 0.0), 0.0),
    ((0.0, 3.0), 1.0, (-1.0, 0.0), math.pi),
    ((1.0, 1.0), 1.0, (0.0, 1.0), math.pi / 2.0),
    ((-1.0, 1.0), 1.0, (0.0, -1.0), -math.pi / 2.0),
    ((1.0, -SQRT3), 1.0, (-0.5, -SQRT3 / 2.0), -2.0 * math.pi / 3.0),
]


@pytest.mark.parametrize(("point", "alpha", "f", "angle"), CASES)
def test_field_at_hand_computed_points(point, alpha, f, angle):
    fx, fy = vedf.field(point[0], point[1], alpha)
    assert fx == pytest.approx(f[0], abs=1e-12)
    assert fy == pytest.approx(f[1], abs=1e-12)
    assert vedf.direction(point[0], point[1], alpha) == pytest.approx(angle, abs=1e-12)


@pytest.mark.parametrize("alpha", [0.3, 0.5, 1.0, 2.0])
def test_field_is_polar_cos_and_alpha_sin(alpha):
    # radial part cos phi, tangential part alpha sin phi (method notes)
    for phi in [k * 0.37 - 3.0 for k in range(17)]:
        fx, fy = vedf.field(1.7 * math.cos(phi), 1.7 * math.sin(phi), alpha)
        radial = fx * math.cos(phi) + fy * math.sin(phi)
        tangential = -fx * math.sin(phi) + fy * math.cos(phi)
        assert radial == pytest.approx(math.cos(phi), abs=1e-12)
        assert tangential == pytest.approx(alpha * math.sin(phi), abs=1e-12)


@pytest.mark.parametrize("alpha", [0.5, 1.0])
def test_invariant_under_phi_plus_pi(alpha):
    for x, y in [(1.0, 0.3), (-0.2, 2.0), (0.7, -0.7), (-3.0, -1.0), (0.0, 1.0)]:
        a = vedf.field(x, y, alpha)
        b = vedf.field(-x, -y, alpha)
        assert a == pytest.approx(b, abs=1e-12)


def test_field_does_not_depend_on_radius():
    assert vedf.field(0.3, 0.4, 0.5) == pytest.approx(vedf.field(30.0, 40.0, 0.5), abs=1e-12)


def test_singular_and_axis_points():
    for alpha in (0.5, 1.0):
        assert vedf.field(0.0, 0.0, alpha) == (1.0, 0.0)
        assert vedf.approach_heading(0.0, 0.0, alpha) == 0.0
        # behind on the axis: straight in; ahead on the axis: the degenerate line, straight out
        assert vedf.approach_heading(-1.0, 0.0, alpha) == pytest.approx(0.0, abs=1e-12)
        assert vedf.approach_heading(1.0, 0.0, alpha) == pytest.approx(0.0, abs=1e-12)
        assert vedf.line_constant(1.0, 0.0, alpha) == math.inf
        assert vedf.line_constant(0.0, 0.0, alpha) == 0.0


def test_line_constant_is_conserved_along_the_field():
    alpha = 0.5
    x, y = -1.2, 0.9
    k0 = vedf.line_constant(x, y, alpha)
    for _ in range(200):
        th = vedf.approach_heading(x, y, alpha)
        x += 1e-3 * math.cos(th)
        y += 1e-3 * math.sin(th)
    assert vedf.line_constant(x, y, alpha) == pytest.approx(k0, rel=1e-2)
    # beside the origin the line's widest point is the start itself
    assert vedf.line_constant(0.0, 0.8, alpha) == pytest.approx(0.8)


def _follow(x: float, y: float, alpha: float) -> tuple[float, float, float, float]:
    """Euler-integrate approach_heading at unit speed; step shrinks near the origin."""
    travelled = 0.0
    th = vedf.approach_heading(x, y, alpha)
    for _ in range(20000):
        r = math.hypot(x, y)
        if r < 1e-4:
            break
        h = min(5e-3, 0.05 * r)
        th = vedf.approach_heading(x, y, alpha)
        x += h * math.cos(th)
        y += h * math.sin(th)
        travelled += h
    return x, y, th, travelled


@pytest.mark.parametrize("alpha", [0.5, 1.0])
@pytest.mark.parametrize(
    "start",
    [
        (-1.5, 0.8),  # behind-left
        (-1.5, -0.6),  # behind-right
        (-0.4, 0.05),  # just behind, nearly on the axis
        (0.0, 1.0),  # beside, left
        (0.0, -0.5),  # beside, right
        (0.5, 0.6),  # ahead: loops round and comes in from behind
    ],
)
def test_following_approach_heading_arrives_at_origin_heading_plus_x(alpha, start):
    x, y, th, travelled = _follow(start[0], start[1], alpha)
    assert math.hypot(x, y) < 1e-4
    assert abs(th) < math.radians(3.0)
    # it slid along its field line: no longer than the whole loop (< 2 pi k)
    assert travelled < 2.0 * math.pi * vedf.line_constant(start[0], start[1], alpha)


def test_behind_closes_in_and_minus_f_would_arrive_head_on():
    alpha = 0.5
    # from behind the heading points towards the origin (closing in)
    for x, y in [(-1.0, 0.5), (-1.0, -0.5), (-0.1, 0.3)]:
        th = vedf.approach_heading(x, y, alpha)
        assert math.cos(th) * (-x) + math.sin(th) * (-y) > 0.0
    # just ahead of the origin +f points away (+x); -f would arrive heading -x
    th = vedf.approach_heading(0.05, 0.001, alpha)
    assert abs(th) < 0.1


def test_to_local_and_back():
    # origin at (1, 2), local x axis pointing along common +y
    x, y = vedf.to_local(1.0, 3.0, 1.0, 2.0, math.pi / 2.0)
    assert (x, y) == pytest.approx((1.0, 0.0), abs=1e-12)
    x, y = vedf.to_local(0.0, 2.0, 1.0, 2.0, math.pi / 2.0)
    assert (x, y) == pytest.approx((0.0, 1.0), abs=1e-12)  # common -x is local left
    x, y = vedf.to_local(3.0, -1.0, 0.0, 0.0, 0.0)
    assert (x, y) == pytest.approx((3.0, -1.0), abs=1e-12)
    # distance preserved
    x, y = vedf.to_local(0.3, -0.4, -1.0, 0.5, 2.1)
    assert math.hypot(x, y) == pytest.approx(math.hypot(1.3, -0.9))


def test_from_local_angle_wraps():
    assert vedf.from_local_angle(0.0, 0.5) == pytest.approx(0.5)
    assert vedf.from_local_angle(math.pi / 2, math.pi / 2) == pytest.approx(math.pi)
    assert vedf.from_local_angle(3.0, 1.0) == pytest.approx(4.0 - 2 * math.pi)
    assert vedf.from_local_angle(-math.pi, 0.0) == pytest.approx(math.pi)
    a = vedf.from_local_angle(-3.0, -1.0)
    assert -math.pi < a <= math.pi
    assert a == pytest.approx(-4.0 + 2 * math.pi)


def test_round_trip_heading_through_frames():
    # a heading computed in the local frame, moved to the common frame, steers
    # towards the same common-frame point
    ox, oy, rot = 2.0, -1.0, 0.7
    px, py = 0.5, -0.2
    lx, ly = vedf.to_local(px, py, ox, oy, rot)
    th = vedf.from_local_angle(vedf.approach_heading(lx, ly, 0.5), rot)
    step = 1e-3
    nx, ny = vedf.to_local(px + step * math.cos(th), py + step * math.sin(th), ox, oy, rot)
    local_th = math.atan2(ny - ly, nx - lx)
    assert local_th == pytest.approx(vedf.approach_heading(lx, ly, 0.5), abs=1e-9)

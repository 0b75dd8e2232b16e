"""Tests for the bang-bang path tracker, eqs. (4)-(7)."""

from __future__ import annotations

import itertools
import math

import pytest

from robot_agent.controllers import bangbang as bb
from robot_agent.controllers.bangbang import Limits, Target

LIM = Limits(max_speed=0.13, max_turn_rate=2.0, max_accel=0.5, max_turn_accel=4.0)
DT = 0.05
C = 2.0


def still(x: float, y: float, theta: float = 0.0) -> Target:
    return Target(x=x, y=y, theta=theta, v=0.0, omega=0.0)


# --- errors and the landing curve -------------------------------------------


def test_errors_in_target_frame():
    # target heading +y, 1 m ahead of the robot along its path, 0.5 m to the robot's left
    # (robot at (0.5, 0), target at (0, 1)): along track e_x = 1, path to the left: e_y > 0
    e_x, e_y, e_t = bb.errors(0.5, 0.0, math.pi / 2, Target(0.0, 1.0, math.pi / 2, 0.0, 0.0))
    assert e_x == pytest.approx(1.0)
    assert e_y == pytest.approx(0.5)
    assert e_t == pytest.approx(0.0)
    # robot LEFT of a path along +x: e_y < 0
    assert bb.errors(0.0, 0.2, 0.0, still(1.0, 0.0))[1] == pytest.approx(-0.2)
    # target behind: e_x < 0
    assert bb.errors(1.0, 0.0, 0.0, still(0.0, 0.0))[0] == pytest.approx(-1.0)


def test_heading_error_is_wrapped():
    e_t = bb.errors(0.0, 0.0, -3.0, still(0.0, 0.0, 3.0))[2]
    assert e_t == pytest.approx(6.0 - 2 * math.pi)
    assert bb.wrap_angle(-math.pi) == math.pi
    assert bb.wrap_angle(math.pi) == math.pi
    assert bb.wrap_angle(7.0) == pytest.approx(7.0 - 2 * math.pi)


def test_landing_heading_hand_values():
    # c = 1, e_y = 1:     slope 3 * 1 * 1^(2/3) = 3
    assert bb.landing_heading(1.0, 0.0, 1.0) == pytest.approx(math.atan(3.0))
    # c = 1, e_y = 1/8:   slope 3 * (1/8)^(2/3) = 3/4 (an integer 2/3 would give 3)
    assert bb.landing_heading(0.125, 0.0, 1.0) == pytest.approx(math.atan(0.75))
    # c = 8, e_y = -1:    slope 3 * 8 * (1/8)^(2/3) = 6, negative side
    assert bb.landing_heading(-1.0, 0.5, 8.0) == pytest.approx(0.5 - math.atan(6.0))
    assert bb.landing_heading(0.0, 0.3, 1.0) == 0.3
    # far from the path: nearly perpendicular
    assert bb.landing_heading(1e4, 0.0, 1.0) == pytest.approx(math.pi / 2, abs=1e-3)


# --- signs -------------------------------------------------------------------


def test_target_ahead_accelerates_forward():
    v, _ = bb.track(0.0, 0.0, 0.0, 0.0, 0.0, still(1.0, 0.0), LIM, DT, C)
    assert v == pytest.approx(LIM.max_accel * DT)


def test_target_behind_reverses_or_brakes():
    v, _ = bb.track(0.0, 0.0, 0.0, 0.0, 0.0, still(-1.0, 0.0), LIM, DT, C)
    assert v == pytest.approx(-LIM.max_accel * DT)
    v, _ = bb.track(0.0, 0.0, 0.0, 0.1, 0.0, still(-1.0, 0.0), LIM, DT, C)
    assert v == pytest.approx(0.1 - LIM.max_accel * DT)


@pytest.mark.parametrize("theta_t", [0.0, 1.0, -2.5, math.pi])
def test_path_to_the_left_turns_left_and_to_the_right_turns_right(theta_t):
    c, s = math.cos(theta_t), math.sin(theta_t)
    left = Target(0.5 * c - 0.3 * s, 0.5 * s + 0.3 * c, theta_t, 0.0, 0.0)
    right = Target(0.5 * c + 0.3 * s, 0.5 * s - 0.3 * c, theta_t, 0.0, 0.0)
    _, w_left = bb.track(0.0, 0.0, theta_t, 0.0, 0.0, left, LIM, DT, C)
    _, w_right = bb.track(0.0, 0.0, theta_t, 0.0, 0.0, right, LIM, DT, C)
    assert w_left > 0.0
    assert w_right < 0.0


def test_aligned_on_the_path_holds_straight():
    v, w = bb.track(0.0, 0.0, 0.0, 0.08, 0.0, Target(0.0, 0.0, 0.0, 0.08, 0.0), LIM, DT, C)
    assert v == pytest.approx(0.08)
    assert w == 0.0


# --- limits ------------------------------------------------------------------


def test_one_step_respects_accel_and_speed_limits():
    vals = (-1.0, -0.2, 0.0, 0.05, 1.3)
    angles = (-3.0, -0.5, 0.0, 0.7, math.pi)
    for tx, ty, tth, th, v, w in itertools.product(
        vals, vals, angles, angles, (-0.13, 0.0, 0.1), (-2.0, 0.0, 1.5)
    ):
        tgt = Target(tx, ty, tth, 0.08, 0.3)
        v_new, w_new = bb.track(0.0, 0.0, th, v, w, tgt, LIM, DT, C)
        assert abs(v_new - v) <= LIM.max_accel * DT + 1e-12
        assert abs(w_new - w) <= LIM.max_turn_accel * DT + 1e-12
        assert abs(v_new) <= LIM.max_speed
        assert abs(w_new) <= LIM.max_turn_rate


def test_speed_limit_caps_a_long_run():
    v, w = 0.0, 0.0
    for _ in range(100):
        v, w = bb.track(0.0, 0.0, 0.0, v, w, still(10.0, 0.0), LIM, DT, C)
        assert v <= LIM.max_speed
    assert v == LIM.max_speed


# --- switching curve ---------------------------------------------------------


def test_double_integrator_reaches_target_on_the_switching_curve():
    a, d, dt = 0.5, 0.5, 0.01
    lim = Limits(max_speed=10.0, max_turn_rate=2.0, max_accel=a, max_turn_accel=4.0)
    tgt = still(d, 0.0)
    x, v = 0.0, 0.0
    decel_start = None
    xs = []
    for k in range(400):
        v_new, w = bb.track(x, 0.0, 0.0, v, 0.0, tgt, lim, dt, C)
        assert w == 0.0
        if decel_start is None and v_new < v:
            decel_start = (d - x, v)
        v = v_new
        x += v * dt
        xs.append(x)
        if decel_start is not None and d - x >= 0.0:
            # once braking, never above the curve by more than one step of accel
            assert v <= math.sqrt(2.0 * a * (d - x)) + a * dt + 1e-9
        if k * dt >= 2.0 * math.sqrt(d / a) + 0.2:
            break
    assert decel_start is not None
    e_x, v_at = decel_start
    # braking starts where the speed meets v = sqrt(2 a |e_x|), at the midpoint
    assert v_at == pytest.approx(math.sqrt(2.0 * a * e_x), abs=a * dt)
    assert e_x == pytest.approx(d / 2.0, abs=v_at * dt + 1e-3)
    # arrives in about the time-optimal 2 sqrt(d / a), with no real overshoot
    assert max(xs) - d < 2.0 * a * dt * dt
    assert abs(x - d) < 2.0 * a * dt * dt
    assert abs(v) < 2.0 * a * dt
    t_arrive = (next(i for i, xi in enumerate(xs) if d - xi < 1e-5) + 1) * dt
    assert t_arrive == pytest.approx(2.0 * math.sqrt(d / a), abs=2.0 * dt)


def test_heading_switching_curve_turns_in_place_without_overshoot():
    # target straight ahead along +y; robot faces +x: pure heading error of pi/2
    al, dt = 4.0, 0.01
    lim = Limits(max_speed=0.0, max_turn_rate=10.0, max_accel=0.5, max_turn_accel=al)
    tgt = Target(0.0, 0.0, math.pi / 2, 0.0, 0.0)
    th, w = 0.0, 0.0
    peak = 0.0
    for _ in range(300):
        _, w = bb.track(0.0, 0.0, th, 0.0, w, tgt, lim, dt, C)
        th += w * dt
        peak = max(peak, th)
    assert th == pytest.approx(math.pi / 2, abs=1e-3)
    assert peak - math.pi / 2 < 2.0 * al * dt * dt
    assert abs(w) < 2.0 * al * dt


# --- closed loop -------------------------------------------------------------


def _simulate(target_at, pose, steps, dt=DT, lim=LIM, c=C):
    x, y, th = pose
    v = w = 0.0
    log = []
    for k in range(steps):
        tgt = target_at(k * dt)
        v, w = bb.track(x, y, th, v, w, tgt, lim, dt, c)
        x += v * math.cos(th) * dt
        y += v * math.sin(th) * dt
        th += w * dt
        log.append((*bb.errors(x, y, th, target_at((k + 1) * dt)), v))
    return log


def test_tracks_a_straight_line_from_a_lateral_offset():
    vt = 0.08

    def target_at(t: float) -> Target:
        return Target(0.1 + vt * t, 0.0, 0.0, vt, 0.0)

    for y0 in (0.3, -0.3):
        log = _simulate(target_at, (0.0, y0, 0.0), steps=int(30 / DT))
        tail = log[-100:]
        assert max(abs(e[1]) for e in tail) < 5e-3
        assert max(abs(e[2]) for e in tail) < math.radians(3.0)
        assert max(abs(e[0]) for e in tail) < 1e-2
        # settled, not limit-cycling by a_max dt / 2 each tick
        assert max(abs(e[3] - vt) for e in tail) < 1e-3
        # it never ran away sideways
        assert max(abs(e[1]) for e in log) <= abs(y0) + 1e-3


def test_tracks_a_target_on_a_circle():
    radius, vt = 0.5, 0.08
    wt = vt / radius

    def target_at(t: float) -> Target:
        a = wt * t
        return Target(radius * math.sin(a), radius - radius * math.cos(a), a, vt, wt)

    log = _simulate(target_at, (0.0, -0.2, 0.3), steps=int(40 / DT))
    assert max(math.hypot(e[0], e[1]) for e in log) < 0.3  # bounded
    tail = log[-100:]
    assert max(abs(e[1]) for e in tail) < 5e-3
    assert max(abs(e[0]) for e in tail) < 1e-2
    assert max(abs(e[2]) for e in tail) < math.radians(3.0)

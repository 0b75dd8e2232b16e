"""The guider's FSM: every Table I transition (E1G, E2G, E3G), Alg. 1, relaying."""

from __future__ import annotations

import math
from dataclasses import replace

from robot_agent.controllers import radio
from robot_agent.controllers.guider import (
    FIC,
    LINE,
    STOP_S,
    GuiderController,
    follow_in_contact,
    slot_relative,
)
from robot_agent.interfaces import (
    AgentConfig,
    Message,
    Neighbour,
    SensePacket,
    TeamMember,
)
from robot_agent.params import gains
from tests.support.robots import PAPER_ROBOT

PARAMS = PAPER_ROBOT
TEAM = (
    TeamMember("G1", "guider", 1, 0), TeamMember("G2", "guider", 1, 1),
    TeamMember("G3", "guider", 2, 0), TeamMember("G4", "guider", 2, 1),
    TeamMember("L", "leader", 0, 0), TeamMember("P", "pusher", 0, 0),
)


def config(robot_id: str = "G2") -> AgentConfig:
    return AgentConfig(run="t", robot_id=robot_id, role="guider", dt=0.05, robot=PARAMS,
                       team=TEAM, object_radii=(0.14, 0.12))


def packet(tick: int = 0, ranges: tuple[float, ...] | None = None, neighbours=(), inbox=(),
           heading: float = 0.0) -> SensePacket:
    n = len(PARAMS.sensor_angles)
    return SensePacket(tick=tick, time=tick * 0.05,
                       ranges=ranges if ranges is not None else (PARAMS.sensing_range,) * n,
                       neighbours=tuple(neighbours), heading=heading, v=0.0, omega=0.0,
                       inbox=tuple(inbox))


def order(to: str, n: int, cmd: str, row: int = 1, style: int = 1, phi: float = 0.0,
          hop: int = 0) -> Message:
    p = radio.order(to, n, cmd, row, style, 0.0, phi)
    p["hop"] = hop
    return Message("G1", p)


def test_initial_state_is_stop_in_own_row() -> None:
    c = GuiderController()
    s = c.initial_state(config())
    assert c.state_name(s) == STOP_S and s.row == 1 and s.style == 1


def test_stop_commands_zero_and_gossips_own_state() -> None:
    c = GuiderController()
    s, cmd, out = c.step(c.initial_state(config()), packet(), config())
    assert (cmd.v, cmd.omega) == (0.0, 0.0)
    gs = [p for p in out if p["kind"] == "gs"]
    assert gs and ["G2", radio.CODES["stop"], 1, -1, 0] in gs[0]["t"]


def test_E1G_order_starts_following_in_contact() -> None:
    c = GuiderController()
    s, _, _ = c.step(c.initial_state(config()), packet(inbox=[order("G2", 3, "fic", 2, -1)]),
                     config())
    assert s.mode == FIC and s.style == -1 and s.target_row == 2 and s.order_n == 3


def test_E2G_order_starts_lining_up() -> None:
    c = GuiderController()
    s0 = replace(c.initial_state(config()), mode=FIC, order_n=3)
    s, _, _ = c.step(s0, packet(inbox=[order("G2", 4, "line", 1, 1, phi=1.0)]), config())
    assert s.mode == LINE and s.phi == 1.0 and s.order_n == 4


def test_old_order_is_ignored() -> None:
    c = GuiderController()
    s0 = replace(c.initial_state(config()), order_n=7)
    s, _, _ = c.step(s0, packet(inbox=[order("G2", 5, "fic")]), config())
    assert s.mode == STOP_S


def test_E3G_stops_at_the_reference_point() -> None:
    # The guider stands exactly at p1 of eq. (8): the leader 2r + eps to its left.
    c = GuiderController()
    s0 = replace(c.initial_state(config()), mode=LINE, target_row=1, gamma=0.0, phi=0.0,
                 order_n=4)
    lead = Neighbour("L", 0.25, math.pi / 2)
    s, cmd, _ = c.step(s0, packet(neighbours=[lead]), config())
    assert s.mode == STOP_S and s.row == 1 and (cmd.v, cmd.omega) == (0.0, 0.0)


def test_lining_up_moves_while_far_from_the_reference_point() -> None:
    c = GuiderController()
    s0 = replace(c.initial_state(config()), mode=LINE, target_row=1, gamma=0.0,
                 phi=math.pi / 2, order_n=4)
    # leader ahead-left: the slot is 0.2 m ahead, 0.27 m left... guider is outside and behind
    lead = Neighbour("L", math.hypot(0.2, 0.52), math.atan2(0.52, 0.2))
    s, cmd, _ = c.step(s0, packet(neighbours=[lead]), config())
    assert s.mode == LINE
    assert cmd.v >= 0.0 and cmd.omega != 0.0


def test_slot_relative_is_eq8_in_a_compass_frame() -> None:
    # leader 1 m due north of the guider (heading east, bearing +90 deg)
    sx, sy = slot_relative(1.0, math.pi / 2, 0.0, 0.0, 1, 0.25)
    assert math.isclose(sx, 0.0, abs_tol=1e-12) and math.isclose(sy, 0.75)
    # same geometry, guider heading north: bearing 0
    sx2, sy2 = slot_relative(1.0, 0.0, math.pi / 2, 0.0, 1, 0.25)
    assert math.isclose(sx, sx2, abs_tol=1e-12) and math.isclose(sy, sy2)


def test_alg1_lost_contact_turns_towards_the_row_side() -> None:
    g = gains(config())
    free = (PARAMS.sensing_range,) * len(PARAMS.sensor_angles)
    row1 = follow_in_contact(free, PARAMS.sensor_angles, +1, g, lost=0)
    row2 = follow_in_contact(free, PARAMS.sensor_angles, -1, g, lost=0)
    assert row1.v > 0 and row1.omega > 0  # counter-clockwise, 1st row
    assert row2.v > 0 and row2.omega < 0  # clockwise, 2nd row
    # nothing seen since the order: straight on (Alg. 1's last case)
    straight = follow_in_contact(free, PARAMS.sensor_angles, +1, g, lost=-1)
    assert straight.v > 0 and straight.omega == 0.0


def _ring(**at: float) -> tuple[float, ...]:
    out = []
    for a in PARAMS.sensor_angles:
        d = round(math.degrees(a))
        out.append(at.get(f"a{d}".replace("-", "m"), PARAMS.sensing_range))
    return tuple(out)


def test_alg1_too_close_turns_away_in_range_turns_towards() -> None:
    g = gains(config())
    close = follow_in_contact(_ring(a90=0.01, a75=0.01, a105=0.01), PARAMS.sensor_angles, +1, g)
    assert close.omega < 0  # row on the left too close: clockwise, away
    inrange = follow_in_contact(_ring(a90=0.14, a75=0.14, a105=0.14), PARAMS.sensor_angles,
                                +1, g)
    assert inrange.omega > 0  # within s_max but beyond s_desired: towards


def test_blocked_front_turns_in_place_away_from_the_boundary() -> None:
    g = gains(config())
    cmd = follow_in_contact(_ring(a0=0.02), PARAMS.sensor_angles, +1, g)
    assert cmd.v == 0.0 and cmd.omega < 0


def test_orders_for_others_are_relayed_once_per_retry_period() -> None:
    c = GuiderController()
    cfg = config()
    s, _, out = c.step(c.initial_state(cfg), packet(0, inbox=[order("G9", 2, "fic", hop=1)]), cfg)
    relayed = [p for p in out if p["kind"] == "order"]
    assert len(relayed) == 1 and relayed[0]["hop"] == 2 and relayed[0]["to"] == "G9"
    s, _, out = c.step(s, packet(1, inbox=[order("G9", 2, "fic", hop=1)]), cfg)
    assert not [p for p in out if p["kind"] == "order"]
    assert s.mode == STOP_S


def test_orders_stop_at_the_hop_limit() -> None:
    c = GuiderController()
    cfg = config()
    _, _, out = c.step(c.initial_state(cfg),
                       packet(inbox=[order("G9", 2, "fic", hop=radio.MAX_HOPS)]), cfg)
    assert not [p for p in out if p["kind"] == "order"]


def test_step_is_deterministic() -> None:
    c = GuiderController()
    cfg = config()
    pk = packet(inbox=[order("G2", 1, "fic")])
    a = c.step(c.initial_state(cfg), pk, cfg)
    b = c.step(c.initial_state(cfg), pk, cfg)
    assert a == b


def test_lane_follower_steers_for_its_waypoint_and_holds_at_the_end() -> None:
    from robot_agent.controllers.guider import follow_lane

    g = gains(config())
    free = (PARAMS.sensing_range,) * len(PARAMS.sensor_angles)
    lane = ((0.0, -0.3), (1.0, -0.3))
    cmd, wp = follow_lane(free, PARAMS.sensor_angles, +1, g, lane, 0, 0.0, 0.0, 0.0)
    assert wp == 0 and cmd.omega < 0  # waypoint on the right: clockwise
    # past the first waypoint it moves on; at the last one it holds still
    cmd, wp = follow_lane(free, PARAMS.sensor_angles, +1, g, lane, 0, 0.05, -0.3, 0.0)
    assert wp == 1 and cmd.v > 0
    cmd, wp = follow_lane(free, PARAMS.sensor_angles, +1, g, lane, 1, 0.98, -0.3, 0.0)
    assert (cmd.v, cmd.omega) == (0.0, 0.0)


def test_lane_follower_goes_round_a_body_in_its_way() -> None:
    from robot_agent.controllers.guider import follow_lane

    g = gains(config())
    free = (PARAMS.sensing_range,) * len(PARAMS.sensor_angles)
    lane = ((2.0, 0.0),)
    body = Neighbour("G9", 0.25, 0.0)  # dead ahead, 5 cm surface to surface
    cmd, _ = follow_lane(free, PARAMS.sensor_angles, -1, g, lane, 0, 0.0, 0.0, 0.0, (body,))
    assert cmd.omega > 0  # boundary on the right: it turns left, outwards, round the body


def test_lane_follower_passes_a_waypoint_a_body_lies_on() -> None:
    """G12 killed in the left row's outside lane (paper-two-obstacles, 40 s):
    the next follower went round it, then turned back for the waypoint on
    the body's far side, behind it, and circled there for ever."""
    from robot_agent.controllers.guider import follow_lane

    g = gains(config())
    free = (PARAMS.sensing_range,) * len(PARAMS.sensor_angles)
    lane = ((0.0, 0.27), (0.52, 0.27), (0.78, 0.27), (1.05, 0.27), (1.57, 0.27))
    # 0.85 m on and 0.13 m outside the lane, heading back (-166 deg); the
    # dead guider 0.26 m away, 9 deg off its nose, lies on waypoints 1 and 2
    heading = -2.896
    body = Neighbour("G12", 0.26, math.radians(9.0))
    _, wp = follow_lane(free, PARAMS.sensor_angles, -1, g, lane, 1, 0.845, 0.399, heading,
                        (body,))
    assert wp == 3
    # the same place with nobody there: it goes back for waypoint 1
    _, wp = follow_lane(free, PARAMS.sensor_angles, -1, g, lane, 1, 0.845, 0.399, heading)
    assert wp == 1
    # the last waypoint (the slot) is never skipped, whoever stands on it
    on_end = Neighbour("G3", 0.05, 0.0)
    _, wp = follow_lane(free, PARAMS.sensor_angles, -1, g, lane, 4, 1.52, 0.27, 0.0,
                        (on_end,))
    assert wp == 4


def test_virtual_ring_sees_range_and_bearing_robots_beyond_the_rays() -> None:
    from robot_agent.controllers.guider import _sectors, _synthetic

    g = gains(config())
    sec = _sectors(PARAMS.sensor_angles)
    free = (PARAMS.sensing_range,) * len(PARAMS.sensor_angles)
    ring = _synthetic(free, sec, (Neighbour("G1", 0.45, math.pi / 2),), g.r, g.fic_horizon,
                      g.s_max)
    left = sec.angles.index(min(sec.angles, key=lambda a: abs(a - math.pi / 2)))
    assert math.isclose(ring[left], 0.25, abs_tol=1e-9)  # 0.45 - 2r, beyond s_max
    assert min(ring[i] for i in sec.side_r) == g.fic_horizon


def test_sparse_ring_gets_virtual_rays() -> None:
    from robot_agent.controllers.guider import _sectors

    epuck = tuple(math.radians(a) for a in (-10, -40, -90, -160, 160, 90, 40, 10))
    sec = _sectors(epuck)
    assert sec.n_real == 8 and len(sec.angles) > 16
    assert sec.side_l and sec.side_r


def test_rear_fill_lines_up_beside_the_pusher_at_the_lanes_end() -> None:
    c = GuiderController()
    p = radio.order("G2", 9, "fic", 2, -1, 0.0, 0.0, [(-0.3, 0.0)], "P", True)
    s, _, _ = c.step(c.initial_state(config()), packet(inbox=[Message("L", p)]), config())
    assert s.mode == FIC and s.ref == "P" and s.auto
    # at the lane's end (odometry) it lines up by itself, on the pusher's reading
    s = replace(s, dx=-0.3, dy=0.0, wp=0)
    pusher = Neighbour("P", 0.4, math.radians(-40))
    s, cmd, _ = c.step(s, packet(1, neighbours=[pusher]), config())
    assert s.mode == LINE and s.order_n == 9 and cmd.v >= 0.0
    # the point is fixed where the reading put it: p^P + (2r + eps) to the
    # pusher's left (row 2's side), kept by odometry
    sx, sy = slot_relative(0.4, math.radians(-40), 0.0, 0.0, 2, 0.25)
    assert s.fix is not None and math.dist(s.fix, (-0.3 + sx, sy)) < 1e-9
    # E3G there, whatever the pusher does meanwhile
    s = replace(s, dx=s.fix[0], dy=s.fix[1])
    gone = Neighbour("P", 0.6, 0.0)
    s, cmd, _ = c.step(s, packet(2, neighbours=[gone]), config())
    assert s.mode == STOP_S and s.row == 2 and (cmd.v, cmd.omega) == (0.0, 0.0)


def test_rear_fill_prefers_the_leaders_map_checked_estimate() -> None:
    c = GuiderController()
    p = radio.order("G2", 9, "fic", 2, -1, 0.0, 0.0, [(-0.3, 0.0)], "P", True, (-0.2, 0.25))
    s, _, _ = c.step(c.initial_state(config()), packet(inbox=[Message("L", p)]), config())
    s = replace(s, dx=-0.3, dy=0.0)
    s, _, _ = c.step(s, packet(1, neighbours=[Neighbour("P", 0.4, math.radians(-40))]),
                     config())
    assert s.mode == LINE and s.fix == (-0.2, 0.25)


def _gap() -> tuple[Neighbour, Neighbour]:
    """Two guiders 0.25 m ahead, 0.46 m apart (0.26 m between their bodies),
    one on each side of the follower's way."""
    b, d = math.atan2(0.23, 0.25), math.hypot(0.23, 0.25)
    return Neighbour("G1", d, b), Neighbour("G3", d, -b)


def test_a_stalled_lane_follower_squeezes_through_a_gap_its_margin_closes() -> None:
    """Three boxes 2 m apart in a 10 m arena: a routed lane ran between two
    standing guiders 0.26 m apart (body to body). The follower's free-heading
    test wants r + lane_margin beside each body, so it turned in place there
    from 563 s to the end of the run at 1000 s, and the leader waited for it."""
    from robot_agent.controllers.guider import follow_lane

    g = gains(config())
    free = (PARAMS.sensing_range,) * len(PARAMS.sensor_angles)
    lane = ((0.6, 0.0),)
    for sigma in (1, -1):
        cmd, _ = follow_lane(free, PARAMS.sensor_angles, sigma, g, lane, 0, 0.0, 0.0, 0.0,
                             _gap())
        assert cmd.v < 0.01 and abs(cmd.omega) > 1.0  # blocked: it turns in place
        cmd, _ = follow_lane(free, PARAMS.sensor_angles, sigma, g, lane, 0, 0.0, 0.0, 0.0,
                             _gap(), squeeze=True)
        assert cmd.v > 0.2 and cmd.omega == 0.0  # straight through


def test_the_lane_follower_squeezes_after_lane_stall_without_coming_nearer() -> None:
    from robot_agent.controllers.guider import follow_lane

    c = GuiderController()
    cfg = config()
    g = gains(cfg)
    lane = ((0.6, 0.0),)
    s = replace(c.initial_state(cfg), mode=FIC, lane=lane, lost=0, near=0.6,
                stall=g.lane_stall_ticks - 2)
    pk = packet(neighbours=_gap())
    s, cmd, _ = c.step(s, pk, cfg)
    assert s.stall == g.lane_stall_ticks - 1 and cmd.v < 0.01  # still blocked, counting
    s, cmd, _ = c.step(s, pk, cfg)
    assert s.stall == g.lane_stall_ticks
    s, cmd, _ = c.step(s, pk, cfg)
    squeezed, _ = follow_lane(pk.ranges, PARAMS.sensor_angles, s.style, g, lane, 0, 0.0, 0.0,
                              0.0, pk.neighbours, 0.0, squeeze=True)
    assert cmd == squeezed and cmd.v > 0.2
    # it squeezes on, coming nearer, until it passes the waypoint
    s2, _, _ = c.step(replace(s, near=0.62), pk, cfg)
    assert s2.stall == g.lane_stall_ticks
    s2, _, _ = c.step(replace(s, lane=((0.0, 0.0), (0.6, 0.0)), wp=0), pk, cfg)
    assert s2.wp == 1 and s2.stall == 0 and s2.near == 0.6
    # before that, coming 1 cm nearer the waypoint resets the count
    s3, _, _ = c.step(replace(s, stall=5, near=0.62), pk, cfg)
    assert s3.stall == 0 and s3.near == 0.6

"""The pusher's FSM: E1P, E2P of Table I and the packed hold."""

from __future__ import annotations

import math
from dataclasses import replace

from robot_agent.controllers import radio
from robot_agent.controllers._common import clamp
from robot_agent.controllers.pusher import (
    PUSHING,
    STOP_S,
    PusherController,
    centring_turn,
    chain_length,
)
from robot_agent.controllers.radio import CODES, FLANK_LEFT, FLANK_RIGHT
from robot_agent.interfaces import AgentConfig, Message, Neighbour, SensePacket, TeamMember
from robot_agent.params import gains
from tests.support.robots import PAPER_ROBOT

PARAMS = PAPER_ROBOT
CFG = AgentConfig(run="t", robot_id="P", role="pusher", dt=0.05, robot=PARAMS,
                  team=(TeamMember("P", "pusher", 0, 0),), object_radii=(0.14, 0.12))


def ring(**at: float) -> tuple[float, ...]:
    return tuple(at.get(f"a{round(math.degrees(a))}".replace("-", "m"), PARAMS.sensing_range)
                 for a in PARAMS.sensor_angles)


def packet(ranges, neighbours=()) -> SensePacket:
    return SensePacket(tick=0, time=0.0, ranges=ranges, neighbours=tuple(neighbours),
                       heading=0.0, v=0.0, omega=0.0, inbox=())


FAR_LEADER = Neighbour("L", 0.95, 0.0)


def test_E2P_guiders_on_both_sides_push() -> None:
    c = PusherController()
    s, cmd, out = c.step(c.initial_state(CFG), packet(ring(a90=0.05, am90=0.05), [FAR_LEADER]),
                         CFG)
    assert s.mode == PUSHING and cmd.v > 0
    # it tells the leader, by gossip, its state and that both sides are flanked
    assert out == ({"kind": "gs", "t": [["P", CODES["pushing"], FLANK_LEFT | FLANK_RIGHT,
                                         -1, 0]]},)


def test_pusher_gossips_its_free_side() -> None:
    c = PusherController()
    _, _, out = c.step(c.initial_state(CFG), packet(ring(am90=0.05), [FAR_LEADER]), CFG)
    assert out[0]["t"] == [["P", CODES["stop"], FLANK_RIGHT, -1, 0]]


def test_E2P_an_obstacle_replaces_a_row() -> None:
    # a guider's range-and-bearing on the left, a box seen on the right
    c = PusherController()
    g = Neighbour("G9", 0.35, math.radians(45))
    s, cmd, _ = c.step(c.initial_state(CFG), packet(ring(am90=0.1), [g, FAR_LEADER]), CFG)
    assert s.mode == PUSHING and cmd.v > 0


def test_E1P_a_free_side_stops() -> None:
    c = PusherController()
    s, cmd, _ = c.step(c.initial_state(CFG), packet(ring(a90=0.05), [FAR_LEADER]), CFG)
    assert s.mode == STOP_S and (cmd.v, cmd.omega) == (0.0, 0.0)
    s2, _, _ = c.step(s, packet(ring(), []), CFG)  # no guider near at all
    assert s2.mode == STOP_S


def test_E1P_from_pushing() -> None:
    c = PusherController()
    s, _, _ = c.step(c.initial_state(CFG), packet(ring(a90=0.05, am90=0.05), [FAR_LEADER]), CFG)
    s, _, _ = c.step(s, packet(ring(am90=0.05), [FAR_LEADER]), CFG)
    assert s.mode == STOP_S


def test_packed_objects_hold_the_pusher() -> None:
    c = PusherController()
    near = Neighbour("L", chain_length(CFG) + 0.01, 0.0)
    s, cmd, _ = c.step(c.initial_state(CFG), packet(ring(a90=0.05, am90=0.05), [near]), CFG)
    assert s.mode == STOP_S and cmd.v == 0.0


def test_alg3_turns_towards_the_freer_side() -> None:
    c = PusherController()
    # right wall farther than the left: clockwise (right), as Alg. 3's s_{-pi/2} >= s_max case
    _, cmd, _ = c.step(c.initial_state(CFG), packet(ring(a90=0.02, am90=0.14), [FAR_LEADER]),
                       CFG)
    assert cmd.omega < 0
    _, cmd, _ = c.step(c.initial_state(CFG), packet(ring(a90=0.14, am90=0.02), [FAR_LEADER]),
                       CFG)
    assert cmd.omega > 0


def test_the_centring_turn_never_leans_the_chain_further() -> None:
    # The object-ahead term holds whatever heading the centring turn gives.
    # In the e-puck kills a row's gap (read as free) turned the pusher and
    # its ball 10-17 deg off the leader's line and the chain buckled. Beyond
    # push_lean off the leader's bearing, a centring turn away from the
    # leader counts for nothing; one towards it, or within push_lean, stays.
    g = gains(CFG)
    c = PusherController()
    squeezed_left = ring(a90=0.02, am90=0.14)  # the freer side is the right
    centre = clamp(g.push_center_gain * (0.02 - 0.14), -g.push_center_max, g.push_center_max)
    assert centre < 0

    def omega(lead_deg: float) -> float:
        lead = Neighbour("L", 0.95, math.radians(lead_deg))
        _, cmd, _ = c.step(c.initial_state(CFG), packet(squeezed_left, [lead]), CFG)
        return cmd.omega

    # leaning: the leader 10 deg to the left, the turn right is dropped
    lean = math.radians(10)
    assert math.isclose(omega(10), g.push_leader_gain * lean)
    assert centring_turn(0.02, 0.14, lean, g) == 0.0
    # within push_lean the turn counts (Alg. 3 as before)
    small = 0.5 * g.push_lean
    assert math.isclose(omega(math.degrees(small)), g.push_leader_gain * small + centre)
    # the leader 10 deg to the right: the turn right is towards it and counts
    assert math.isclose(omega(-10), -g.push_leader_gain * lean + centre)
    # never seen the leader: as before
    assert centring_turn(0.02, 0.14, None, g) == centre


def test_against_an_object_the_pusher_turns_on_an_arc_never_on_the_spot() -> None:
    # In the e-puck layouts the small rear ball (r 0.02 between the pusher
    # and the 0.035 m ball) was pried out of the chain sideways where the
    # pusher, creeping up to the packed chain at a fifth of its speed,
    # turned 0.2 rad/s towards the leader's bearing: a pivot against it.
    g = gains(CFG)
    c = PusherController()
    both = ring(a90=0.05, am90=0.05)
    lead = Neighbour("L", chain_length(CFG) + g.push_pack_slack + 0.002, math.radians(30))
    s, cmd, _ = c.step(c.initial_state(CFG), packet(ring(a90=0.05, am90=0.05, a0=0.01),
                                                    [lead]), CFG)
    assert s.mode == PUSHING and 0.0 < cmd.v < g.push_speed  # creeping up to the pack
    # an arc of three radii at least (push_turn_radius), turning towards the leader
    assert cmd.omega > 0.0 and cmd.v / cmd.omega >= 3 * PARAMS.radius - 1e-9
    # nothing ahead: it turns as before, at the rate the laws give (an arc under r)
    _, free, _ = c.step(c.initial_state(CFG), packet(both, [lead]), CFG)
    assert free.v / free.omega < PARAMS.radius


def test_pusher_relays_gossip_and_orders() -> None:
    # A guider behind the formation may have only the pusher in radio reach.
    c = PusherController()
    gs = Message("G9", {"kind": "gs", "t": [["G9", CODES["following-in-contact"], 1, 4, 0]]})
    order = Message("G3", radio.order("G9", 12, "line", 1, 1, 0.0, 0.0))
    _, _, out = c.step(c.initial_state(CFG),
                       replace(packet(ring(), [FAR_LEADER]), inbox=(gs, order)), CFG)
    table = out[0]["t"]
    assert ["G9", CODES["following-in-contact"], 1, 4, 1] in table
    relayed = [p for p in out if p.get("kind") == "order"]
    assert relayed and relayed[0]["to"] == "G9" and relayed[0]["hop"] == 1


def test_a_wall_order_walls_a_side_for_its_run_of_the_pusher_s_own_travel() -> None:
    # The left side's rays read nothing (an obstacle 0.16 m away, just beyond
    # s_max), the right is flanked: the pusher stands. The leader's wall order
    # (relayed by G3) walls the left: it pushes, acknowledges the order in its
    # gossip, and stands again once it has driven the order's run.
    c = PusherController()
    order = Message("G3", {**radio.wall_order(7, FLANK_LEFT, 0.1), "hop": 1})
    s, _, _ = c.step(c.initial_state(CFG), packet(ring(am90=0.05), [FAR_LEADER]), CFG)
    assert s.mode == STOP_S
    s, cmd, out = c.step(s, replace(packet(ring(am90=0.05), [FAR_LEADER]), inbox=(order,)),
                         CFG)
    assert s.mode == PUSHING and cmd.v > 0
    assert out[0]["t"] == [["P", CODES["pushing"], FLANK_LEFT | FLANK_RIGHT, 7, 0]]
    moving = replace(packet(ring(am90=0.05), [FAR_LEADER]), v=0.1)  # 5 mm a tick
    for _ in range(19):
        s, _, _ = c.step(s, moving, CFG)
    assert s.mode == PUSHING
    s, _, _ = c.step(s, moving, CFG)
    s, cmd, _ = c.step(s, moving, CFG)
    assert s.mode == STOP_S and cmd.v == 0.0
    # a malformed wall order is ignored, not obeyed and not a crash
    bad = Message("G3", {**radio.wall_order(9, FLANK_LEFT, 1.0), "run": "far"})
    s, _, _ = c.step(s, replace(packet(ring(am90=0.05), [FAR_LEADER]), inbox=(bad,)), CFG)
    assert s.mode == STOP_S and s.wall_n == 7
    # an order addressed to a guider is relayed, not obeyed
    other = Message("G3", {**radio.wall_order(8, FLANK_LEFT, 1.0), "to": "G4"})
    s, _, out = c.step(s, replace(packet(ring(am90=0.05), [FAR_LEADER]), inbox=(other,)), CFG)
    assert s.mode == STOP_S and out[1]["to"] == "G4" and out[1]["hop"] == 1


def test_beyond_the_leader_s_reach_it_pushes_towards_where_it_last_saw_it() -> None:
    # A chain of three objects, buckled, is longer than range-and-bearing
    # reach. Keeping the nearest object dead ahead, the pusher had turned
    # 62 deg off the corridor onto the rear object, drove it into a guider of
    # the row and stood there pushing for good (v 0.1 m/s commanded, 0
    # measured). It now holds the compass direction in which it last saw the
    # leader, the object within 0.35 rad of it as when the leader is in view.
    c = PusherController()
    both = ring(a90=0.05, am90=0.05)
    s, _, _ = c.step(c.initial_state(CFG), packet(both), CFG)
    assert s.lead_dir is None  # never seen: nothing remembered
    lead = Neighbour("L", 0.98, math.radians(-20))
    s, _, _ = c.step(s, replace(packet(both, [lead]), heading=0.5), CFG)
    assert s.lead_dir is not None and math.isclose(s.lead_dir, 0.5 - math.radians(20))
    # out of reach, turned 1.0 rad clockwise of it, the object dead ahead
    obj = ring(a90=0.05, am90=0.05, a0=0.01)
    s2, cmd, _ = c.step(s, replace(packet(obj), heading=s.lead_dir - 1.0), CFG)
    assert s2.mode == PUSHING and cmd.v > 0
    assert cmd.omega > 0.3  # back towards the leader's direction
    assert s2.lead_dir == s.lead_dir  # kept while the leader is out of reach
    # before the first sighting it keeps the object dead ahead (the start)
    _, cmd0, _ = c.step(c.initial_state(CFG), replace(packet(obj), heading=-1.0), CFG)
    assert abs(cmd0.omega) < 1e-9


def test_a_noisy_free_ray_is_no_flank() -> None:
    # 5 mm of range noise: a free side ray reads 1 cm short of s_max. Taken
    # as seen it flanks that side (and the pusher would push with nobody
    # there); with the sensor's noise figure it is within the detection
    # band (4 deviations, 2 cm) and reads as nothing
    c = PusherController()
    short = PARAMS.sensing_range - 0.01
    noisy = packet(ring(a90=0.05, am90=short), [FAR_LEADER])
    exact, _, _ = c.step(c.initial_state(CFG), noisy, CFG)
    assert exact.mode == PUSHING
    cfg = replace(CFG, robot=replace(PARAMS, range_noise=0.005))
    s, cmd, out = c.step(c.initial_state(cfg), noisy, cfg)
    assert s.mode == STOP_S and (cmd.v, cmd.omega) == (0.0, 0.0)
    assert out[0]["t"] == [["P", CODES["stop"], FLANK_LEFT, -1, 0]]
    # something nearer than the threshold is still seen
    near = packet(ring(a90=0.05, am90=PARAMS.sensing_range - 0.03), [FAR_LEADER])
    assert c.step(c.initial_state(cfg), near, cfg)[0].mode == PUSHING

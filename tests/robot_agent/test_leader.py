"""The leader's FSM: E1L, E2L, Algorithm 4's orders (E1G, E2G as the leader
decides them), the VEDF rotation, and the exclusion of a dead guider."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import pytest

from robot_agent.controllers import radio
from robot_agent.controllers.formation import Point, Rows, Side, outside_lane
from robot_agent.controllers.leader import MOVE, STOP_S, LeaderController, Traveller, lanes
from robot_agent.controllers.leader.guards import sole_flank, walled_run
from robot_agent.controllers.leader.lanes import gap_clear, lane_clear, robots_clear, route_lane
from robot_agent.controllers.leader.radio_graph import RadioGraph, hanging
from robot_agent.controllers.leader.state import LeaderState, SlotPick
from robot_agent.controllers.leader.tactics.alternating import (
    pick_ahead,
    pick_creep,
    pick_gather,
    scan_ahead,
)
from robot_agent.controllers.leader.tactics.rear import pick_rear, scan_rear
from robot_agent.controllers.leader.tactics.shift import (
    ROUTE_WORK,
    Budget,
    candidates,
    grid_pick,
    pick_slot,
)
from robot_agent.interfaces import (
    AgentConfig,
    Message,
    Neighbour,
    Pose,
    RobotParams,
    SensePacket,
    StaticMap,
    TeamMember,
)
from tests.support.robots import PAPER_ROBOT

PARAMS = PAPER_ROBOT
TEAM = tuple(sorted(
    [TeamMember("L", "leader", 0, 0), TeamMember("P", "pusher", 0, 0)]
    + [TeamMember(f"G{i + 1}", "guider", 1, i) for i in range(3)]
    + [TeamMember(f"G{i + 4}", "guider", 2, i) for i in range(3)],
    key=lambda m: m.id,
))
MAP = StaticMap(size=(7.0, 2.0), obstacles=(), goal=(6.3, 1.0), goal_radius=0.4)
BOX = ((2.45, 0.15), (3.45, 0.15), (3.45, 0.8), (2.45, 0.8))


def config(smap: StaticMap = MAP) -> AgentConfig:
    return AgentConfig(run="t", robot_id="L", role="leader", dt=0.05, robot=PARAMS,
                       team=TEAM, object_radii=(0.14, 0.12), static_map=smap)


HEADS = [Neighbour("G1", 0.25, -math.pi / 2), Neighbour("G4", 0.25, math.pi / 2)]
PUSHER = Neighbour("P", 0.75, math.pi)


def packet(tick: int = 0, neighbours=(), ranges=None, inbox=(), x: float = 2.3,
           y: float = 1.0) -> SensePacket:
    n = len(PARAMS.sensor_angles)
    return SensePacket(tick=tick, time=tick * 0.05,
                       ranges=ranges if ranges is not None else (PARAMS.sensing_range,) * n,
                       neighbours=tuple(sorted(neighbours, key=lambda m: m.id)), heading=0.0,
                       v=0.0, omega=0.0, inbox=tuple(inbox), pose=Pose(x, y, 0.0))


def gossip(*entries: tuple[str, int, int, int]) -> Message:
    return Message("G1", {"kind": "gs", "t": [[i, c, r, n, 0] for i, c, r, n in entries]})


def all_stopped() -> Message:
    return gossip(*[(f"G{i}", 0, 1 if i <= 3 else 2, -1) for i in range(1, 7)])


def orders(out) -> list[dict]:
    return [p for p in out if p["kind"] == "order"]


def test_first_tick_plans_a_path_to_beyond_the_goal() -> None:
    c = LeaderController()
    s, _, out = c.step(c.initial_state(config()), packet(neighbours=HEADS), config())
    assert s.path[0] == (2.3, 1.0) and s.path[-1][0] > 6.3
    assert out[0]["kind"] == "leader" and {"gamma", "phi"} <= set(out[0])


def plan_ticks(c: LeaderController, cfg: AgentConfig, x: float, y: float
               ) -> tuple[LeaderState, int]:
    """Step the leader until its path is planned: the state and the ticks it took.
    Until then it stands and sends its beacon."""
    s, ticks = c.initial_state(cfg), 0
    while not s.path:
        s, cmd, out = c.step(s, packet(tick=ticks, neighbours=HEADS, x=x, y=y), cfg)
        ticks += 1
        assert s.path or ((cmd.v, cmd.omega) == (0.0, 0.0) and out[0]["kind"] == "leader")
    return s, ticks


def test_a_goal_that_needs_a_sharp_turn_gets_a_path_that_turns_a_leg_at_a_time() -> None:
    # A 5 x 5 m arena, the formation heading along x, the goal 54 deg off to
    # the left. Turned there at once, the object chain jammed against the
    # right row on the outside of the bend (a 50 deg goal failed too; 34 deg
    # went through): the path turns by at most 25 deg, a chain's length
    # (leader, eps and both objects) at a time, then heads for the goal.
    from robot_agent.controllers import planner
    from robot_agent.params import gains as _gains

    square = StaticMap(size=(5.0, 5.0), obstacles=(), goal=(4.0, 4.0), goal_radius=0.4)
    cfg = config(square)
    g = _gains(cfg)
    c = LeaderController()
    s, ticks = plan_ticks(c, cfg, 1.8, 1.0)
    # one tick for the path without a lead-in, then one planner call a tick,
    # a leg each, the leader standing meanwhile
    assert ticks == 3
    p = s.path
    heads = [math.atan2(b[1] - a[1], b[0] - a[0]) for a, b in zip(p, p[1:], strict=False)]
    turns = [math.degrees(abs(math.remainder(b - a, 2 * math.pi)))
             for a, b in zip([0.0, *heads], heads, strict=False)]
    assert p[0] == (1.8, 1.0) and len(p) == 5
    assert max(turns) <= 25.0 + 1e-6 and math.isclose(turns[0], 25.0)
    chain = 2 * g.r + g.eps + 2 * (0.14 + 0.12)
    for a, b in zip(p[:2], p[1:3], strict=True):
        assert math.isclose(math.hypot(b[0] - a[0], b[1] - a[1]), chain)
    assert math.isclose(s.gamma, math.radians(25.0))
    assert math.hypot(p[-2][0] - 4.0, p[-2][1] - 4.0) < 1e-9
    # a goal straight on, or a turn within 25 deg: the planner's path as it is
    s, _, _ = c.step(c.initial_state(config()), packet(neighbours=HEADS), config())
    big = max(g.r, 0.14)
    assert s.path == planner.plan(MAP, (2.3, 1.0), big + g.plan_clear, g.plan_wall,
                                  big + g.plan_clear, s.path[-1][0] - 6.3,
                                  (g.r + 0.9 * g.s_max, 3 * g.r + g.eps),
                                  2 * (2 * g.r + g.eps), max(g.r + g.eps, big + g.plan_hug))


def _centred_box(cx: float, cy: float, w: float, h: float) -> tuple[tuple[float, float], ...]:
    """A w x h box centred on (cx, cy), counter-clockwise."""
    return ((cx - w / 2, cy - h / 2), (cx + w / 2, cy - h / 2), (cx + w / 2, cy + h / 2),
            (cx - w / 2, cy + h / 2))


def _turns(p: Sequence[Point], h: float = 0.0) -> list[float]:
    """Each leg's turn from the one before (the first's from ``h``), deg."""
    heads = [math.atan2(b[1] - a[1], b[0] - a[0]) for a, b in zip(p, p[1:], strict=False)]
    return [math.degrees(math.remainder(b - a, 2 * math.pi))
            for a, b in zip([h, *heads], heads, strict=False)]


def test_where_a_box_blocks_the_lead_ins_turn_the_path_goes_straight_on_past_it() -> None:
    # random17899-37-bend: the goal up and to the left, a box just ahead in
    # the left row's lane. A lead-in leg turned 25 (or 12.5) deg runs into
    # the box; without one the path turned 77 deg at the start, up the box's
    # near face, and the chain jammed against the row on the outside. Now
    # the legs go straight on under the box and turn past it, and the path
    # turns by at most 25 deg a chain's length at a time to the goal.
    from robot_agent.controllers import planner
    from robot_agent.params import gains as _gains

    box = _centred_box(3.05, 1.57, 0.70, 0.59)
    cfg = config(StaticMap(size=(7.0, 5.0), obstacles=(box,), goal=(5.11, 3.49),
                           goal_radius=0.4))
    g = _gains(cfg)
    s, _ = plan_ticks(LeaderController(), cfg, 2.3, 1.0)
    turns = _turns(s.path)
    assert turns[:2] == [0.0, 0.0] and max(abs(t) for t in turns) <= 25.0 + 1e-6
    assert (5.11, 3.49) in s.path
    clear = max(g.r, 0.14) + g.plan_clear
    assert all(planner.segment_clearance(cfg.static_map, a, b, 0.01) >= clear - 1e-6
               for a, b in zip(s.path, s.path[1:], strict=False))


def test_a_lead_in_that_circles_the_goal_is_planned_again_with_tighter_legs() -> None:
    # random71272-37-bend: past the box, legs turning 25 deg a chain's length
    # at a time circle round the goal (inside their turn) and end in a turn
    # of 153 deg. The lead-in is planned again from the start with legs
    # turning by up to 34 deg: straight on under the box, then round its end
    # to the goal, no turn sharper than 34 deg. (Before, the path was the one
    # planned at the start, turning 57 deg up the box's near face.)
    from robot_agent.controllers.leader import path as lpath

    goal = (4.44, 4.01)
    cfg = config(StaticMap(size=(7.0, 5.0), obstacles=(_centred_box(3.31, 1.48, 0.65, 0.41),),
                           goal=goal, goal_radius=0.4))
    s, _ = plan_ticks(LeaderController(), cfg, 2.3, 1.0)
    turns = _turns(s.path)
    assert turns[0] == 0.0 and max(abs(t) for t in turns) <= 34.0 + 1e-6
    assert 25.0 + 1e-6 < max(abs(t) for t in turns)
    assert goal in s.path
    assert math.degrees(lpath.TURN_TIGHT) == 34.0


def test_a_lead_in_that_circles_the_goal_even_with_tighter_legs_is_given_up() -> None:
    # random17899-29-bend: the goal (3.92, 3.58) lies inside the turn of legs
    # turning 34 deg a chain's length from the box's end (x = 4.0) too. The
    # lead-in gives up: the path is the one planned at the start, before the
    # box cut the first leg short.
    from robot_agent.controllers.leader import path as lpath
    from robot_agent.params import gains as _gains

    cfg = config(StaticMap(size=(7.0, 5.0), obstacles=(_centred_box(3.47, 1.57, 1.07, 0.48),),
                           goal=(3.92, 3.58), goal_radius=0.4))
    s, ticks = plan_ticks(LeaderController(), cfg, 2.3, 1.0)
    plan_from, _, _ = lpath._planner(cfg.static_map, cfg, _gains(cfg))
    assert s.path == plan_from((2.3, 1.0))
    assert abs(_turns(s.path)[0]) > 34.0
    # both tries, a leg a tick: more than the ten legs of one
    assert ticks > 1 + lpath.LEAD_MAX_BLOCKED


def test_a_lead_in_leg_that_leads_into_a_dead_end_is_taken_back() -> None:
    # random84286-37-bend: the goal (3.27, 4.23) above a box ahead on the
    # left. The first leg, turned 25 deg into the box, is cut to 12.5 deg;
    # from its end every leg runs into the box (a dead end), and the path
    # turned 83 deg at the start, up the box's near face. Now that leg is
    # taken back: the first leg goes straight on under the box, and the path
    # turns round its end by at most 34 deg a chain's length at a time.
    from robot_agent.controllers import planner
    from robot_agent.params import gains as _gains

    goal = (3.27, 4.23)
    cfg = config(StaticMap(size=(7.0, 5.0), obstacles=(_centred_box(3.15, 1.79, 1.0, 0.7),),
                           goal=goal, goal_radius=0.4))
    g = _gains(cfg)
    s, _ = plan_ticks(LeaderController(), cfg, 2.3, 1.0)
    turns = _turns(s.path)
    assert turns[0] == 0.0 and max(abs(t) for t in turns) <= 34.0 + 1e-6
    assert goal in s.path
    clear = max(g.r, 0.14) + g.plan_clear
    assert all(planner.segment_clearance(cfg.static_map, a, b, 0.01) >= clear - 1e-6
               for a, b in zip(s.path, s.path[1:], strict=False))


def test_beside_a_box_that_walls_the_corridor_the_path_keeps_the_rows_width() -> None:
    # 0.6 x 0.45 m boxes on alternating sides, each 0.325 m from the axis:
    # the path is bent to run next to each (planner.hug), and the box face
    # stands where the row's inner edge would (r + eps from the path), no
    # more than 2 cm further out. At 4 cm further out (0.5 r) the
    # second object rode the second box's face and jammed on the first guider
    # past it, 0.8 m short of the goal; at 2.5 cm a three-box layout did.
    from robot_agent.controllers import planner
    from robot_agent.params import gains as _gains
    boxes = (_centred_box(3.4, 0.45, 0.6, 0.45), _centred_box(5.1, 1.55, 0.6, 0.45))
    smap = StaticMap(size=(7.0, 2.0), obstacles=boxes, goal=(6.3, 1.0), goal_radius=0.4)
    g = _gains(config(smap))
    c = LeaderController()
    s, _, _ = c.step(c.initial_state(config(smap)), packet(neighbours=HEADS), config(smap))
    edge = g.r + g.eps
    length = sum(math.dist(a, b) for a, b in zip(s.path, s.path[1:], strict=False))
    for box in boxes:
        near = min(planner.point_poly_distance(*planner.point_at(s.path, 0.005 * k)[:2], box)
                   for k in range(int(length / 0.005) + 1))
        assert edge <= near <= edge + 0.02, (box, near)  # 2 cm, not 4
        assert near >= 0.14 + 1e-3  # the larger object passes it


def _planned(smap: StaticMap, radii: tuple[float, ...]) -> tuple[tuple[float, float], ...]:
    """The path a leader pushing objects of these radii plans on ``smap``."""
    cfg = replace(config(smap), object_radii=radii)
    c = LeaderController()
    s, _, _ = c.step(c.initial_state(cfg), packet(neighbours=HEADS), cfg)
    return s.path


def test_past_a_box_it_ran_next_to_a_three_object_chain_ramps_back_over_its_length() -> None:
    # As in three-objects-hug (random8-19-three), a box on the left whose face
    # is 0.275 m off the axis: with a 0.5 m ramp back the 0.92 m chain bent
    # across the box's end and the rear object rode out into the pocket
    # beyond it. Two objects keep the 0.5 m ramp.
    from robot_agent.params import gains as _gains
    box = _centred_box(3.5, 1.525, 0.8, 0.5)
    smap = StaticMap(size=(7.0, 2.0), obstacles=(box,), goal=(6.3, 1.0), goal_radius=0.4)
    ends = {}
    for radii in ((0.14, 0.12), (0.14, 0.12, 0.10)):
        path = _planned(smap, radii)
        bent = [p for p in path if p[1] > 1.0 + 1e-6]
        assert bent and all(3.1 - 1e-6 <= p[0] <= 3.9 + 1e-6 for p in bent), path
        back = [p for p in path if p[0] > 3.9 + 1e-6]
        assert math.isclose(back[0][1], 1.0)
        ends[len(radii)] = back[0][0] - 3.9
    assert math.isclose(ends[2], 0.5)
    assert math.isclose(ends[3], _gains(replace(config(smap), object_radii=(0.14, 0.12, 0.10))
                                        ).chain)


def test_a_three_object_chain_runs_next_to_a_box_only_if_it_takes_half_a_slot() -> None:
    # As in random9-14-three: a box in the right row's lane beginning 1.1 m
    # ahead, its face 0.32 m off the axis (the slot's guider would overlap it
    # by 3 cm). Two objects run next to it; a chain of three goes straight
    # (bent 0.16 m towards it, its rear object slid onto the face and was
    # left behind past the box's end). With the face 0.28 m off (7 cm of
    # overlap, more than r/2) both run next to it.
    for face, three_bends in ((0.68, False), (0.72, True)):
        box = _centred_box(3.72, face - 0.265, 0.63, 0.53)
        smap = StaticMap(size=(7.0, 2.0), obstacles=(box,), goal=(6.3, 1.0), goal_radius=0.4)
        bent = {len(radii): any(p[1] < 0.9 for p in _planned(smap, radii))
                for radii in ((0.14, 0.12), (0.14, 0.12, 0.10))}
        assert bent == {2: True, 3: three_bends}, (face, bent)


def test_E1L_both_sides_guarded_and_pusher_near_moves() -> None:
    c = LeaderController()
    s, cmd, _ = c.step(c.initial_state(config()), packet(neighbours=[*HEADS, PUSHER]), config())
    assert s.mode == MOVE and cmd.v > 0


def test_no_E1L_while_the_pusher_lags() -> None:
    c = LeaderController()
    s, cmd, _ = c.step(c.initial_state(config()), packet(neighbours=HEADS), config())
    assert s.mode == STOP_S and cmd.v == 0.0


def test_E2L_a_free_side_stops_and_alg4_orders_that_rows_tail() -> None:
    c = LeaderController()
    cfg = config()
    s, _, _ = c.step(c.initial_state(cfg), packet(neighbours=[*HEADS, PUSHER]), cfg)
    assert s.mode == MOVE
    # the left head has fallen behind its slot: E2L, then Alg. 4 orders row 2's tail
    behind = Neighbour("G4", math.hypot(0.3, 0.25), math.pi - math.atan2(0.25, 0.3))
    s, cmd, out = c.step(s, packet(1, neighbours=[HEADS[0], behind, PUSHER],
                                   inbox=[all_stopped()]), cfg)
    assert s.mode == STOP_S and cmd.v == 0.0
    o = orders(out)
    assert len(o) == 1 and o[0]["to"] == "G6" and o[0]["cmd"] == "fic"
    assert o[0]["row"] == 2 and o[0]["style"] == -1


def test_no_orders_unless_all_guiders_stop() -> None:
    c = LeaderController()
    cfg = config()
    s0 = c.initial_state(cfg)
    busy = gossip(("G2", radio.CODES["following-in-contact"], 1, 0))
    s, _, out = c.step(s0, packet(neighbours=[HEADS[0]], inbox=[busy]), cfg)
    assert s.mode == STOP_S and not orders(out)


def test_obstacle_on_a_side_guards_it_like_a_row() -> None:
    # Nothing beside the leader on its right but a box seen at -60 deg (s_{-pi/3}).
    c = LeaderController()
    cfg = config(replace(MAP, obstacles=(BOX,)))
    ranges = tuple(0.1 if round(math.degrees(a)) in (-60, -75, -90) else PARAMS.sensing_range
                   for a in PARAMS.sensor_angles)
    s, cmd, out = c.step(c.initial_state(cfg),
                         packet(neighbours=[HEADS[1], PUSHER], ranges=ranges,
                                inbox=[all_stopped()]), cfg)
    assert s.mode == MOVE and not orders(out)


def test_E2G_lining_up_is_ordered_near_the_reference_point() -> None:
    c = LeaderController()
    cfg = config()
    s0 = c.initial_state(cfg)
    s0, _, _ = c.step(s0, packet(neighbours=[HEADS[0]]), cfg)  # plan
    trav = Traveller("G6", 2, -1, "fic", 5, 0.0, 0)
    s0 = replace(s0, travellers=(trav,), next_n=6)
    # G6 passes outside row 2, 0.2 m behind and 0.27 m outside p2
    near = Neighbour("G6", math.hypot(0.2, 0.52), math.atan2(0.52, -0.2))
    ack = gossip(("G6", radio.CODES["following-in-contact"], 2, 5))
    s, _, out = c.step(s0, packet(1, neighbours=[HEADS[0], near], inbox=[ack]), cfg)
    o = orders(out)
    assert len(o) == 1 and o[0]["to"] == "G6" and o[0]["cmd"] == "line"
    # arriving from outside the row, towards the leader: phi = gamma - pi/2 for row 2
    assert math.isclose(o[0]["phi"], -math.pi / 2)


def test_a_guider_ahead_of_its_slot_comes_straight_in_when_only_its_own_way_is_clear() -> None:
    # slanted-tip: a polygon's corner 0.12 m above row 2's slot. The approach
    # lanes from outside the row and from ahead (0.35 m long) pass too near
    # it, the one from behind is clear; the guider, come round the leader's
    # front, stands 0.33 m ahead of the slot. The field from behind would
    # loop it round (it went 1.4 m ahead and was lost); the segment from
    # where it stands is clear, so it comes in from ahead.
    tip = ((3.39, 1.52), (3.75, 1.37), (3.95, 1.93), (3.19, 1.83))
    smap = replace(MAP, obstacles=(tip,))
    c = LeaderController()
    cfg = config(smap)
    s0, _, _ = c.step(c.initial_state(cfg), packet(neighbours=[HEADS[0]], x=3.65), cfg)
    trav = Traveller("G6", 2, 1, "fic", 5, 0.0, 0)
    s0 = replace(s0, travellers=(trav,), next_n=6)
    # G6 at (3.98, 1.19); the leader at (3.65, 1.0), p2 at (3.65, 1.25)
    near = Neighbour("G6", math.hypot(0.33, 0.19), math.atan2(0.19, 0.33))
    ack = gossip(("G6", radio.CODES["following-in-contact"], 2, 5))
    s, _, out = c.step(s0, packet(1, neighbours=[HEADS[0], near], inbox=[ack], x=3.65), cfg)
    o = orders(out)
    assert len(o) == 1 and o[0]["to"] == "G6" and o[0]["cmd"] == "line"
    assert math.isclose(abs(o[0]["phi"]), math.pi)
    # from behind the slot, the same guider keeps the field from behind
    behind = Neighbour("G6", math.hypot(0.3, 0.17), math.atan2(0.17, -0.3))
    s, _, out = c.step(s0, packet(1, neighbours=[HEADS[0], behind], inbox=[ack], x=3.65), cfg)
    o = orders(out)
    assert len(o) == 1 and math.isclose(o[0]["phi"], 0.0, abs_tol=1e-9)


def test_lined_up_traveller_becomes_the_head() -> None:
    c = LeaderController()
    cfg = config()
    s0, _, _ = c.step(c.initial_state(cfg), packet(neighbours=[HEADS[0]]), cfg)
    s0 = replace(s0, travellers=(Traveller("G6", 2, -1, "line", 7, 0.0, 0),), next_n=8)
    done = gossip(("G6", radio.CODES["stop"], 2, 7))
    at_p2 = Neighbour("G6", 0.25, math.pi / 2)
    s, _, _ = c.step(s0, packet(1, neighbours=[HEADS[0], at_p2], inbox=[done]), cfg)
    assert s.rows[1][0] == "G6" and not s.travellers


def test_dead_guider_is_excluded_and_the_next_tail_ordered() -> None:
    c = LeaderController()
    cfg = config()
    s = c.initial_state(cfg)
    alive = [(f"G{i}", 0, 1 if i <= 3 else 2, -1) for i in range(1, 6)]  # G6 silent
    out: Sequence[Any] = []
    k = 0
    s, _, out = c.step(s, packet(k, neighbours=[HEADS[0]], inbox=[gossip(*alive)]), cfg)
    # G6, row 2's tail, is ordered to the free left slot first: a traveller,
    # which may be out of everyone's reach round the back of the formation,
    # is taken for dead only after dead_after_moving (7.5 s), not dead_after
    assert [t.id for t in s.travellers] == ["G6"]
    for k in range(1, 60):
        s, _, out = c.step(s, packet(k, neighbours=[HEADS[0]], inbox=[gossip(*alive)]), cfg)
    assert "G6" not in s.dead
    for k in range(60, 170):
        s, _, out = c.step(s, packet(k, neighbours=[HEADS[0]], inbox=[gossip(*alive)]), cfg)
    assert "G6" in s.dead and "G6" not in s.rows[1]
    o = orders(out)
    assert o and o[0]["to"] == "G5"


def test_stranded_row_joins_the_other_rows_cycle() -> None:
    # The box of paper-one-obstacle blocks row 1's outside lane: while the box
    # guards the right side, the left slot is filled by row 1's tail, round row 2.
    c = LeaderController()
    cfg = config(replace(MAP, obstacles=(BOX,)))
    ranges = tuple(0.1 if round(math.degrees(a)) in (-60, -75, -90) else PARAMS.sensing_range
                   for a in PARAMS.sensor_angles)
    s, _, out = c.step(c.initial_state(cfg),
                       packet(neighbours=[HEADS[0]], ranges=ranges, inbox=[all_stopped()],
                              x=2.56), cfg)
    o = orders(out)
    assert len(o) == 1 and o[0]["to"] == "G3" and o[0]["row"] == 2 and o[0]["style"] == -1


def test_step_is_deterministic() -> None:
    c = LeaderController()
    cfg = config()
    pk = packet(neighbours=[*HEADS, PUSHER])
    assert c.step(c.initial_state(cfg), pk, cfg) == c.step(c.initial_state(cfg), pk, cfg)


def test_lane_of_own_row_runs_outside_it_and_ends_beside_the_slot() -> None:
    from robot_agent.params import gains as _gains

    g = _gains(_cfg_for_lane())
    rows = (("G1", "G2"), ("G3", "G4"))
    est = {"G1": (0.0, -0.25), "G2": (-0.25, -0.25), "G3": (0.0, 0.25), "G4": (-0.25, 0.25)}
    lane = route_lane(rows, est, "G2", +1, 1, 0.25, 0.0, 0.0, None, g)
    pts = [(est["G2"][0] + a, est["G2"][1] + b) for a, b in lane]
    assert all(py < -0.25 - 0.2 for _, py in pts)  # outside row 1 (its right)
    assert math.isclose(pts[-1][0], 0.25) and pts[-1][0] > pts[0][0]


def _cfg_for_lane():
    import math as _m

    from robot_agent.interfaces import AgentConfig, TeamMember

    p = RobotParams(radius=0.1, max_speed=0.25, max_turn_rate=2.5, max_accel=0.5,
                    max_turn_accel=5.0, sensing_range=0.15,
                    sensor_angles=tuple(_m.radians(a) for a in range(-165, 181, 15)),
                    neighbour_range=1.0, comm_range=0.6, margin=0.05)
    return AgentConfig(run="t", robot_id="L", role="leader", dt=0.05, robot=p,
                       team=(TeamMember("L", "leader", 0, 0),), object_radii=(0.14,))


def test_a_tail_bound_for_its_own_slot_may_chase_a_front_crosser_in_its_lane() -> None:
    # Re-symmetrising: row 2's tail G6 crosses the leader's front to row 1's slot
    # along lane -1; row 2's next tail G5 follows it in that lane to row 2's slot
    # in the same cycle (chase), instead of waiting for the next cycle.
    from robot_agent.params import gains as _gains

    g = _gains(config())
    rows = (("G1",), ("G3", "G4", "G5", "G6"))
    est = {"G1": (2.55, 0.75), "G3": (2.55, 1.25), "G4": (2.3, 1.25), "G5": (2.05, 1.25),
           "G6": (1.8, 1.25)}
    first = pick_slot(rows, est, 1, 2.3, 1.0, 0.0, None, g, set())
    assert first is not None and first[0] == "G6" and first[1] == -1
    busy, lanes = {"G6"}, {-1, 0}
    assert pick_slot(rows, est, 2, 2.3, 1.0, 0.0, None, g, busy, lanes) is None
    second = pick_slot(rows, est, 2, 2.3, 1.0, 0.0, None, g, busy, lanes, None, {-1})
    assert second is not None and second[0] == "G5" and second[1] == -1


#: The pusher's gossip: it stands, its right side flanked, its left free.
LEFT_FREE = Message("G2", {"kind": "gs", "t": [["P", radio.CODES["stop"], radio.FLANK_RIGHT,
                                                0, 0]]})


def _left_row_short(c: LeaderController, cfg: AgentConfig, pusher: Neighbour) -> Any:
    """The leader in stop with rows of 4 and 1 (row 1's tail G5 three slots back)."""
    s = replace(c.initial_state(cfg), rows=(("G1", "G2", "G3", "G5"), ("G4",)))
    s, _, _ = c.step(s, packet(neighbours=[*HEADS, pusher]), cfg)
    est = dict((i, (px, py)) for i, px, py in s.est)
    est["G5"] = (2.3 - 3 * 0.25, 0.75)
    return replace(s, mode=STOP_S, est=tuple(sorted((i, p[0], p[1]) for i, p in est.items())))


def test_pusher_gossip_of_a_free_side_brings_a_rear_fill() -> None:
    # Rows 1 and 2 hold 4 and 1 guiders (after an obstacle replaced row 2):
    # the pusher, 1.3 m back and out of the leader's range-and-bearing reach
    # (and of G5's radio: G5 is no radio bridge for it),
    # gossips that its left (row 2's) side is free. Waiting for it would wait
    # for ever; the leader sends row 1's tail round the back to stand beside
    # it, lining up on the pusher's reading (ref P) by itself at the lane's end.
    c = LeaderController()
    cfg = config()
    s = _left_row_short(c, cfg, Neighbour("P", 0.95, math.pi))
    s = replace(s, push_last=(2.3 - 1.3, 1.0))
    est = dict((i, (px, py)) for i, px, py in s.est)
    s, cmd, out = c.step(s, packet(1, neighbours=HEADS, inbox=[all_stopped(), LEFT_FREE]), cfg)
    assert s.mode == STOP_S and cmd.v == 0.0
    o = orders(out)
    assert len(o) == 1 and o[0]["to"] == "G5" and o[0]["row"] == 2
    assert o[0]["ref"] == "P" and o[0]["auto"] is True
    # the lane ends behind the point beside the pusher, on row 2's (left) side
    ex, ey = o[0]["lane"][-1]
    end = (est["G5"][0] + ex, est["G5"][1] + ey)
    assert end[0] < 2.3 - 1.3 and abs(end[1] - (1.0 + 0.25)) < 1e-6
    # once it stands there the rows gain a tail on the left
    t = s.travellers[0]
    assert t.rear and t.target == (2.3 - 1.3, 1.25)
    done = gossip(("G5", radio.CODES["stop"], 2, t.n))
    s, _, _ = c.step(s, packet(2, neighbours=HEADS, inbox=[done]), cfg)
    assert s.rows == (("G1", "G2", "G3"), ("G4", "G5")) and not s.travellers


def test_never_runs_away_from_the_pusher() -> None:
    c = LeaderController()
    cfg = config()
    s, _, _ = c.step(c.initial_state(cfg), packet(neighbours=[*HEADS, PUSHER]), cfg)
    assert s.mode == MOVE
    # the pusher was last seen farther back than the chain plus a whole row
    s = replace(s, push_last=(2.3 - 3.0, 1.0))
    s, cmd, _ = c.step(s, packet(1, neighbours=HEADS, inbox=[all_stopped()]), cfg)
    assert s.mode == STOP_S and cmd.v == 0.0


def test_a_guider_taken_for_dead_and_heard_again_is_readopted() -> None:
    # Alone behind the formation, out of everyone's radio reach for longer
    # than dead_after, then back in reach: the leader puts it back as a tail.
    c = LeaderController()
    cfg = config()
    s = c.initial_state(cfg)
    alive = [(f"G{i}", 0, 1 if i <= 3 else 2, -1) for i in range(1, 6)]  # G6 silent
    for k in range(60):
        s, _, _ = c.step(s, packet(k, neighbours=HEADS, inbox=[gossip(*alive)]), cfg)
    assert "G6" in s.dead and "G6" not in s.rows[1]
    back = gossip(*alive, ("G6", radio.CODES["stop"], 2, -1))
    s, _, _ = c.step(s, packet(60, neighbours=HEADS, inbox=[back]), cfg)
    assert "G6" not in s.dead and s.rows[1][-1] == "G6"
    # still travelling when heard again: a traveller bound for the row it names
    s2 = replace(s, dead=("G6",), rows=(s.rows[0], s.rows[1][:-1]))
    moving = gossip(*alive, ("G6", radio.CODES["following-in-contact"], 1, 4))
    s2, _, _ = c.step(s2, packet(61, neighbours=HEADS, inbox=[moving]), cfg)
    assert [(t.id, t.row, t.n) for t in s2.travellers] == [("G6", 1, 4)]


def test_an_arrival_the_leader_sees_short_of_its_slot_is_modelled_where_it_stands() -> None:
    # A head that lined up but stopped short of its slot (a box's corner in
    # its way, random9670-06-gap): a lane later planned from the slot ran
    # through the corner and the guider stood in it for good. Seen more than
    # half a radius from the slot, it is modelled where the leader sees it;
    # seen within that, at the slot (the model keeps its own numbers).
    from robot_agent.controllers.formation import slot_map
    from robot_agent.controllers.leader.health import Health, arrivals
    from robot_agent.params import gains

    cfg = config()
    g = gains(cfg)
    x, y = 5.28, 1.0
    slot = slot_map(x, y, 0.0, 2, 2 * g.r + g.eps)
    table = (radio.Entry("G6", radio.CODES["stop"], 2, 7, 0),)
    for seen_at, want in (((slot[0] - 0.3, slot[1]), (slot[0] - 0.3, slot[1])),
                          ((slot[0] - 0.3 * g.r, slot[1]), slot)):
        h = Health((), set(), (("G1", "G2", "G3"), ("G4", "G5")), {},
                   [Traveller("G6", 2, -1, "line", 7, 0.0, 0)])
        d = math.hypot(seen_at[0] - x, seen_at[1] - y)
        b = math.atan2(seen_at[1] - y, seen_at[0] - x)
        arrivals(h, table, x, y, 0.0, g, (0.0, [Neighbour("G6", d, b)]))
        assert h.rows[1][0] == "G6" and not h.travellers
        assert math.hypot(h.est["G6"][0] - want[0], h.est["G6"][1] - want[1]) < 1e-9


def test_a_leader_cut_off_from_its_rows_takes_nobody_for_dead() -> None:
    # Heard once, then silence from everybody (the leader ran out of its rows'
    # radio reach): their entries age together. That is no death: before,
    # all six were taken for dead within a tick or two, the farther first.
    c = LeaderController()
    cfg = config()
    s = c.initial_state(cfg)
    alive = [(f"G{i}", 0, 1 if i <= 3 else 2, -1) for i in range(1, 7)]
    s, _, _ = c.step(s, packet(0, neighbours=HEADS, inbox=[gossip(*alive)]), cfg)
    for k in range(1, 80):
        s, _, out = c.step(s, packet(k, neighbours=HEADS), cfg)
        # nor is anyone unheard sent an order it cannot get
        assert not orders(out)
    assert s.dead == () and len(s.rows[0]) == len(s.rows[1]) == 3
    # the left side falls free: nobody unheard is ordered to it, and once the
    # rows are heard again their tail is
    s, _, out = c.step(s, packet(80, neighbours=[HEADS[0]]), cfg)
    assert s.mode == STOP_S and not orders(out)
    s, _, out = c.step(s, packet(81, neighbours=[HEADS[0]], inbox=[gossip(*alive)]), cfg)
    assert [o["to"] for o in orders(out)] == ["G6"]
    s = replace(s, travellers=())
    # one silent among guiders heard around it is dead, as before
    for k in range(82, 140):
        s, _, _ = c.step(s, packet(k, neighbours=HEADS, inbox=[gossip(*alive[:5])]), cfg)
    assert s.dead == ("G6",)


def test_a_traveller_holding_short_of_the_reach_gets_e2g_after_dead_after() -> None:
    # The leader moved on after the E1G order, so the lane ends 0.5 m from
    # the new p2, beyond lineup_order (0.35 m): once the leader has seen it
    # stand there for dead_after it orders lining-up anyway.
    c = LeaderController()
    cfg = config()
    s, _, _ = c.step(c.initial_state(cfg), packet(neighbours=[HEADS[0]]), cfg)
    s = replace(s, travellers=(Traveller("G6", 2, -1, "fic", 5, 0.0, 0),), next_n=6)
    held = Neighbour("G6", math.hypot(0.4, 0.55), math.atan2(0.55, -0.4))
    ack = gossip(("G6", radio.CODES["following-in-contact"], 2, 5))
    cmds = []
    for k in range(1, 45):
        s, _, out = c.step(s, packet(k, neighbours=[HEADS[0], held], inbox=[ack]), cfg)
        cmds.append([o["cmd"] for o in orders(out) if o["to"] == "G6"])
    assert all("line" not in c for c in cmds[:40])
    assert any("line" in c for c in cmds[40:])


def test_no_e1l_away_from_a_near_pusher_a_rear_fill_can_flank() -> None:
    # The pusher is within lead_wait (E1L's pusher guard holds) but stands,
    # its left free, and row 1 can spare a guider: moving on would leave it
    # further behind, so the leader stays and orders the rear fill first.
    c = LeaderController()
    cfg = config()
    s = _left_row_short(c, cfg, PUSHER)
    s, cmd, out = c.step(s, packet(1, neighbours=[*HEADS, PUSHER],
                                   inbox=[all_stopped(), LEFT_FREE]), cfg)
    assert s.mode == STOP_S and cmd.v == 0.0
    o = orders(out)
    assert len(o) == 1 and o[0]["to"] == "G5" and o[0].get("ref") == "P"


def _corridor_layout() -> tuple[StaticMap, Any, Rows, dict[str, Point], Point]:
    """Boxes on alternating sides: row 2 (left) ends at a box ahead of it, and
    a first box behind, on row 1's side, closes the way round the back."""
    from robot_agent.params import gains as _gains

    back_box = ((2.6, 0.15), (3.4, 0.15), (3.4, 0.75), (2.6, 0.75))
    front_box = ((4.9, 1.25), (5.7, 1.25), (5.7, 1.85), (4.9, 1.85))
    smap = StaticMap(size=(7.0, 2.0), obstacles=(back_box, front_box), goal=(6.3, 1.0),
                     goal_radius=0.4)
    rows = (("G1", "G2"), ("G4", "G5", "G6"))
    est = {"G1": (5.6, 0.75), "G2": (5.35, 0.75),
           "G4": (4.75, 1.25), "G5": (4.5, 1.25), "G6": (2.3, 1.25)}
    push = (5.1, 1.0)
    return smap, _gains(config(smap)), rows, est, push


def test_stranded_guider_runs_up_the_corridor_behind_the_pusher_when_a_box_closes_the_back(
) -> None:
    # Boxes on alternating sides: row 2 (left) ends at a box ahead of it, and a
    # first box behind, on row 1's side, closes the way round the back of the
    # formation. Row 2's tail steps into the empty corridor behind the pusher,
    # runs up it and crosses behind the pusher and row 1's tail to row 1's
    # outside; every leg keeps clear of both boxes.

    smap, g, rows, est, push = _corridor_layout()
    # the way round the back (crossing behind G6, through the first box) is closed
    back = route_lane(rows, est, "G6", +1, 1, 5.9, 1.0, 0.0, push, g)
    p0 = est["G6"]
    assert not lane_clear(smap, [p0, *((p0[0] + a, p0[1] + b) for a, b in back)], g.r, 0.05)
    pick = pick_slot(rows, est, 1, 5.9, 1.0, 0.0, smap, g, set(), None, push)
    assert pick is not None and pick[0] == "G6" and pick[1] == +1
    pts = [(p0[0] + a, p0[1] + b) for a, b in pick[2]]
    entry, cross, out = pts[0], pts[1], pts[2]
    assert abs(entry[1] - 1.0) < 0.05 and abs(entry[0] - p0[0]) < 0.05  # into the corridor
    assert push[0] - cross[0] > 0.2 and est["G2"][0] - cross[0] > 0.2  # behind both
    assert abs(cross[1] - 1.0) < 0.05 and out[1] < 0.75 - 0.2  # then to row 1's outside
    assert lane_clear(smap, [p0, *pts], g.r + g.lane_clear, 0.05)
    # without the pusher's position there is no corridor to run up
    assert route_lane(rows, est, "G6", +1, 1, 5.9, 1.0, 0.0, None, g, True) == ()


def test_a_slot_s_search_spreads_over_ticks_within_the_budget_and_picks_as_in_one(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # The corridor layout above: the pick comes after the way round the back
    # failed. With a budget of a few lanes a tick, the search goes on next
    # tick where it stopped, never checks more lanes in a tick than the
    # budget allows, and ends with the pick one unlimited search makes.
    from robot_agent.controllers.leader.tactics import shift

    smap, g, rows, est, push = _corridor_layout()
    args: tuple[Any, ...] = (rows, est, 1, 5.9, 1.0, 0.0, smap, g, set(), None, push, None,
                             frozenset())
    whole = shift.pick_slot(*args)
    assert whole is not None
    checked: list[int] = []
    real = shift.route_lane

    def counted(*a: Any) -> Any:
        checked.append(1)
        return real(*a)

    monkeypatch.setattr(shift, "route_lane", counted)
    ticks, pick = 0, None
    start: int | None = 0
    per_tick = shift.CANDIDATES_COST + 1
    while pick is None and start is not None:
        checked.clear()
        assert start is not None
        pick, resume = shift.scan_slot(*args, shift.Budget(per_tick), start)
        assert len(checked) <= per_tick - shift.CANDIDATES_COST
        ticks += 1
        if pick is None:
            assert resume is not None and resume > start or ticks == 1 and resume == 0
            start = resume
    assert pick == whole
    assert ticks > 1  # it did not fit one tick
    # out of budget before the candidates: nothing checked, the same option next tick
    checked.clear()
    assert shift.scan_slot(*args, shift.Budget(1), 3) == (None, 3) and not checked


def _close_boxes() -> StaticMap:
    """Boxes on alternating sides, close together: the first just behind the
    pusher on the right, the second ahead on the left, 0.3 m from the walls."""
    first = ((2.95, 0.3), (3.45, 0.3), (3.45, 0.7), (2.95, 0.7))
    second = ((4.55, 1.3), (5.05, 1.3), (5.05, 1.7), (4.55, 1.7))
    return StaticMap(size=(7.0, 2.0), obstacles=(first, second), goal=(6.3, 1.0),
                     goal_radius=0.4)


#: Between two close boxes on alternating sides (``_close_boxes``), near 180 s
#: of a run: the left row stretched back past the first box, head first.
LEFT_ROW = ("G2", "G3", "G4", "G5", "G6", "G13", "G14", "G8", "G9", "G10")
LEFT_STANDS = {"G2": (4.35, 1.35), "G3": (4.08, 1.3), "G4": (3.79, 1.24), "G5": (3.46, 1.19),
               "G6": (3.2, 1.17), "G13": (2.93, 1.18), "G14": (2.67, 1.23), "G8": (2.3, 1.25),
               "G9": (2.05, 1.25), "G10": (1.8, 1.25)}


def test_a_row_s_rearmost_guider_falls_back_beside_the_pusher_when_no_way_reaches_it() -> None:
    # The pusher has just passed the first box and its right side is free; the
    # right row's guiders stand ahead of it. From behind, the box closes every
    # way to that side; round the leader's front, the second box does. The
    # right row's rearmost guider ahead of the pusher (not its head) walks
    # back along the row to a map-clear point beside the pusher, coming in
    # from ahead.
    from robot_agent.params import gains as _gains

    smap = _close_boxes()
    g = _gains(config(smap))
    rows = (("G11", "G12", "G7", "G1"), LEFT_ROW)
    est = {"G11": (4.45, 0.8), "G12": (4.2, 0.75), "G7": (2.56, 0.69), "G1": (2.3, 0.75),
           **LEFT_STANDS}
    push = (3.43, 0.95)
    pick = pick_rear(rows, est, Side.RIGHT, push, 4.4, 1.08, 0.0, smap, g)
    assert pick is not None
    gid, style, lane, tgt = pick[:4]
    assert gid == "G12" and style == -1  # comes in from ahead
    assert math.hypot(tgt[0] - push[0], tgt[1] - push[1]) < g.push_flank
    assert tgt[1] < push[1] and tgt[0] >= push[0]  # on the right, not behind the box
    p0 = est["G12"]
    pts = [p0, *((p0[0] + a, p0[1] + b) for a, b in lane), tgt]
    assert all(pts[i + 1][0] <= pts[i][0] + 1e-9 for i in range(len(pts) - 1))  # straight back
    assert lane_clear(smap, pts, g.r + g.lane_clear, 0.05)


def test_a_lane_keeps_clear_of_guiders_the_model_has_standing() -> None:

    est = {"G1": (1.0, 0.0), "G2": (2.0, 0.5)}
    assert not robots_clear(est, "G9", [(0.0, 0.05), (2.0, 0.05)], 0.2)
    assert robots_clear(est, "G1", [(0.0, 0.05), (2.0, 0.05)], 0.2)  # itself
    assert robots_clear(est, "G9", [(0.0, -0.25), (2.0, -0.25)], 0.2)


def test_outside_lane_runs_rear_to_front_by_where_guiders_stand() -> None:
    # A rear fill joins its row as the list's tail but stands ahead of two
    # guiders stranded behind a box: its lane along the row's outside starts
    # at it and goes forward only, never back to them.

    rows = (("G11", "G7", "G1", "G12"), ())
    est = {"G11": (4.45, 0.8), "G7": (2.56, 0.69), "G1": (2.3, 0.75), "G12": (3.65, 0.72)}
    pts = outside_lane(rows, est, 1, 0.27, "G12", 0.0)
    assert len(pts) == 2 and abs(pts[0][0] - 3.65) < 0.05 and abs(pts[1][0] - 4.45) < 0.05
    assert pts[0][1] < 0.72 - 0.2 and pts[1][1] < 0.8 - 0.2  # outside (right of) row 1
    whole = outside_lane(rows, est, 1, 0.27, None, 0.0)
    assert [round(p[0], 1) for p in whole] == [2.2, 2.6, 3.7, 4.5]


def test_a_guider_that_alone_relays_for_others_is_a_radio_bridge() -> None:
    # A row stretched back behind the pusher: G3 alone links G4 and G5 to the
    # pusher and the front, and G4 alone links G5. Ordering either away would
    # leave those behind it unheard; the row's tail (G5), and G2, whose
    # neighbours hear each other without it, may go.

    rows = (("G1",), ("G2", "G3", "G4", "G5"))
    est = {"G1": (4.7, 0.75), "G2": (4.45, 1.25), "G3": (4.2, 1.25), "G4": (3.75, 1.25),
           "G5": (3.5, 1.25)}
    radio = RadioGraph.build(rows, est, (4.75, 1.0), (4.3, 1.0), 0.51)
    assert radio.bridges() == frozenset({"G3", "G4"})
    # G4 close enough to the pusher to be heard without G3: only G4 relays
    est["G4"] = (3.95, 1.25)
    assert RadioGraph.build(rows, est, (4.75, 1.0), (4.3, 1.0), 0.51).bridges() == frozenset({"G4"})


def test_a_rear_fill_search_spread_over_ticks_finds_the_one_go_pick() -> None:
    # The fall-back layout above: the rear fill's search tries every lane
    # before the row's own guider falls back (31 lanes against the map here).
    # Within a budget of two lanes a tick it goes on where it stopped and ends
    # with the same pick; with no budget left it still checks one lane a tick.
    from robot_agent.params import gains as _gains

    smap = _close_boxes()
    g = _gains(config(smap))
    rows = (("G11", "G12", "G7", "G1"), LEFT_ROW)
    est = {"G11": (4.45, 0.8), "G12": (4.2, 0.75), "G7": (2.56, 0.69), "G1": (2.3, 0.75),
           **LEFT_STANDS}
    args = (rows, est, Side.RIGHT, (3.43, 0.95), 4.4, 1.08, 0.0, smap, g, frozenset())
    whole = pick_rear(*args)
    assert whole is not None
    start: int | None = 0
    ticks = 0
    found = None
    while start is not None and found is None:
        budget = Budget(2)
        found, start = scan_rear(*args, budget, start)
        assert budget.left >= 0
        ticks += 1
    assert found == whole and ticks == 16
    progress = scan_rear(*args, Budget(0), 5)
    assert progress == (None, 6)


def test_a_fill_ahead_search_spread_over_ticks_finds_the_one_go_pick() -> None:
    # The fill-ahead layout below: whether anybody has a lane to the next
    # stop's slot is a whole slot search (the right side's: 20 options,
    # none clear). Within a budget of three (a candidate list and one lane) a
    # tick it goes on from the side and the option where it stopped, one
    # lane a tick, and ends with the same pick; a cut search says where it
    # goes on.
    from robot_agent.params import gains as _gains

    smap = _alternating()
    g = _gains(config(smap))
    path = ((2.3, 1.0), (6.3, 1.0), (6.7, 1.0))
    args = (AHEAD_ROWS, dict(AHEAD_STANDS), path, 0, 3.62, 1.0, 0.0, (2.9, 1.0), smap, g,
            frozenset)
    whole = pick_ahead(*args)
    assert whole is not None
    start: tuple[int, int] | None = None
    ticks = 0
    found = None
    while found is None:
        budget = Budget(3)
        found, start = scan_ahead(*args, budget, start)
        assert budget.left >= 0
        ticks += 1
        if start is None:
            break
    assert found == whole and ticks == 20
    cut = scan_ahead(*args, Budget(3), None)
    assert cut == (None, (int(Side.RIGHT), 1))


def test_a_rear_fill_never_takes_the_guider_that_relays_for_the_row_behind_it() -> None:
    # Two close boxes on alternating sides (a user's layout, near 180 s): the
    # pusher's right side is free and the nearest left-row guider behind the
    # pusher (G4) would cross to it, but G4 alone links the guiders behind it
    # to the rest. Another guider goes, one that is not a bridge.
    from robot_agent.params import gains as _gains

    smap = _close_boxes()
    g = _gains(config(smap))
    rows = (("G12", "G7", "G1", "G11"), LEFT_ROW)
    est = {"G12": (4.72, 0.85), "G7": (2.57, 0.71), "G1": (2.3, 0.75), "G11": (4.47, 0.8),
           **LEFT_STANDS}
    push, lx, ly = (4.23, 1.08), 4.99, 1.1
    keep = RadioGraph.build(rows, est, (lx, ly), push, PARAMS.comm_range).bridges()
    assert "G4" in keep and "G10" not in keep and "G2" not in keep
    free = pick_rear(rows, est, Side.RIGHT, push, lx, ly, 0.0, smap, g)
    assert free is not None and free[0] == "G4"
    kept = pick_rear(rows, est, Side.RIGHT, push, lx, ly, 0.0, smap, g, keep)
    assert kept is not None and kept[0] not in keep


def test_a_guider_stranded_behind_the_first_box_runs_up_the_corridor_to_its_own_row() -> None:
    # Boxes on alternating sides, close: row 1's last two guiders (G7, G1)
    # stand behind the first box, which closes their row's outside; the second
    # box ahead, on the left, closes every way round the leader's left. The
    # rearmost (G1) steps into the corridor, runs up it and steps out behind
    # the pusher and behind the part of row 1 that stands by it (G11, G12),
    # not behind G7, then runs along that part's outside to the slot: only
    # forward after the corridor's entry.
    from robot_agent.params import gains as _gains

    smap = _close_boxes()
    g = _gains(config(smap))
    rows = (("G12", "G11", "G7", "G1"), ("G2", "G3", "G4"))
    est = {"G12": (4.72, 0.85), "G11": (3.92, 0.78), "G7": (2.57, 0.71), "G1": (2.3, 0.75),
           "G2": (4.35, 1.32), "G3": (4.09, 1.27), "G4": (3.8, 1.22)}
    push = (4.08, 1.06)
    pick = pick_slot(rows, est, 1, 4.99, 1.1, 0.0, smap, g, set(), None, push)
    assert pick is not None and pick[0] == "G1" and pick[1] == +1
    p0 = est["G1"]
    pts = [p0, *((p0[0] + a, p0[1] + b) for a, b in pick[2])]
    entry, cross, out = pts[1], pts[2], pts[3]
    assert abs(entry[1] - 1.0) < 0.05  # into the corridor
    assert cross[0] < est["G11"][0] - 0.2 and cross[0] < push[0] - 0.2  # behind both
    assert cross[0] > 3.45 + g.r  # past the first box
    assert out[1] < est["G11"][1] - 0.2  # to row 1's outside
    assert all(pts[i + 1][0] >= pts[i][0] - 1e-9 for i in range(1, len(pts) - 1))
    assert lane_clear(smap, pts, g.r + g.lane_clear, 0.05)
    # its usual lane, along its own row's outside, runs into the first box
    lane_back = route_lane(rows, est, "G1", +1, 1, 4.99, 1.1, 0.0, push, g)
    back = [p0, *((p0[0] + a, p0[1] + b) for a, b in lane_back)]
    assert not lane_clear(smap, back, g.r + g.lane_clear, 0.05)


def test_no_E1L_once_the_pusher_s_gossip_no_longer_reaches_the_leader() -> None:
    # Both sides guarded and the pusher within reach of its range-and-bearing
    # sensor, but its gossip has not come through the rows for 1.5 s: no chain
    # of radio links joins them, and going on would leave the team unheard.
    c = LeaderController()
    cfg = config()

    def pusher_said(age: int) -> Message:
        return Message("G1", {"kind": "gs", "t": [["P", radio.CODES["pushing"], 3, 0, age]]})

    s, cmd, _ = c.step(c.initial_state(cfg),
                       packet(neighbours=[*HEADS, PUSHER], inbox=[pusher_said(30)]), cfg)
    assert s.mode == STOP_S and cmd.v == 0.0
    s, cmd, _ = c.step(c.initial_state(cfg),
                       packet(neighbours=[*HEADS, PUSHER], inbox=[pusher_said(2)]), cfg)
    assert s.mode == MOVE and cmd.v > 0


def _alternating() -> StaticMap:
    """tests/scenarios/layouts/alternating.toml: a box on the right, then
    0.9 m further on one on the left, each 0.15 m from its wall."""
    first = ((2.6, 0.15), (3.4, 0.15), (3.4, 0.75), (2.6, 0.75))
    second = ((4.3, 1.25), (5.1, 1.25), (5.1, 1.85), (4.3, 1.85))
    return StaticMap(size=(7.0, 2.0), obstacles=(first, second), goal=(6.3, 1.0),
                     goal_radius=0.4)


#: ``alternating`` at 112 s: the leader just past the first box; the right
#: row's head came round the front, the rest of it stands behind the box.
AHEAD_ROWS = (("G14", "G1", "G2"),
              ("G3", "G4", "G5", "G6", "G7", "G8", "G9", "G10", "G11", "G12", "G13"))
AHEAD_STANDS = {"G14": (3.62, 0.75), "G1": (2.3, 0.75), "G2": (2.05, 0.75),
                **{f"G{i}": (3.62 - 0.265 * (i - 3), 1.25) for i in range(3, 14)}}


def test_the_leader_fills_ahead_before_the_second_box_closes_the_way_round_its_front() -> None:
    # From here a guider of the left row can still run round the leader's
    # front to the right side; one advance on, the second box closes that way,
    # the right row's own guiders stand behind the first box, and the pusher
    # is not yet far enough past it for them to come up the corridor. The
    # left row's tail goes now, round the front and along the right side's
    # outside, to the next right slot on the path (nearest first), and lines
    # up there by itself.
    from robot_agent.params import gains as _gains

    smap = _alternating()
    g = _gains(config(smap))
    path = ((2.3, 1.0), (6.3, 1.0), (6.7, 1.0))
    push = (2.9, 1.0)
    est = dict(AHEAD_STANDS)
    pick = pick_ahead(AHEAD_ROWS, est, path, 0, 3.62, 1.0, 0.0, push, smap, g, frozenset)
    assert pick is not None
    gid, k, style, lane, tgt, phi = pick
    # the left tail, to row 1, along row 2's outside
    assert (gid, k, style) == ("G13", Side.RIGHT, -1)
    assert math.hypot(tgt[0] - (3.62 + g.advance), tgt[1] - 0.75) < 1e-9
    assert abs(phi - math.pi / 2) < 1e-9  # lines up from outside the row
    p0 = est[gid]
    pts = [p0, *((p0[0] + a, p0[1] + b) for a, b in lane)]
    assert max(p[1] for p in pts) > 1.45 and pts[-1][1] < 0.55  # left outside, then right
    assert lane_clear(smap, [*pts, tgt], g.r + g.lane_clear, 0.05)
    # once it stands there, the next slot is filled, by the next tail
    rows = (("G13", *AHEAD_ROWS[0]), AHEAD_ROWS[1][:-1])
    est["G13"] = tgt
    nxt = pick_ahead(rows, est, path, 0, 3.62, 1.0, 0.0, push, smap, g, frozenset)
    assert nxt is not None and nxt[0] == "G12"
    assert math.hypot(nxt[4][0] - (3.62 + 2 * g.advance), nxt[4][1] - 0.75) < 1e-9
    # without the second box the way round the front stays open: no fill ahead
    first_only = replace(smap, obstacles=smap.obstacles[:1])
    assert pick_ahead(AHEAD_ROWS, dict(AHEAD_STANDS), path, 0, 3.62, 1.0, 0.0, push,
                         first_only, g, frozenset) is None


def test_a_corridor_lane_needs_room_for_a_follower_between_a_box_corner_and_a_guider() -> None:
    # Stepping out of the corridor at x = 3.54, 0.14 m past the first box's
    # corner and 0.27 m behind a guider standing at (3.81, 0.72): the map
    # (0.125 m) and the guider (0.2125 m) each let it pass, but a follower
    # between them keeps s_desired from one and turns away from the other: it
    # waited there for ever. 0.2 m further on there is room.
    from robot_agent.params import gains as _gains

    smap = _alternating()
    g = _gains(config(smap))
    rows = (("G11", "G12"), ("G2",))
    est = {"G11": (4.7, 0.75), "G12": (3.81, 0.72), "G2": (3.92, 1.25)}
    assert not gap_clear(smap, est, rows, +1, (3.54, 0.98), (3.54, 0.47), g)
    # (the follower's own place in the model is no guider in its way)
    assert gap_clear(smap, est, rows, +1, (3.54, 0.98), (3.54, 0.47), g,
                                       "G12")
    est["G12"] = (4.01, 0.72)
    assert gap_clear(smap, est, rows, +1, (3.74, 0.98), (3.74, 0.47), g)


def test_a_wall_order_tells_the_pusher_of_a_box_just_beyond_its_rays() -> None:
    # The pusher stands beside the second box, 0.16 m from it (its rays reach
    # 0.15 m), its right flanked: it says its left is free. No guider fits
    # there; the map walls it. The leader orders the pusher (hop by hop) to
    # count its left as flanked for the rest of the box, and stops repeating
    # the order once the pusher's gossip acknowledges it.
    smap = _alternating()
    cfg = config(smap)
    c = LeaderController()
    said = Message("G1", {"kind": "gs", "t": [["P", radio.CODES["stop"], radio.FLANK_RIGHT,
                                                -1, 2]]})
    pusher = Neighbour("P", 0.85, math.pi)
    s, _, out = c.step(c.initial_state(cfg), packet(neighbours=[*HEADS, pusher], inbox=[said],
                                                    x=5.29, y=0.99), cfg)
    walls = [o for o in orders(out) if o["cmd"] == "wall"]
    assert len(walls) == 1 and walls[0]["to"] == "P" and walls[0]["sides"] == radio.FLANK_LEFT
    # from the pusher (4.44) to just past the box's end (5.1)
    assert 0.65 < walls[0]["run"] < 0.85
    n = walls[0]["n"]
    ack = Message("G1", {"kind": "gs", "t": [["P", radio.CODES["pushing"], 3, n, 2]]})
    s, _, out = c.step(s, packet(1, neighbours=[*HEADS, pusher], inbox=[ack], x=5.29, y=0.99),
                       cfg)
    assert not [o for o in orders(out) if o["cmd"] == "wall"]
    # with no box there the pusher's free side stays free
    s, _, out = c.step(c.initial_state(config()),
                       packet(neighbours=[*HEADS, pusher], inbox=[said], x=5.29, y=0.99),
                       config())
    assert not [o for o in orders(out) if o["cmd"] == "wall"]


def test_a_slope_whose_apex_comes_just_ahead_walls_the_pusher_too() -> None:
    # A triangle in the right row's lane, apex (3.5, 0.75). The pusher stands
    # at (3.25, 0.955), before the apex, its right free by its rays (the slope
    # 0.22 m off their 0.15 m): no rear fill's lane fits between (it needs
    # r + lane_clear each side), and the wall starts 0.1 m on. Waiting for a
    # flank waited for ever (the whole team stopped at 140 s). The wall runs
    # from the pusher until the far slope falls away again.
    tri = StaticMap(size=(7.0, 2.0), obstacles=(((3.0, 0.2), (4.0, 0.2), (3.5, 0.75)),),
                    goal=(6.3, 1.0), goal_radius=0.4)
    cfg = config(tri)
    from robot_agent.params import gains as _gains

    g = _gains(cfg)
    gamma = 0.119
    run = walled_run(tri, (3.249, 0.955), gamma, Side.RIGHT, cfg, g)
    assert 0.3 < run < 0.5
    # a pusher that stands further back, the apex more than a slot ahead:
    # not walled yet (a rear fill has room there)
    assert walled_run(tri, (2.9, 0.955), gamma, Side.RIGHT, cfg, g) == 0.0
    # the left side has nothing near
    assert walled_run(tri, (3.249, 0.955), gamma, Side.LEFT, cfg, g) == 0.0


def test_a_box_where_no_guider_fits_beside_the_pusher_walls_it() -> None:
    # 0.5 x 0.5 m boxes, the second one's face 0.35 m off the path (y 1.35).
    # The pusher stands at (4.9, 1.04) with its left free: 0.21 m between
    # its side and the box (more than 2r), beyond its rays; no guider fits a slot
    # out (0.06 m to the box, under r + lane_clear), so nobody was sent and
    # it waited there for ever. The box walls that side.
    from robot_agent.params import gains as _gains
    boxes = (_centred_box(3.5, 0.4, 0.5, 0.5), _centred_box(5.2, 1.6, 0.5, 0.5))
    smap = StaticMap(size=(7.0, 2.0), obstacles=boxes, goal=(6.3, 1.0), goal_radius=0.4)
    cfg = config(smap)
    g = _gains(cfg)
    run = walled_run(smap, (4.9, 1.04), 0.0, Side.LEFT, cfg, g)
    assert 0.55 < run < 0.75  # to the box's end (x 5.45) and a little beyond
    # the same box 0.15 m further out leaves a slot with room: not walled
    far = StaticMap(size=(7.0, 2.0), obstacles=(boxes[0], _centred_box(5.2, 1.75, 0.5, 0.5)),
                    goal=(6.3, 1.0), goal_radius=0.4)
    assert walled_run(far, (4.9, 1.04), 0.0, Side.LEFT, config(far), g) == 0.0


#: ``alternating`` at 222 s: the pusher beside the second box's start, the left
#: row stranded behind it and the right row ahead, the first box far behind.
GATHER_ROWS = (("G11", "G12", "G13", "G14", "G1"),
               ("G2", "G3", "G4", "G5", "G6", "G7", "G8", "G9", "G10"))
GATHER_STANDS = {"G1": (2.3, 0.75), "G11": (4.97, 0.75), "G12": (4.71, 0.75),
                 "G13": (4.44, 0.75), "G14": (4.18, 0.75),
                 **{f"G{i}": (3.92 - 0.265 * (i - 2), 1.25) for i in range(2, 11)}}


def test_guiders_that_hang_on_the_pusher_alone_are_gathered_before_it_moves_on() -> None:
    # The left row's head (G2) is the nearest of its row to the rest: 0.59 m
    # from the pusher, 0.56 m from G14, at the edge of the radio's 0.6 m. The
    # pusher moving on would leave the row unheard, taken for dead. The row's
    # furthest guider (G10) runs up the corridor and stands across from G2, in
    # the right row's line, 0.5 m from G2 and 0.26 m from G14: once it stands
    # there, the row hangs on it, and it is kept.
    from robot_agent.params import gains as _gains

    smap = _alternating()
    cfg = config(smap)
    g = _gains(cfg)
    est = dict(GATHER_STANDS)
    leader, push = (5.18, 1.0), (4.29, 0.99)
    hang = hanging(GATHER_ROWS, est, leader, push, cfg)
    assert hang == frozenset(GATHER_ROWS[1]) | {"G1"}
    pick = pick_gather(GATHER_ROWS, est, hang, push, *leader, 0.0, smap, g,
                          PARAMS.comm_range)
    assert pick is not None
    gid, k, style, lane, tgt = pick
    assert (gid, k, style) == ("G10", Side.RIGHT, +1)
    assert abs(tgt[0] - 3.92) < 0.01 and abs(tgt[1] - 0.74) < 0.01
    p0 = est[gid]
    pts = [p0, *((p0[0] + a, p0[1] + b) for a, b in lane)]
    assert abs(pts[1][1] - 1.0) < 0.05 and pts[2][0] < push[0] - 0.5  # up the corridor
    assert lane_clear(smap, [*pts, tgt], g.r + g.lane_clear, 0.05)
    rows = ((*GATHER_ROWS[0], "G10"), GATHER_ROWS[1][:-1])
    est["G10"] = tgt
    assert not hanging(rows, est, leader, push, cfg)
    assert {"G2", "G3"} <= hanging(rows, est, leader, push, cfg, without="G10")


def test_the_leader_s_own_links_count_at_the_radio_s_full_reach() -> None:
    # Just after an advance the new head slots are empty and the right row's
    # head stands 0.57 m from the leader: within the radio's 0.6 m, beyond
    # the 0.54 m the model counts on between two guiders it only estimates.
    # The leader knows where it stands; nobody hangs for that link.

    cfg = config(_alternating())
    rows = (("G11", "G12"), ("G2", "G3"))
    est = {"G11": (5.0, 0.8), "G12": (4.75, 0.8), "G2": (4.75, 1.25), "G3": (4.5, 1.25)}
    assert math.hypot(5.55 - 5.0, 0.95 - 0.8) > 0.54
    assert not hanging(rows, est, (5.55, 0.95), None, cfg)
    # a row joined by one 0.57 m link between two guiders does hang
    est["G2"], est["G3"] = (4.75, 1.37), (4.5, 1.37)
    assert hanging(rows, est, (5.55, 0.95), None, cfg) == frozenset({"G2", "G3"})


def test_radio_bridges_are_the_guiders_whose_leaving_splits_the_graph() -> None:
    # bridges() finds articulation points by one search; by definition they
    # are the nodes whose removal leaves more pieces (random graphs)
    import random

    rng = random.Random(7)
    for _ in range(400):
        n = rng.randint(1, 18)
        p = rng.random() * 0.5
        edges = {(a, b) for a in range(n) for b in range(a + 1, n) if rng.random() < p}
        adj = tuple(tuple(sorted({b for e in edges if a in e for b in e if b != a}))
                    for a in range(n))
        ids = tuple(["L", "P", *(f"G{i}" for i in range(n))][:n])
        graph = RadioGraph(ids, adj)
        whole = graph.pieces()
        assert graph.bridges() == frozenset(
            ids[a] for a in range(n)
            if ids[a] not in ("L", "P") and adj[a] and graph.pieces(a) > whole)


def test_a_lane_is_routed_round_the_guiders_when_no_fixed_route_reaches_the_slot() -> None:
    # Small boxes on alternating sides (``_close_boxes``), 200 s into a run:
    # the pusher stands by the second box, the leader past it, both slots
    # free. The left row is stranded behind that box with no room over it;
    # the right row's stragglers (G7, G1) stand behind the first; every fixed
    # route (a row's outside, round the back, straight up the corridor) runs
    # into a box or a guider, and the team waited here for good. A lane routed
    # on the model goes between the guiders and the boxes, down the middle of
    # the passages, to the slot's outside.
    from robot_agent.controllers import planner
    from robot_agent.params import gains as _gains

    smap = _close_boxes()
    g = _gains(config(smap))
    rows = (("G11", "G12", "G7", "G1", "G6"),
            ("G2", "G3", "G4", "G5", "G13", "G14", "G8", "G9", "G10"))
    est = {"G1": (2.3, 0.75), "G10": (1.8, 1.25), "G11": (4.99, 0.85), "G12": (4.72, 0.85),
           "G13": (2.93, 1.16), "G14": (2.67, 1.2), "G2": (4.35, 1.32), "G3": (4.09, 1.27),
           "G4": (3.8, 1.22), "G5": (3.46, 1.16), "G6": (4.23, 0.83), "G7": (2.57, 0.71),
           "G8": (2.3, 1.25), "G9": (2.05, 1.25)}
    push, x, y, gamma = (4.77, 1.16), 5.51, 1.02, -0.217
    keep = frozenset({"G3", "G4", "G5", "G6", "G8", "G11", "G12", "G13", "G14"})  # its links
    assert pick_slot(rows, est, 1, x, y, gamma, smap, g, set(), None, push, None, keep) is None

    def pick_in_ticks(work: float) -> tuple[SlotPick, int]:
        """The loop of the leader's ticks: the pick, and the ticks a search went on."""
        lanes._ENDED.clear()  # no route remembered from before
        pick, index, pending, waits = None, 0, None, 0
        while pick is None:
            assert index is not None  # one candidate a tick
            pick, index, pending = grid_pick(rows, est, 1, x, y, gamma, smap, g, push, keep,
                                             index, pending, work)
            waits += pending is not None
        return pick, waits

    pick, waits = pick_in_ticks(ROUTE_WORK)
    assert waits >= 2  # the search went on over ticks, a tick's work each
    assert pick_in_ticks(math.inf) == (pick, 0)  # the same lane as in one go
    gid, style, lane = pick
    assert gid not in keep and style == +1
    p0 = est[gid]
    pts = [p0, *((p0[0] + a, p0[1] + b) for a, b in lane)]
    slot = (x + 0.25 * math.sin(gamma), y - 0.25 * math.cos(gamma))
    assert math.hypot(pts[-1][0] - slot[0], pts[-1][1] - slot[1]) < 0.3  # beside it
    # the route's room holds at its grid cells' centres: to within half a
    # cell's diagonal along the legs
    tol = g.plan_grid * math.sqrt(0.5) + 1e-6
    body = 2 * g.r + 0.25 * g.eps
    for i in range(len(pts) - 1):
        (ax, ay), (bx, by) = pts[i], pts[i + 1]
        for k in range(41):
            qx, qy = ax + (bx - ax) * k / 40, ay + (by - ay) * k / 40
            if math.hypot(qx - p0[0], qy - p0[1]) > 0.15:  # out of its own start
                assert planner.clearance(smap, qx, qy) >= g.r + 2 * g.lane_clear - tol
                for j, (ex, ey) in est.items():
                    assert j == gid or math.hypot(qx - ex, qy - ey) >= body - tol, j
                assert math.hypot(qx - x, qy - y) >= body - tol


def _three_boxes() -> StaticMap:
    """Three 0.8 x 0.6 m boxes on alternating sides, 1.8 m apart, 0.15 m from
    the walls of a 9 x 2 m arena: right, left, right."""
    boxes = tuple(_centred_box(cx, cy, 0.8, 0.6) for cx, cy in ((3.0, 0.45), (4.8, 1.55),
                                                               (6.6, 0.45)))
    return StaticMap(size=(9.0, 2.0), obstacles=boxes, goal=(8.3, 1.0), goal_radius=0.4)


def test_the_pusher_s_only_flank_is_no_stand_in_for_a_stranded_tail() -> None:
    # Three boxes (``_three_boxes``), 327 s into a run: the pusher is coming
    # past the second box; the left row is stranded behind it but for its head
    # G6 and G9, which stands by the pusher. Without G9 the pusher finds its
    # left free from about 5.34 m on (the box's corner beyond its reach, G6
    # further than push_flank) on its way to the objects packed at the
    # leader: it stood there for good when G9 was sent to the head, with G6
    # 0.504 m off.
    from robot_agent.params import gains as _gains

    smap = _three_boxes()
    cfg = config(smap)
    g = _gains(cfg)
    rows = (("G7", "G8", "G10", "G11", "G12", "G13", "G14"),
            ("G6", "G9", "G1", "G2", "G3", "G4", "G5"))
    est = {"G1": (4.21, 1.25), "G10": (5.27, 0.75), "G11": (5.0, 0.75), "G12": (4.74, 0.75),
           "G13": (4.48, 0.75), "G14": (4.21, 0.75), "G2": (3.92, 1.25), "G3": (3.62, 1.25),
           "G4": (3.36, 1.25), "G5": (3.1, 1.25), "G6": (5.8, 1.25), "G7": (5.8, 0.75),
           "G8": (5.53, 0.75), "G9": (5.39, 1.25)}
    push, x, y = (5.2, 1.0), 6.09, 1.0
    assert math.isclose(g.chain, 2 * g.r + 2 * (0.14 + 0.12))
    assert sole_flank(rows[1], est, push, x, y, 0.0, 2, smap, g) == "G9"
    cands = [i for i, _ in candidates(rows, est, 2, x, y, 0.0, smap, g, set(), push)]
    assert "G9" not in cands
    assert "G9" in [i for i, _ in candidates(rows, est, 2, x, y, 0.0, smap, g, set())]
    # the stranded guiders have no lane: nobody is sent
    assert pick_slot(rows, est, 2, x, y, 0.0, smap, g, set(), None, push, None,
                     frozenset({"G6"})) is None
    index: int | None = 0
    pending = None
    while index is not None:
        pick, index, pending = grid_pick(rows, est, 2, x, y, 0.0, smap, g, push,
                                         frozenset({"G6"}), index, pending)
        assert pick is None
    # with another guider of the row by the pusher, G9 is not alone there
    est2 = {**est, "G6": (5.62, 1.25)}
    assert sole_flank(rows[1], est2, push, x, y, 0.0, 2, smap, g) is None
    # nor before the second box, which walls the pusher's left all the way
    assert sole_flank(rows[1], est, (4.6, 1.0), 5.3, 1.0, 0.0, 2, smap, g) is None


def test_a_stranded_row_s_guider_beside_the_objects_is_not_sent_to_the_head() -> None:
    # Three objects (r 0.14, 0.12, 0.10), 0.8 x 0.6 m boxes at x 3.0 right
    # and x 5.0 left, 275 s into the run: the left row (row 2) is stranded
    # behind the second box but for its head G1 and G3, which stands past the
    # box's end, 0.7 m ahead of the pusher, beside the objects. G3 was the
    # rearmost of the row with a lane and was sent to the head; the left wall
    # then opened for 0.45 m between the box's end and G1, the middle object
    # squeezed out into it and the team stood for good, 0.31 / 0.46 / 0.60 m
    # short.
    from robot_agent.params import gains as _gains

    boxes = (_centred_box(3.0, 0.45, 0.8, 0.6), _centred_box(5.0, 1.55, 0.8, 0.6))
    smap = StaticMap(size=(7.0, 2.0), obstacles=boxes, goal=(6.2, 1.0), goal_radius=0.45)
    cfg = replace(config(smap), object_radii=(0.14, 0.12, 0.10))
    g = _gains(cfg)
    rows = (("G2", "G8", "G11", "G9", "G13"),
            ("G1", "G3", "G10", "G4", "G12", "G5", "G6", "G7", "G14"))
    est = {"G1": (5.91, 1.26), "G10": (4.19, 1.27), "G11": (5.27, 0.84), "G12": (3.62, 1.21),
           "G13": (4.27, 0.78), "G14": (2.56, 1.2), "G2": (5.82, 0.77), "G3": (5.62, 1.3),
           "G4": (3.92, 1.24), "G5": (3.36, 1.17), "G6": (3.09, 1.16), "G7": (2.83, 1.17),
           "G8": (5.53, 0.81), "G9": (4.74, 0.83)}
    push, x, y = (4.92, 1.04), 6.21, 1.0
    cands = [i for i, _ in candidates(rows, est, 2, x, y, 0.0, smap, g, set(), push)]
    assert "G3" not in cands
    pick = pick_slot(rows, est, 2, x, y, 0.0, smap, g, set(), None, push, None, frozenset())
    assert pick is None or pick[0] != "G3"
    # with the pusher beside it (past the box), G3 is the row's tail as in the paper
    cands = [i for i, _ in candidates(rows, est, 2, x, y, 0.0, smap, g, set(), (5.5, 1.04))]
    assert "G3" in cands


def test_a_crossing_round_the_back_keeps_clear_of_the_other_row_s_tail_where_the_path_bends(
) -> None:
    # 0.6 x 0.45 m boxes on alternating sides (right at x 3.4, left at 5.1),
    # 122 s into a run: the path runs 15 deg up towards the gap by the second
    # box, and the rows stand 2.4 m back along the axis. The right row's tail
    # G3 would cross behind the formation to the left row's outside in the
    # leader's frame: askew to the rows, through the spot of the left row's
    # tail G10 (sent on to the right slot in the same cycle). It strayed into
    # the corridor and the team stood for good. The left row's next tail, G9,
    # follows G10 along its own row's outside instead.
    from robot_agent.params import gains as _gains

    smap = StaticMap(size=(7.0, 2.0), obstacles=(_centred_box(3.4, 0.45, 0.6, 0.45),
                                                 _centred_box(5.1, 1.55, 0.6, 0.45)),
                     goal=(6.3, 1.0), goal_radius=0.4)
    g = _gains(config(smap))
    rows = (("G11", "G7", "G1", "G2", "G3"),
            ("G4", "G5", "G6", "G12", "G13", "G14", "G8", "G9", "G10"))
    est = {"G1": (2.3, 0.75), "G10": (1.8, 1.25), "G11": (3.91, 0.67), "G12": (3.08, 1.14),
           "G13": (2.82, 1.19), "G14": (2.57, 1.23), "G2": (2.05, 0.75), "G3": (1.8, 0.75),
           "G4": (3.88, 1.18), "G5": (3.62, 1.13), "G6": (3.35, 1.12), "G7": (2.57, 0.73),
           "G8": (2.3, 1.25), "G9": (2.05, 1.25)}
    x, y, gamma, push = 4.2, 0.99, 0.264, (3.33, 0.88)
    body = 2 * g.r + 0.25 * g.eps
    lane = route_lane(rows, est, "G3", -1, 2, x, y, gamma, push, g)
    p0 = est["G3"]
    back = [p0, *((p0[0] + a, p0[1] + b) for a, b in lane)]
    assert not robots_clear(est, "G3", back[:4], body)  # through G10's spot
    # G10 already bound round the front for the right slot (the chase rule
    # lets a second guider follow it in that lane)
    pick = pick_slot(rows, est, 2, x, y, gamma, smap, g, {"G10"}, {-1, 0}, push, {-1})
    assert pick is not None and pick[0] == "G9" and pick[1] == -1


def _creep_world(boxes: tuple[tuple[Point, ...], ...]) -> tuple[StaticMap, Any, float]:
    """The map with ``boxes``, the leader's gains on it and its radio keep."""
    from robot_agent.params import gains as _gains

    smap = replace(MAP, obstacles=boxes)
    cfg = config(smap)
    g = _gains(cfg)
    return smap, g, g.radio_keep * cfg.robot.comm_range


#: random7-06-alt (``swarm layouts --seed 7``) at 153 s: the leader stands just
#: above the second box, row 2 (left) is stranded behind the first box, whose
#: row's head G10 stands 0.46 m behind the slot, out of the leader's radio keep.
CREEP_ROWS = (("G3", "G11", "G12", "G6", "G7", "G1", "G2"),
              ("G10", "G4", "G5", "G13", "G14", "G8", "G9"))
CREEP_STANDS = {"G10": (3.84, 1.2), "G4": (3.45, 1.25), "G5": (3.15, 1.25),
                "G13": (2.87, 1.25), "G14": (2.57, 1.27), "G8": (2.3, 1.25),
                "G9": (2.05, 1.25),
                **{gid: (3.68 - 0.27 * i, 0.72) for i, gid in enumerate(CREEP_ROWS[0])}}


def test_a_row_no_lane_reaches_creeps_up_a_step_at_a_time_within_radio_reach() -> None:
    boxes = (_centred_box(3.21, 1.63, 0.65, 0.45), _centred_box(4.52, 0.41, 0.68, 0.55))
    smap, g, reach = _creep_world(boxes)
    off = 2 * g.r + g.eps
    x, y, push = 4.3, 0.86, (3.57, 0.98)
    est = dict(CREEP_STANDS)

    def pick() -> Any:
        return pick_creep(CREEP_ROWS, est, Side.LEFT, x, y, 0.0, push, smap, g, set(), reach)

    # the head first, but no further than the radio keep from the one behind
    gid, k, style, lane, tgt, phi = pick()
    assert (gid, k, style, phi) == ("G10", Side.LEFT, -1, 0.0)
    assert math.isclose(tgt[0], est["G4"][0] + reach) and math.isclose(tgt[1], 1.2)
    assert lane == ((tgt[0] - 3.84, 0.0),)  # along its own line, clear of the objects
    row = CREEP_ROWS[1]
    order = []
    for _ in range(30):
        p = pick()
        if p is None:
            break
        gid, tgt = p[0], p[4]
        i = row.index(gid)
        assert tgt[0] > est[gid][0]  # only ever forward
        if i + 1 < len(row):  # within radio keep of the one behind
            assert tgt[0] - est[row[i + 1]][0] <= reach + 1e-9
        if i > 0:  # a slot behind the one ahead
            assert est[row[i - 1]][0] - tgt[0] >= off - 1e-9
        est[gid] = tgt
        order.append(gid)
    assert pick() is None and order[0] == "G10" and len(order) < 30
    # the head in the slot (turned into its line there), the guiders beside
    # the objects as far as the pusher closed up a slot apart
    assert math.isclose(est["G10"][0], x) and math.isclose(est["G10"][1], y + off)
    beside = [gid for gid in row if est[gid][0] >= push[0] - off]
    assert beside[:4] == ["G10", "G4", "G5", "G13"]
    for a, b in zip(beside, beside[1:], strict=False):
        assert est[a][0] - est[b][0] < off + 0.5 * g.r
    assert est["G9"] == CREEP_STANDS["G9"]  # the tail, far behind, never moved
    # no creep through an obstacle, nor for a guider the leader does not hear
    est = dict(CREEP_STANDS)
    wall = replace(smap, obstacles=(*boxes, _centred_box(3.9, 1.2, 0.06, 0.2)))
    assert pick_creep(CREEP_ROWS, est, Side.LEFT, x, y, 0.0, push, wall, g, set(), reach) is None
    assert pick_creep(CREEP_ROWS, est, Side.LEFT, x, y, 0.0, push, smap, g, {"G10"}, reach) is None


#: random97509-06-gap (``swarm layouts --seed 97509``) at 600 s: the left row
#: went into a 0.6 m gap between two boxes, one row wide, its head G13 in the
#: gap 0.48 m behind the slot; G14, 2 cm outside the slots' line, stands at
#: the gap's mouth; the right row is stranded behind the lower box.
GAP_ROWS = (("G6", "G7", "G1", "G2", "G3", "G4", "G5"),
            ("G13", "G14", "G8", "G9", "G10", "G11", "G12"))
GAP_STANDS = {"G13": (3.58, 1.27), "G14": (3.07, 1.29), "G8": (2.82, 1.27), "G9": (2.57, 1.27),
              "G10": (2.32, 1.27), "G11": (1.81, 1.27), "G12": (1.3, 1.25),
              **{gid: (2.84 - 0.26 * i, 0.75) for i, gid in enumerate(GAP_ROWS[0])}}


def test_a_row_creeps_into_a_gap_one_row_fits_stepping_onto_the_slots_line_first() -> None:
    boxes = (_centred_box(3.68, 0.62, 0.99, 0.39), _centred_box(3.68, 1.64, 0.99, 0.46))
    smap, g, reach = _creep_world(boxes)
    need = g.r + g.lane_clear
    x, y, push = 4.06, 1.02, (3.3, 1.0)
    est = dict(GAP_STANDS)

    def pick() -> Any:
        return pick_creep(GAP_ROWS, est, Side.LEFT, x, y, 0.0, push, smap, g, set(), reach)

    # G13 may go no further (the radio keep from G14): G14 goes. Along its own
    # line it would pass the upper box's corner 0.12 m off; it steps in
    # onto the slots' line first, and goes along that.
    gid, k, style, lane, tgt, phi = pick()
    assert (gid, k, style, phi) == ("G14", Side.LEFT, -1, 0.0)
    p0 = GAP_STANDS["G14"]
    assert math.isclose(tgt[0], est["G13"][0] - (2 * g.r + g.eps))
    assert math.isclose(tgt[1], y + 2 * g.r + g.eps)
    assert not lane_clear(smap, [p0, (tgt[0], p0[1])], need, 0.5 * g.r)
    assert lane[0][0] == 0.0 and math.isclose(p0[1] + lane[0][1], tgt[1])
    assert math.isclose(p0[0] + lane[1][0], tgt[0]) and math.isclose(p0[1] + lane[1][1], tgt[1])
    # step by step the row goes up through the gap; the head ends in its slot
    for _ in range(40):
        p = pick()
        if p is None:
            break
        est[p[0]] = p[4]
    assert pick() is None
    assert math.isclose(est["G13"][0], x) and math.isclose(est["G13"][1], y + 2 * g.r + g.eps)
    assert all(math.isclose(est[i][1], y + 2 * g.r + g.eps) for i in GAP_ROWS[1][:5])


def test_a_leader_held_with_no_lane_to_a_side_orders_that_row_to_creep_up() -> None:
    # The same moment as a whole step: side 1 walled by the second box (its
    # rays see it 7.5 cm off), side 2 free, no guider has a lane to its slot,
    # nobody within the radio keep. Before the row creep the leader stood
    # there for good (the run ended 2.3 m short); now it orders row 2's head
    # to step up, and no E1L until the row is closed up.
    team = tuple(sorted(
        [TeamMember("L", "leader", 0, 0), TeamMember("P", "pusher", 0, 0)]
        + [TeamMember(gid, "guider", k + 1, i) for k in (0, 1)
           for i, gid in enumerate(CREEP_ROWS[k])], key=lambda m: m.id))
    boxes = (_centred_box(3.21, 1.63, 0.65, 0.45), _centred_box(4.52, 0.41, 0.68, 0.55))
    cfg = replace(config(replace(MAP, obstacles=boxes)), team=team)
    c = LeaderController()
    x, y = 4.3, 0.86
    s0, _, _ = c.step(c.initial_state(cfg), packet(x=x, y=y), cfg)
    s0 = replace(s0, mode=STOP_S, gamma=0.0, rows=CREEP_ROWS,
                 est=tuple(sorted((i, px, py) for i, (px, py) in CREEP_STANDS.items())),
                 push_last=(3.57, 0.98), pusher_heard=True, next_n=20)
    angles = PARAMS.sensor_angles
    ranges = tuple(0.08 if -130 <= math.degrees(a) <= -30 else PARAMS.sensing_range
                   for a in angles)
    pusher = Neighbour("P", math.hypot(0.73, 0.12), math.atan2(0.12, -0.73))

    def heard(pusher_mode: str) -> Message:
        return Message("G3", {"kind": "gs", "t": [
            *([gid, 0, k + 1, 19, 1] for k in (0, 1) for gid in CREEP_ROWS[k]),
            ["P", radio.CODES[pusher_mode], radio.FLANK_RIGHT | radio.FLANK_LEFT, -1, 1]]})

    # the pusher holds, flanked both sides, the objects packed against the leader;
    # the side's search for a lane runs over a few ticks (the firmware budget)
    # and meanwhile the leader stands and orders nothing
    scans = s0.scans
    for k in range(1, 40):
        s, cmd, out = c.step(replace(s0, scans=scans), packet(
            k, neighbours=[pusher], ranges=ranges, inbox=[heard("stop")], x=x, y=y), cfg)
        if s.creep:
            break
        assert s.mode == STOP_S and cmd.v == 0.0 and not orders(out)
        scans = s.scans
    assert 1 < k < 40
    o = orders(out)
    assert s.mode == STOP_S and cmd.v == 0.0
    assert s.creep == 2
    assert len(o) == 1 and o[0]["to"] == "G10" and o[0]["cmd"] == "fic"
    assert o[0].get("auto") and o[0].get("ref", "L") == "L"
    # a pusher still pushing comes up into the radio keep by itself: no creep
    s, cmd, out = c.step(replace(s0, scans=scans), packet(
        k, neighbours=[pusher], ranges=ranges, inbox=[heard("pushing")], x=x, y=y), cfg)
    assert s.creep == 0 and not orders(out) and s.mode == STOP_S


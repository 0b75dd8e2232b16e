"""A rear fill for a pusher past a gap whose row is stranded behind the gap's
box: the routed lane round the leader's front, the guiders its leaving cuts
off, the fall-back of a row's head at the path's end, and the guiders the
gossip has forgotten."""

from __future__ import annotations

import math
from dataclasses import replace

from robot_agent.controllers import radio
from robot_agent.controllers.formation import Side
from robot_agent.controllers.leader import LeaderController, health
from robot_agent.controllers.leader.lanes import lane_clear, robots_clear
from robot_agent.controllers.leader.radio_graph import graphs
from robot_agent.controllers.leader.state import RearRoute
from robot_agent.controllers.leader.tactics import rear
from robot_agent.controllers.leader.tactics.rear import (
    pick_rear,
    route_candidates,
    scan_rear,
    scan_rear_route,
)
from robot_agent.controllers.leader.tactics.shift import Budget
from robot_agent.interfaces import StaticMap
from robot_agent.params import gains
from tests.robot_agent.test_leader import config

#: Two boxes either side of a 0.63 m gap (``swarm layouts --seed 17899``, gap 6).
GAP = StaticMap(size=(7.0, 2.0), goal=(6.3, 1.0), goal_radius=0.4, obstacles=(
    ((3.985, 0.235), (4.955, 0.235), (4.955, 0.785), (3.985, 0.785)),
    ((3.985, 1.41), (4.955, 1.41), (4.955, 1.87), (3.985, 1.87))))
LEADER = (6.207, 1.0)
PUSH = (5.154, 0.977)
#: At 300 s: the right row stands stranded behind the lower box, the left
#: row through the gap; the pusher stopped just past it, unflanked on the right.
ROWS = (("G3", "G4", "G5", "G6", "G7", "G1", "G2"), ("G11", "G10", "G12", "G13", "G8", "G9"))
EST = {"G1": (2.3, 0.75), "G2": (2.05, 0.75), "G3": (3.62, 0.75), "G4": (3.36, 0.75),
       "G5": (3.1, 0.75), "G6": (2.83, 0.75), "G7": (2.57, 0.75), "G8": (3.6, 1.25),
       "G9": (3.09, 1.25), "G10": (5.46, 1.25), "G11": (5.94, 1.25), "G12": (4.96, 1.25),
       "G13": (4.51, 1.26)}


def _setup() -> tuple:
    cfg = config(GAP)
    g = gains(cfg)
    full = graphs(ROWS, EST, LEADER, PUSH, cfg)[0]
    return g, full


def _route(g, full, keep: frozenset[str]):  # noqa: ANN202
    prior, ticks = None, 0
    while True:
        pick, prior = scan_rear_route(ROWS, EST, Side.RIGHT, PUSH, *LEADER, 0.0, GAP, g, keep,
                                      full, prior)
        ticks += 1
        if pick is not None or prior is None:
            return pick, ticks
        assert isinstance(prior, RearRoute) and ticks < 100


def test_a_pusher_past_a_gap_whose_row_is_stranded_gets_a_routed_fill_round_the_front() -> None:
    g, full = _setup()
    keep = frozenset({"G10", "G11", "G12"})  # the radio bridges there
    assert scan_rear(ROWS, EST, Side.RIGHT, PUSH, *LEADER, 0.0, GAP, g, keep,
                     Budget(1 << 30)) == (None, None)
    pick, ticks = _route(g, full, keep)
    assert pick is not None and ticks >= 1
    assert pick.guider == "G12" and pick.drops == ("G13",)
    assert pick.style == -1  # comes in from ahead, the formation on its right
    tgt = pick.target
    assert abs(tgt[0] - PUSH[0]) < 1e-9 and tgt[1] < PUSH[1] - 0.2  # beside it, on the right
    p0 = EST["G12"]
    pts = [p0, *((p0[0] + a, p0[1] + b) for a, b in pick.lane), tgt]
    assert max(p[0] for p in pts) > LEADER[0] + 0.2  # round the leader's front
    assert lane_clear(GAP, pts[1:], g.r + g.lane_clear, 0.05)
    body = 2 * g.r
    assert robots_clear({**EST, "L": LEADER, "P": PUSH}, "G12", pts[1:-1], body)


def test_a_routed_fill_takes_no_bridge_whose_leaving_cuts_off_a_guider_level_with_the_pusher(
) -> None:
    # G10 alone joins G12 (level with the pusher, under the upper box's end)
    # to G11 and the leader: it stays. G12's leaving cuts off only G13,
    # stranded in the gap behind the pusher.
    g, full = _setup()
    keep = frozenset({"G10", "G11", "G12"})
    cands = dict(route_candidates(ROWS, EST, Side.RIGHT, PUSH, *LEADER, 0.0, g, keep, full))
    assert "G10" not in cands and "G11" not in cands  # a bridge for a level guider; the head
    assert cands["G12"] == ("G13",) and cands["G13"] == ()
    assert all(EST[i][0] < PUSH[0] - 0.25 for d in cands.values() for i in d)


def test_no_routed_fill_while_the_rows_are_level_with_the_pusher() -> None:
    g, full = _setup()
    level = (("G3", "G4", "G5"), ("G11", "G10", "G12", "G13"))
    est = {**EST, "G3": (5.3, 0.75), "G4": (5.05, 0.75), "G5": (4.0, 0.1)}
    assert route_candidates(level, est, Side.RIGHT, PUSH, *LEADER, 0.0, g, frozenset(),
                            full) == []


def test_a_rear_fill_s_corridor_lane_never_runs_into_the_pusher() -> None:
    # The right row taken for dead: the left row's G13, in the gap behind the
    # pusher, has lanes up the corridor that the map and the guiders allow;
    # they end where the pusher stands, so none is taken.
    g, _ = _setup()
    rows = ((), ("G11", "G10", "G12", "G13"))
    need, body = g.r + g.lane_clear, 2 * g.r + 0.25 * g.eps
    into = [o.pick.guider for lazy in rear._options(rows, EST, Side.RIGHT, PUSH, *LEADER, 0.0,
                                                     g, frozenset())
            if (o := lazy()).robots and lane_clear(GAP, o.pts, need, 0.5 * g.r)
            and robots_clear(EST, o.pick.guider, o.pts, body)
            and not robots_clear({"P": PUSH}, o.pick.guider, o.pts, body)]
    assert into
    assert scan_rear(rows, EST, Side.RIGHT, PUSH, *LEADER, 0.0, GAP, g, frozenset(),
                     Budget(1 << 30)) == (None, None)


def test_at_the_path_s_end_a_row_s_head_falls_back_beside_the_pusher() -> None:
    # The leader stands at its path's end: its slots guard nothing. The right
    # row is its head alone, at the leader's slot; the pusher behind is
    # unflanked on the right. The head falls back beside it; on the way the
    # head never does.
    g, _ = _setup()
    rows = (("G12",), ("G10", "G11"))
    est = {"G12": (6.47, 0.75), "G10": (6.21, 1.25), "G11": (5.94, 1.25)}
    push, lx, ly = (5.448, 0.975), 6.703, 1.0
    assert pick_rear(rows, est, Side.RIGHT, push, lx, ly, 0.0, GAP, g) is None
    pick, _ = scan_rear(rows, est, Side.RIGHT, push, lx, ly, 0.0, GAP, g, frozenset(),
                        Budget(1 << 30), head=True)
    assert pick is not None and pick.guider == "G12"
    assert math.hypot(pick.target[0] - push[0], pick.target[1] - push[1]) < g.push_flank


def test_guiders_the_gossip_has_forgotten_are_taken_for_dead() -> None:
    # G2's entry has left every table (cut off for KEEP_AGES dead_after):
    # once the run is older than that the leader takes it for dead, and an
    # entry heard again re-adopts it.
    cfg = config()
    g = gains(cfg)
    c = LeaderController()
    s = c.initial_state(cfg)
    ids = [i for row in s.rows for i in row]
    table = tuple(radio.Entry(i, radio.CODES["stop"], 0, 0, 0) for i in ids if i != "G2")
    late = radio.KEEP_AGES * g.dead_ticks + 1
    h = health.assess(s, table, late, 2.3, 1.0, cfg.robot.comm_range, g)
    assert "G2" in h.dead and all("G2" not in row for row in h.rows)
    early = health.assess(s, table, late - 2, 2.3, 1.0, cfg.robot.comm_range, g)
    assert "G2" not in early.dead
    back = (*table, radio.Entry("G2", radio.CODES["stop"], 0, 0, 0))
    again = health.assess(replace(s, dead=h.dead), back, late + 1, 2.3, 1.0,
                          cfg.robot.comm_range, g)
    assert "G2" not in again.dead

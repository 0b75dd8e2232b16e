"""The leader's tactics one at a time: a tick built by hand, one rule called,
its pick (or None) asserted; and their one priority order
(:mod:`robot_agent.controllers.leader.rules`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace

import pytest

from robot_agent.controllers import radio
from robot_agent.controllers.formation import Point, Rows, Side
from robot_agent.controllers.leader import LeaderController, rules
from robot_agent.controllers.leader.health import Health
from robot_agent.controllers.leader.orders import e1l
from robot_agent.controllers.leader.state import MOVE, STOP_S, Pick, Traveller
from robot_agent.controllers.leader.tick import Tick
from robot_agent.interfaces import AgentConfig, Neighbour
from robot_agent.params import gains
from tests.robot_agent.test_leader import (
    AHEAD_ROWS,
    AHEAD_STANDS,
    CREEP_ROWS,
    CREEP_STANDS,
    GATHER_ROWS,
    GATHER_STANDS,
    LEFT_ROW,
    LEFT_STANDS,
    MAP,
    _alternating,
    _centred_box,
    _close_boxes,
    config,
    packet,
)


def tick(cfg: AgentConfig, rows: Rows, est: dict[str, Point], x: float, y: float,
         push: Point | None, *, mode: str = STOP_S, done: bool = False,
         guard: tuple[bool, bool] = (True, True), alone: bool = False,
         want_rear: Side | None = None, travellers: Sequence[Traveller] = (),
         unheard: Sequence[str] = (), creep: int = 0,
         path: tuple[Point, ...] = ((0.0, 1.0), (7.0, 1.0)),
         report: radio.PusherReport | None = None, nolane: tuple[bool, bool] = (False, False),
         neighbours: Sequence[Neighbour] = ()) -> Tick:
    """A tick in the state the rules read, as the phases before them would leave it."""
    s = replace(LeaderController().initial_state(cfg), path=path, rows=rows, creep=creep,
                mode=mode)
    h = Health((), set(unheard), rows, dict(est), list(travellers))
    t = Tick(s, packet(neighbours=neighbours, x=x, y=y), cfg, gains(cfg), x, y, 0.0, s.gossip,
             h, 0, 1.0, done, 0.0, mode)
    t.guard, t.alone, t.push_last, t.want_rear = guard, alone, push, want_rear
    t.report, t.nolane = report, nolane
    return t


# ------------------------------------------------------------ rear fill


FALL_ROWS = (("G11", "G12", "G7", "G1"), LEFT_ROW)
FALL_STANDS = {"G11": (4.45, 0.8), "G12": (4.2, 0.75), "G7": (2.56, 0.69), "G1": (2.3, 0.75),
               **LEFT_STANDS}


def fall_tick(**kw: object) -> Tick:
    """The pusher just past the first of two close boxes, its right side free
    and the right row's guiders all ahead of it (as in
    test_a_row_s_rearmost_guider_falls_back_beside_the_pusher_when_no_way_reaches_it)."""
    args: dict[str, object] = {"want_rear": Side.RIGHT}
    args.update(kw)
    return tick(config(_close_boxes()), FALL_ROWS, FALL_STANDS, 4.4, 1.08, (3.43, 0.95),
                **args)  # type: ignore[arg-type]


def over_ticks(rule: rules.Tactic, make: Callable[..., Tick], scan: str,
               **kw: object) -> tuple[Pick | None, int]:
    """``rule``'s pick on the tick ``make(**kw)`` builds, its search (the
    tick's and the state's field ``scan``) carried on from tick to tick as the
    leader's state carries it; and the ticks it took."""
    left = None
    for n in range(1, 100):
        t = make(**kw)
        t.s = replace(t.s, **{scan: left})
        pick = rule(t)
        left = getattr(t, scan)
        if pick is not None or left is None:
            return pick, n
    raise AssertionError(f"{rule.__name__}'s search never ended")


def rear_fill_over_ticks(**kw: object) -> tuple[Pick | None, int]:
    """The rear fill's pick on :func:`fall_tick`, its search carried over ticks."""
    return over_ticks(rules.rear_fill, fall_tick, "rear_scan", **kw)


def test_rear_fill_sends_the_row_s_rearmost_guider_back_when_no_lane_reaches_the_pusher() -> None:
    # every way from behind and round the front is closed: the search takes
    # two ticks of the budget before the row's own guider falls back
    pick, ticks = rear_fill_over_ticks()
    assert pick is not None and ticks == 2
    assert (pick.kind, pick.guider, pick.side, pick.style) == ("fall-back", "G12", Side.RIGHT, -1)
    assert pick.ready and not pick.ahead
    assert math.isclose(pick.phi, math.pi)  # comes in from ahead: gamma + pi
    assert pick.traveller(7, 3) == Traveller("G12", 1, -1, "fic", 7, pick.phi, 3, pick.lane,
                                             True, pick.target)


def test_rear_fill_waits_while_a_side_is_free_on_the_way_and_orders_at_the_path_s_end() -> None:
    pick, _ = rear_fill_over_ticks(guard=(True, False))
    assert pick is not None and not pick.ready
    pick, _ = rear_fill_over_ticks(guard=(True, False), done=True)
    assert pick is not None and pick.ready


@pytest.mark.parametrize("kw", [
    {"mode": MOVE},
    {"want_rear": None},
    {"push": None},
    {"unheard": ("G12",)},
    {"travellers": (Traveller("G3", 1, 1, "fic", 4, 0.0, 0, rear=True),)},
])
def test_no_rear_fill(kw: dict[str, object]) -> None:
    push = kw.pop("push", (3.43, 0.95))
    args: dict[str, object] = {"want_rear": Side.RIGHT}
    args.update(kw)
    t = tick(config(_close_boxes()), FALL_ROWS, FALL_STANDS, 4.4, 1.08,
             push, **args)  # type: ignore[arg-type]
    assert rules.rear_fill(t) is None


# ------------------------------------------------------------ fill ahead


AHEAD_PATH = ((2.3, 1.0), (6.3, 1.0), (6.7, 1.0))


def ahead_tick(**kw: object) -> Tick:
    """``alternating`` at 112 s (test_the_leader_fills_ahead_before_the_second_box_closes...)."""
    return tick(config(_alternating()), AHEAD_ROWS, AHEAD_STANDS, 3.62, 1.0, (2.9, 1.0),
                path=AHEAD_PATH, **kw)  # type: ignore[arg-type]


def fill_ahead_over_ticks(**kw: object) -> tuple[Pick | None, int]:
    """The fill ahead's pick on :func:`ahead_tick`, its search carried over ticks."""
    return over_ticks(rules.fill_ahead, ahead_tick, "ahead_scan", **kw)


def test_fill_ahead_sends_the_other_row_s_tail_round_the_front_to_the_next_slot() -> None:
    pick, ticks = fill_ahead_over_ticks()
    assert ticks > 1  # the search is more than one tick's budget
    assert pick is not None
    assert (pick.kind, pick.guider, pick.side, pick.style) == ("fill-ahead", "G13", Side.RIGHT, -1)
    assert pick.ahead and pick.ready
    assert abs(pick.phi - math.pi / 2) < 1e-9
    tr = pick.traveller(1, 0)
    assert tr.rear and tr.ahead and tr.row == 1 and tr.target == pick.target


@pytest.mark.parametrize("kw", [{"done": True}, {"alone": True}, {"guard": (True, False)},
                                {"mode": MOVE}, {"unheard": ("G13",)},
                                {"travellers": (Traveller("G3", 1, 1, "fic", 4, 0.0, 0,
                                                          rear=True),)}])
def test_no_fill_ahead(kw: dict[str, object]) -> None:
    assert fill_ahead_over_ticks(**kw)[0] is None


def test_no_fill_ahead_where_the_way_round_the_front_stays_open() -> None:
    smap = _alternating()
    cfg = config(replace(smap, obstacles=smap.obstacles[:1]))

    def one_box() -> Tick:
        return tick(cfg, AHEAD_ROWS, AHEAD_STANDS, 3.62, 1.0, (2.9, 1.0), path=AHEAD_PATH)

    assert over_ticks(rules.fill_ahead, one_box, "ahead_scan")[0] is None


# ------------------------------------------------------------ gather


def gather_tick(**kw: object) -> Tick:
    """The left row hangs on the pusher alone (test_guiders_that_hang_on_the_pusher_alone...)."""
    return tick(config(_alternating()), GATHER_ROWS, GATHER_STANDS, 5.18, 1.0, (4.29, 0.99),
                **kw)  # type: ignore[arg-type]


def test_gather_sends_the_hanging_row_s_furthest_guider_across_from_its_nearest() -> None:
    pick = rules.gather(gather_tick())
    assert pick is not None
    assert (pick.kind, pick.guider, pick.side, pick.style) == ("gather", "G10", Side.RIGHT, +1)
    assert pick.phi == 0.0 and not pick.ahead  # the leader's gamma; joins as the tail
    assert abs(pick.target[0] - 3.92) < 0.01 and abs(pick.target[1] - 0.74) < 0.01


@pytest.mark.parametrize("kw", [{"done": True}, {"alone": True}, {"mode": MOVE},
                                {"guard": (False, True)}, {"unheard": ("G10",)}])
def test_no_gather(kw: dict[str, object]) -> None:
    assert rules.gather(gather_tick(**kw)) is None


def test_no_gather_when_nobody_hangs() -> None:
    rows = ((*GATHER_ROWS[0], "G10"), GATHER_ROWS[1][:-1])
    est = dict(GATHER_STANDS)
    est["G10"] = (3.92, 0.74)
    t = tick(config(_alternating()), rows, est, 5.18, 1.0, (4.29, 0.99))
    assert rules.gather(t) is None


# ------------------------------------------------------------ row creep


CREEP_BOXES = (_centred_box(3.21, 1.63, 0.65, 0.45), _centred_box(4.52, 0.41, 0.68, 0.55))
STOPPED = radio.PusherReport(radio.CODES["stop"], radio.FLANK_RIGHT, -1, 0)
NEAR_PUSHER = [Neighbour("P", 0.75, math.pi)]


def creep_tick(**kw: object) -> Tick:
    """Held beside the second box with no lane to side 2 (test_a_row_no_lane_reaches...)."""
    return tick(config(replace(MAP, obstacles=CREEP_BOXES)), CREEP_ROWS, CREEP_STANDS, 4.3,
                0.86, (3.57, 0.98), **kw)  # type: ignore[arg-type]


def test_row_creep_steps_the_held_side_s_head_up_first() -> None:
    held = {"alone": True, "nolane": (False, True), "report": STOPPED, "neighbours": NEAR_PUSHER}
    pick = rules.row_creep(creep_tick(**held))
    assert pick is not None
    assert (pick.kind, pick.guider, pick.side, pick.style) == ("creep", "G10", Side.LEFT, -1)
    assert pick.ahead and pick.phi == 0.0


def test_the_row_that_creeps_is_the_one_no_lane_reaches() -> None:
    held = {"alone": True, "nolane": (True, False), "report": STOPPED, "neighbours": NEAR_PUSHER}
    pick = rules.row_creep(creep_tick(**held))
    assert pick is not None and pick.side is Side.RIGHT and pick.guider == CREEP_ROWS[0][0]


def test_a_creep_under_way_goes_on_without_the_hold() -> None:
    pick = rules.row_creep(creep_tick(creep=2))
    assert pick is not None and pick.guider == "G10" and pick.side is Side.LEFT


@pytest.mark.parametrize("kw", [
    {},  # not held: the leader may go on
    {"alone": True, "nolane": (False, True), "report": STOPPED},  # the pusher is not near
    {"alone": True, "nolane": (False, True), "neighbours": NEAR_PUSHER},  # no word from it
    {"creep": 2, "done": True},
    {"creep": 2, "mode": MOVE},
])
def test_no_row_creep(kw: dict[str, object]) -> None:
    assert rules.row_creep(creep_tick(**kw)) is None


# ------------------------------------------------------------ the priority order


def test_the_tactics_are_tried_in_one_order() -> None:
    assert rules.TACTICS == (rules.rear_fill, rules.fill_ahead, rules.gather, rules.row_creep)


def test_the_first_rule_that_picks_wins(monkeypatch: pytest.MonkeyPatch) -> None:
    tried: list[str] = []

    def rule(name: str, pick: bool):  # type: ignore[no-untyped-def]
        def r(t: Tick) -> Pick | None:
            tried.append(name)
            return Pick(name, "G1", Side.RIGHT, 1, (), (0.0, 0.0), 0.0) if pick else None
        return r

    monkeypatch.setattr(rules, "TACTICS", (rule("a", False), rule("b", True), rule("c", True)))
    pick = rules.choose(fall_tick())
    assert pick is not None and pick.kind == "b" and tried == ["a", "b"]


def test_the_real_rules_fall_through_to_the_first_that_applies() -> None:
    # the gather's tick with the pusher's left side free: no rear fill fits
    # there, no fill ahead applies; the gather is the pick
    t = gather_tick(want_rear=Side.LEFT)
    assert rules.rear_fill(t) is None and rules.fill_ahead(t) is None
    pick = rules.choose(t)
    assert pick is not None and pick.kind == "gather"
    # the fall-back's tick: the rear fill comes first; while its search is
    # under way (the budget cut it short), nothing after it picks
    t = fall_tick()
    assert rules.choose(t) is None and t.rear_scan is not None
    t2 = fall_tick()
    t2.s = replace(t2.s, rear_scan=t.rear_scan)
    pick = rules.choose(t2)
    assert pick is not None and pick.kind == "fall-back"


def test_a_held_leader_makes_no_e1l() -> None:
    t = fall_tick(neighbours=NEAR_PUSHER)
    assert e1l(t, None, 0)
    assert not e1l(t, rules.choose(t), 0)
    assert not e1l(t, None, 2)  # nor while a row creeps

"""The global path (planned from the first tick, a lead-in leg a tick) and driving along it."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import NamedTuple

from robot_agent.controllers import planner
from robot_agent.controllers._common import clamp, wrap
from robot_agent.controllers.formation import Point, chain_stop_offset, rank_back, slot_map
from robot_agent.controllers.leader.state import LeaderState, LeadIn
from robot_agent.interfaces import AgentConfig, Command, StaticMap
from robot_agent.params import Gains

#: The path's sharpest turn at its start and between its lead-in legs (see
#: :func:`plan`), and the most lead-in legs.
TURN_MAX = math.radians(25.0)
LEAD_MAX = 6
#: The most lead-in legs once an obstacle has cut a leg's turn short, and
#: how many chain lengths of the path ahead must then turn by TURN_MAX at most.
LEAD_MAX_BLOCKED = 10
BLOCKED_LOOK = 2.0
#: A lead-in leg's turns, as fractions of the sharpest, tried in this order:
#: where an obstacle blocks the full turn, a leg turned by less, or straight on.
LEAD_TURNS = (1.0, 0.5, 0.0)
#: Where legs turning by TURN_MAX do not reach a path they accept (the goal
#: lies inside their turn from where an obstacle lets the turn start), the
#: lead-in is planned again with legs turning by up to this: the single kink
#: the object chain was seen to pass (see ``chain`` in :func:`_planner`).
TURN_TIGHT = math.radians(34.0)
#: The most legs taken back from a dead end in one lead-in (:func:`_lead_step`).
LEAD_BACKS = 3


def prepared(x: float, y: float, th: float, config: AgentConfig, g: Gains
             ) -> list[tuple[str, float, float]]:
    """The model's first estimate of where each guider stands: the prepared
    formation of the paper's assumptions (heads at p_k^L of eq. (8), ranks
    back at 2r + eps), from the leader's own pose."""
    off = 2 * g.r + g.eps
    est: list[tuple[str, float, float]] = []
    for m in config.team:
        if m.role != "guider":
            continue
        ex, ey = rank_back(slot_map(x, y, th, m.row, off), th, m.rank, off)
        est.append((m.id, ex, ey))
    return est


def prepare_grid(s: LeaderState, config: AgentConfig, g: Gains) -> LeaderState:
    """The map's clearance on the grid of routed lanes
    (:func:`planner.clearance_grid`), once, on the tick after the plan."""
    if config.static_map is not None:
        planner.clearance_grid(config.static_map, g.plan_grid)
    return replace(s, grid_ready=True)


def plan(s: LeaderState, x: float, y: float, th: float, config: AgentConfig,
         g: Gains) -> LeaderState:
    """The global path (the leader stops where the object chain behind it is
    centred on the goal) and the prepared formation, from the first tick on.
    A path that needs a lead-in gets one leg a tick (one planner call:
    :func:`_lead_step`); until it is whole, ``s.path`` stays empty and
    ``s.lead_in`` holds the legs so far."""
    smap = config.static_map
    est = tuple(sorted(prepared(x, y, th, config, g)))
    if smap is None:
        return replace(s, path=((x, y), (x + math.cos(th), y + math.sin(th))), gamma=th,
                       est=est)
    plan_from, chain, clear = _planner(smap, config, g)
    got: LeadIn | tuple[Point, ...]
    if s.lead_in is None:
        first = plan_from((x, y))
        li = LeadIn((), (x, y), th, first, origin=(x, y, th), first=first)
        got = (*li.lead, *li.path) if _lead_done(li, chain) else li
    else:
        step = _lead_step(s.lead_in, plan_from, smap, chain, clear, g.r)
        got = _again(s.lead_in, step.path) if isinstance(step, _GaveUp) else step
    if isinstance(got, LeadIn):
        return replace(s, lead_in=got, est=est)
    path = got
    gamma = math.atan2(path[1][1] - path[0][1], path[1][0] - path[0][0]) \
        if len(path) > 1 else th
    return replace(s, path=path, seg=0, gamma=gamma, est=est, lead_in=None)


def _planner(smap: StaticMap, config: AgentConfig, g: Gains
             ) -> tuple[Callable[[Point], tuple[Point, ...]], float, float]:
    """The planner call from a point with the team's clearances, the object
    chain's length and the obstacles' clearance."""
    big = max(g.r, g.object_max)
    # the leader stops where the chain of objects behind it is centred on the goal
    final_offset = chain_stop_offset(config.object_radii, g.r, g.eps)
    # an obstacle in a row's lane but beyond the pusher's side rays from the
    # path: run next to it, so that it walls the corridor where it is sensed.
    # A chain of three objects only bends towards one that takes half a
    # guider or more of the slot (its face within 2r + eps + r/2 of the
    # path): bent 0.15 m or more towards a face farther out (0.31-0.35 m
    # off the axis), its rear object was left behind past the obstacle's
    # end; not bent, those layouts went through (docs/history/
    # 2026-12-17-readme-notebook.md, "Random layouts").
    three = len(config.object_radii) >= 3
    band = (g.r + 0.9 * g.s_max, (2.5 if three else 3.0) * g.r + g.eps)
    clear = big + g.plan_clear
    # Beside it, the corridor as wide as between the rows (a guider's
    # inner edge is r + eps from the path), give or take plan_hug: at
    # plan_clear, 4 cm further out, an object riding the obstacle's face
    # jammed on the first guider past it.
    near = max(g.r + g.eps, big + g.plan_hug)
    # A goal that needs a sharp turn from the formation's heading: the
    # object chain, pushed straight on, jams against the row on the
    # outside of a bend of 50 deg (34 deg went through). The path first
    # turns by at most TURN_MAX a chain's length at a time.
    chain = 2 * g.r + g.eps + sum(2 * o for o in config.object_radii)
    # Past an obstacle the path ran next to, a chain of three objects
    # (0.92 m from the leader to the pusher) ramps back over its own
    # length, not the 0.5 m lead-in: bent across the obstacle's end by a
    # short ramp, its rear object rode out into the pocket beyond it.
    # Two objects keep the short ramp (docs/history/
    # 2026-12-17-readme-notebook.md, "Running next to obstacles").
    slot = 2 * g.r + g.eps
    ramp = 2 * slot
    tail = max(ramp, g.chain) if three else None
    # An obstacle beside a leg for less than a slot (hug_min) is not run next to.

    def plan_from(at: Point) -> tuple[Point, ...]:
        return planner.plan(smap, at, clear, g.plan_wall, clear, final_offset, band,
                            ramp, near, tail, slot)

    return plan_from, chain, clear


def _turn(path: Sequence[Point], h: float) -> float:
    """The turn from heading ``h`` onto the path's first leg, rad."""
    return wrap(math.atan2(path[1][1] - path[0][1], path[1][0] - path[0][0]) - h)


def _sharpest(path: Sequence[Point], h: float, length: float) -> float:
    """The largest turn from heading ``h`` onto any leg of ``path`` that
    starts within ``length`` of its start, rad."""
    worst, run = 0.0, 0.0
    for a, b in zip(path, path[1:], strict=False):
        if run > length:
            break
        d = math.hypot(b[0] - a[0], b[1] - a[1])
        if d > 1e-9:
            worst = max(worst, abs(wrap(math.atan2(b[1] - a[1], b[0] - a[0]) - h)))
        run += d
    return worst


def _most(li: LeadIn) -> float:
    """The sharpest turn of the lead-in's legs and of the path they lead to, rad."""
    return TURN_TIGHT if li.loose else TURN_MAX


def _lead_done(li: LeadIn, chain: float) -> bool:
    """Whether the lead-in is whole: its path's first turn is within
    :func:`_most`, or it has LEAD_MAX legs. Once an obstacle has cut a leg's
    turn short, the path's turns over the next BLOCKED_LOOK chain lengths
    (``chain`` m each) must all be within it (the planned path from beside
    the obstacle turns round its corner within a few centimetres), with up
    to LEAD_MAX_BLOCKED legs."""
    if len(li.path) < 2:
        return True
    if li.fallback:
        return len(li.lead) >= LEAD_MAX_BLOCKED or \
            _sharpest(li.path, li.h, BLOCKED_LOOK * chain) <= _most(li)
    return len(li.lead) >= LEAD_MAX or abs(_turn(li.path, li.h)) <= _most(li)


class _GaveUp(NamedTuple):
    """The lead-in ended in its fallback: the path as it stood when an obstacle
    first cut a leg short."""

    path: tuple[Point, ...]


def _whole(li: LeadIn, chain: float) -> tuple[Point, ...] | _GaveUp:
    """The path behind a whole lead-in; given up for the path as it stood
    when an obstacle first cut a leg short if the legs since have not
    brought its turns within :func:`_most` (they circle round a goal inside
    the turn)."""
    if li.fallback and _sharpest(li.path, li.h, BLOCKED_LOOK * chain) > _most(li):
        return _GaveUp(li.fallback)
    return (*li.lead, *li.path)


def _again(li: LeadIn, gave_up: tuple[Point, ...]) -> LeadIn | tuple[Point, ...]:
    """After legs turning by TURN_MAX gave up, the lead-in from the start
    again with legs turning by up to TURN_TIGHT; after those gave up too,
    the path the first legs fell back to."""
    if li.loose:
        return li.loose
    x, y, th = li.origin
    return LeadIn((), (x, y), th, li.first, origin=li.origin, first=li.first, loose=gave_up)


def _lead_step(li: LeadIn, plan_from: Callable[[Point], tuple[Point, ...]], smap: StaticMap,
               chain: float, clear: float, r: float
               ) -> LeadIn | tuple[Point, ...] | _GaveUp:
    """One more leg of the lead-in, a chain's length turned by
    :func:`_most` towards the path (one planner call, from its end); where
    an obstacle is closer than ``clear`` to that leg, turned by half as much
    or straight on. Where it is closer to each of them (a dead end), the
    last leg that had a smaller turn left to try is taken back and turned
    by less (up to LEAD_BACKS times); else the whole path."""
    need = _turn(li.path, li.h)
    most = _most(li)
    for k in range(li.skip, len(LEAD_TURNS)):
        # never past the path's own heading: a leg that overshot it zig-zagged
        turn = min(LEAD_TURNS[k] * most, abs(need))
        h = wrap(li.h + math.copysign(turn, need))
        q = (li.at[0] + chain * math.cos(h), li.at[1] + chain * math.sin(h))
        # the planner grows obstacles by up to 8 % more at their corners: from a
        # leg that ends on the grown boundary it would find no path at all
        if planner.segment_clearance(smap, li.at, q, 0.5 * r) >= 1.1 * clear:
            break
    else:
        if li.back is not None and li.backs < LEAD_BACKS:
            return _lead_step(li.back._replace(backs=li.backs + 1), plan_from, smap, chain,
                              clear, r)
        return _GaveUp(li.fallback) if li.fallback else (*li.lead, *li.path)
    fallback = li.fallback or ((*li.lead, *li.path) if turn < most else ())
    back = li._replace(skip=k + 1) if k + 1 < len(LEAD_TURNS) else li.back
    nxt = li._replace(lead=(*li.lead, li.at), at=q, h=h, path=plan_from(q), fallback=fallback,
                      skip=0, back=back)
    return _whole(nxt, chain) if _lead_done(nxt, chain) else nxt


def drive(path: Sequence[Point], seg: int, x: float, y: float, th: float, v: float,
          remaining: float, rem: tuple[float, float], robot_in: tuple[bool, bool],
          g: Gains) -> Command:
    _, _, along, _ = planner.project(path, x, y, seg)
    lx, ly, _ = planner.point_at(path, along + g.lead_lookahead)
    want = math.atan2(ly - y, lx - x)
    err = wrap(want - th)
    w = clamp(g.lead_turn_gain * err, -g.w_max, g.w_max)
    stop_in = remaining
    for k in (0, 1):
        if robot_in[k]:
            stop_in = min(stop_in, rem[k])
    vmax = math.sqrt(2 * g.lead_brake * max(0.0, stop_in)) + g.lead_min_speed
    vv = min(g.lead_speed, vmax) * max(0.0, math.cos(err))
    return Command(vv, w)

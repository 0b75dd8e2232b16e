"""Rear fills: a guider beside the pusher where its row ends ahead of it."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from functools import partial
from typing import NamedTuple

from robot_agent.controllers import radio as gossip
from robot_agent.controllers.formation import (
    Point,
    Rows,
    Side,
    corridor_entry,
    frame,
)
from robot_agent.controllers.leader.lanes import (
    lane_clear,
    robots_clear,
    route_lane,
    search_on,
    team_lane_search,
)
from robot_agent.controllers.leader.radio_graph import RadioGraph
from robot_agent.controllers.leader.state import RearPick, RearRoute
from robot_agent.controllers.leader.tactics.shift import ROUTE_WORK, Budget
from robot_agent.interfaces import StaticMap
from robot_agent.params import Gains


class _Option(NamedTuple):
    """One lane a rear fill may take: the pick if the lane is clear, the
    points to check (the guider, its legs, the target) and whether the
    guiders standing must keep clear of it too."""

    pick: RearPick
    pts: list[Point]
    robots: bool


def pick_rear(rows: Rows, est: dict[str, Point],
              side: Side, push: Point, x: float, y: float, gamma: float,
              smap: StaticMap | None, g: Gains, keep: frozenset[str] = frozenset()
              ) -> RearPick | None:
    """A rear fill for ``side``: the other row's tail, its lane
    and the point beside the pusher it lines up at; None if none fits.

    The row that flanks the pusher on side k ends ahead of it (after an
    obstacle replaced that row, or when the object chain is long): the
    leader's cycling only ever adds guiders at the head, so waiting for
    the pusher there waits for ever. The other row's tail goes to a point
    on side k beside the pusher, up to one slot ahead of it or half a
    slot behind (still within ``push_flank`` of it; behind it when an
    obstacle just ahead will flank it once it moves), the first the map
    lets a lane reach:
    backing out behind the formation and the pusher, crossing and coming
    in from behind (VEDF rotation gamma); or, where an obstacle just
    behind the pusher closes that way, forward along its own row's
    outside, round the leader's front and back along side k's outside,
    coming in from ahead (rotation gamma + pi). Failing both, the guider
    of the other row nearest behind the pusher crosses the corridor
    behind it. Only taken from a row longer than row k by two or more,
    and never its head. With no limit on the work: :func:`scan_rear`
    spreads it over ticks."""
    return scan_rear(rows, est, side, push, x, y, gamma, smap, g, keep, Budget(1 << 30))[0]


def scan_rear(rows: Rows, est: dict[str, Point], side: Side, push: Point, x: float, y: float,
              gamma: float, smap: StaticMap | None, g: Gains, keep: frozenset[str],
              budget: Budget, start: int = 0, head: bool = False
              ) -> tuple[RearPick | None, int | None]:
    """:func:`pick_rear` within ``budget`` (a lane checked against the map
    costs one; the first is checked even with none left, so that the search
    ends although the sides' take the budget), from its ``start``-th lane on:
    the pick, and where to go on from next tick if the budget ran out first
    (None: every lane was tried). ``head``: a row's head may fall back (at
    the path's end, where the leader's slots guard nothing)."""
    need = g.r + g.lane_clear
    body = 2 * g.r + 0.25 * g.eps
    standing = {**est, gossip.PUSHER: push}  # a lane up the corridor stops short of the pusher
    for n, lazy in enumerate(_options(rows, est, side, push, x, y, gamma, g, keep, head)):
        if n < start:
            continue  # tried on an earlier tick: not even built
        opt = lazy()
        if smap is None:
            return opt.pick, None
        if not budget.take() and n > start:  # one lane a tick at least
            return None, n
        if lane_clear(smap, opt.pts, need, 0.5 * g.r) \
                and (not opt.robots or robots_clear(standing, opt.pick.guider, opt.pts, body)):
            return opt.pick, None
    return None, None


#: An option built when it is tried (a lane round the leader's front costs
#: a :func:`route_lane`).
_Lazy = Callable[[], _Option]


def _options(rows: Rows, est: dict[str, Point], side: Side, push: Point, x: float, y: float,
             gamma: float, g: Gains, keep: frozenset[str], head: bool = False
             ) -> Iterator[_Lazy]:
    """Every lane :func:`pick_rear` tries, in its order."""
    theirs = [i for i in rows[side.other.index] if i in est]
    mine = [i for i in rows[side.index] if i in est]
    if len(theirs) >= 2 and len(theirs) - len(mine) >= 2:
        if theirs[-1] not in keep:  # a radio bridge stays
            for ahead in _aheads(g):
                yield from _tail_lanes(rows, est, theirs, mine, side, push, ahead, x, y,
                                       gamma, g)
        yield from _cross_behind(theirs, est, side, push, x, y, gamma, g, keep)
    yield from _fall_back(mine if head else mine[1:], est, side, push, x, y, gamma, g, keep)


def _aheads(g: Gains) -> tuple[float, ...]:
    """How far ahead of the pusher (along gamma) a rear fill's point may be,
    in the order tried: beside it, half a slot and a slot ahead, half a slot behind."""
    off = 2 * g.r + g.eps
    return (0.0, 0.5 * off, off, -0.5 * off)


def _option(gid: str, style: int, pts: list[Point], tgt: Point, robots: bool) -> _Option:
    """The option of the lane through ``pts`` (the guider's position first) to ``tgt``."""
    p0 = pts[0]
    lane = tuple((px - p0[0], py - p0[1]) for px, py in pts[1:])
    return _Option(RearPick(gid, style, lane, tgt), [*pts, tgt], robots)


def _tail_lanes(rows: Rows, est: dict[str, Point], theirs: Sequence[str], mine: Sequence[str],
                side: Side, push: Point, ahead: float, x: float, y: float, gamma: float,
                g: Gains) -> Iterator[_Lazy]:
    """The other row's tail (the last of ``theirs``) to the point ``ahead``
    of the pusher on side k: round the back, up the corridor behind the
    pusher, or round the leader's front."""
    gid = theirs[-1]
    off = 2 * g.r + g.eps
    width = 2 * g.r + g.s_desired
    along, lateral, pt = frame(x, y, gamma)
    sk = side.sign
    p0 = est[gid]
    backs = [along(est[i]) for r in (theirs, mine) for i in r[-1:]]
    backs += [along(p0), along(push)]
    crossings = sorted({min(backs) - width, along(push) - width})
    ap = along(push)
    style_behind = side.style  # the formation on its left going to row 1's side
    entry = corridor_entry(theirs, est, gid, gamma, side.other, off)
    cu = math.atan2(push[1] - entry[1], push[0] - entry[0])
    cx, cy = math.cos(cu), math.sin(cu)
    tgt = pt(ap + ahead, lateral(push) + sk * off)
    for a_cross in crossings:
        if along(p0) < a_cross:
            continue
        yield partial(_option, gid, style_behind,
                      [p0, pt(a_cross, lateral(p0)), pt(a_cross, lateral(tgt)),
                       pt(along(tgt) - width, lateral(tgt))], tgt, True)
    # up the empty corridor behind the pusher (an obstacle, or guiders
    # stranded behind one, close the way round the back)
    q = (tgt[0] - width * cx, tgt[1] - width * cy)
    t_c = (q[0] - entry[0]) * cx + (q[1] - entry[1]) * cy
    if t_c > 0:
        c = (entry[0] + t_c * cx, entry[1] + t_c * cy)
        yield partial(_option, gid, style_behind, [p0, entry, c, q], tgt, True)

    def front() -> _Option:
        """From ahead: the other row's own lane round the leader's front."""
        style = -style_behind
        legs = [(p0[0] + a, p0[1] + b)
                for a, b in route_lane(rows, est, gid, style, side, x, y, gamma, None, g)]
        lat_out = sk * (off + width)
        return _option(gid, style, [p0, *legs, pt(0.0, lat_out), pt(along(tgt) + width, lat_out),
                                    pt(along(tgt) + width, lateral(tgt))], tgt, False)

    yield front


def _cross_behind(theirs: Sequence[str], est: dict[str, Point], side: Side, push: Point,
                  x: float, y: float, gamma: float, g: Gains, keep: frozenset[str]
                  ) -> Iterator[_Lazy]:
    """No lane for the tail (an obstacle behind the formation and another
    ahead): a guider of the other row standing behind the pusher walls
    nothing there; the nearest one crosses the empty corridor behind the
    pusher, straight to side k, and comes in from behind."""
    off = 2 * g.r + g.eps
    width = 2 * g.r + g.s_desired
    along, lateral, pt = frame(x, y, gamma)
    sk = side.sign
    ap = along(push)
    behind = sorted((i for i in theirs[1:-1]
                     if along(est[i]) <= ap - width and i not in keep),
                    key=lambda i: -along(est[i]))
    for gid in behind:
        p0 = est[gid]
        for ahead in _aheads(g):
            tgt = pt(ap + ahead, lateral(push) + sk * off)
            yield partial(_option, gid, side.style, [p0, pt(along(p0), lateral(tgt)),
                                                     pt(along(tgt) - width, lateral(tgt))],
                          tgt, True)


def _fall_back(mine: Sequence[str], est: dict[str, Point], side: Side, push: Point, x: float,
               y: float, gamma: float, g: Gains, keep: frozenset[str]) -> Iterator[_Lazy]:
    """A rear fill from ``side``'s row itself (``mine``: the guiders of it that
    may go, the head only at the path's end): its rearmost guider standing ahead of
    the pusher walks back along the row's line to a point
    beside the pusher, coming in from ahead.

    The last resort: the first box just behind the pusher closes every way
    from behind and the second one, ahead on the other side, the way round
    the leader's front (boxes on alternating sides, close together)."""
    off = 2 * g.r + g.eps
    width = 2 * g.r + g.s_desired
    along, lateral, pt = frame(x, y, gamma)
    sk = side.sign
    ap = along(push)
    fall = [i for i in mine if along(est[i]) > ap + off + width and i not in keep]
    if not fall:
        return
    gid = min(fall, key=lambda i: along(est[i]))
    p0 = est[gid]
    for ahead in (0.0, 0.5 * off, off, 1.5 * off):
        tgt = pt(ap + ahead, lateral(push) + sk * off)
        if along(p0) < along(tgt) + width:
            return
        yield partial(_option, gid, side.other.style, [p0, pt(along(tgt) + width, lateral(tgt))],
                      tgt, False)


def route_candidates(rows: Rows, est: dict[str, Point], side: Side, push: Point, x: float,
                     y: float, gamma: float, g: Gains, keep: frozenset[str],
                     radio: RadioGraph) -> list[tuple[str, tuple[str, ...]]]:
    """Whom a routed rear fill may send to ``side``: the other row's guiders
    but its head, nearest the pusher first; none unless that row has at
    least two more guiders level with the pusher or ahead of it than row k
    (those behind an obstacle the pusher has passed flank nothing, whichever
    row they are in). Of the guiders ``keep`` holds, only a radio bridge
    whose leaving cuts off (``radio``: the model's graph) nobody but such
    guiders behind the pusher: they stand stranded, and waiting for them
    would wait for ever. Each with the guiders its leaving cuts off."""
    along = frame(x, y, gamma)[0]
    back = along(push) - (2 * g.r + g.s_desired)
    theirs = [i for i in rows[side.other.index] if i in est]
    mine = [i for i in rows[side.index] if i in est]
    level = sum(along(est[i]) > back for i in theirs) - sum(along(est[i]) > back for i in mine)
    if level < 2:
        return []
    heard = radio.reach()

    def cut(gid: str) -> tuple[str, ...] | None:
        if gid not in keep:
            return ()
        lost = heard - radio.reach(skip=gid) - {gid, "L", "P"}
        if lost and all(i in est and along(est[i]) <= back for i in lost):
            return tuple(sorted(lost))
        return None

    out = [(i, c) for i in theirs[1:] if (c := cut(i)) is not None]
    return sorted(out, key=lambda ic: math.hypot(est[ic[0]][0] - push[0],
                                                 est[ic[0]][1] - push[1]))


def scan_rear_route(rows: Rows, est: dict[str, Point], side: Side, push: Point, x: float,
                    y: float, gamma: float, smap: StaticMap, g: Gains, keep: frozenset[str],
                    radio: RadioGraph, prior: RearRoute | None
                    ) -> tuple[RearPick | None, RearRoute | None]:
    """A rear fill along a routed lane (:func:`team_lane_search`) to the
    point beside the pusher on ``side``, for one candidate of
    :func:`route_candidates` a tick, going on from ``prior``: the pick, and
    the search to go on with next tick (None: the pass has ended).

    For when every fixed lane of :func:`pick_rear` is closed: a row stranded
    behind the box on its side of a gap and the pusher stopped just past
    the gap's end, unflanked on that side. The only way there is round the
    leader's front, from the other row's guiders past the gap; the fixed
    front lane runs along the row's outside, which the other box closes for
    the row's tail."""
    ids = route_candidates(rows, est, side, push, x, y, gamma, g, keep, radio)
    start = prior.next if prior is not None and prior.side == int(side) else 0
    if start >= len(ids):
        return None, None
    gid, drops = ids[start]
    along, lateral, pt = frame(x, y, gamma)
    tgt = pt(along(push), lateral(push) + side.sign * (2 * g.r + g.eps))
    pending = prior.route if prior is not None and prior.side == int(side) else None
    lane = pending if pending is not None and pending.gid == gid else \
        team_lane_search(est, gid, tgt, x, y, smap, g, push)
    if not search_on(lane, ROUTE_WORK):
        return None, RearRoute(int(side), start, lane)
    route = lane.search.result
    if not route:
        return None, RearRoute(int(side), start + 1) if start + 1 < len(ids) else None
    p0 = lane.p0
    last = route[-2] if len(route) > 1 else p0
    ahead = along(tgt) - along(last) < 0  # its last leg runs back along the formation
    legs = tuple((px - p0[0], py - p0[1]) for px, py in route[:-1])
    return RearPick(gid, -side.style if ahead else side.style, legs, tgt, drops), None

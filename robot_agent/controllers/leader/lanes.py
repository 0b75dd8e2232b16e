"""Lanes round the formation on the model, and the clearance checks they pass."""

from __future__ import annotations

import collections
import functools
import math
from collections.abc import Sequence
from typing import NamedTuple

from robot_agent.controllers import planner, vedf
from robot_agent.controllers._common import wrap
from robot_agent.controllers.formation import (
    Point,
    Rows,
    Side,
    corridor_entry,
    frame,
    outside_lane,
    row_sign,
)
from robot_agent.interfaces import StaticMap
from robot_agent.params import Gains


def lane_clear(smap: StaticMap, pts: Sequence[Point], need: float, step: float) -> bool:
    """Each leg of the polyline ``pts`` keeps ``need`` from the map
    (:func:`planner.segment_clear`)."""
    return _lane_clear(smap, tuple(pts), need, step)


@functools.lru_cache(maxsize=2048)
def _lane_clear(smap: StaticMap, pts: tuple[Point, ...], need: float, step: float) -> bool:
    """:func:`lane_clear`, remembered: while the team stands, the model's
    lanes are the same tick after tick."""
    for i in range(len(pts) - 1):
        if not planner.segment_clear(smap, pts[i], pts[i + 1], step, need):
            return False
    return True


def robots_clear(est: dict[str, Point], skip: str, pts: Sequence[Point], need: float) -> bool:
    """No guider the model has standing (but ``skip``) within ``need`` of the
    polyline ``pts``: the map knows the obstacles, not the stranded guiders."""
    for i in range(len(pts) - 1):
        (ax, ay), (bx, by) = pts[i], pts[i + 1]
        ex, ey = bx - ax, by - ay
        ll = ex * ex + ey * ey
        for gid, (qx, qy) in est.items():
            if gid == skip:
                continue
            t = 0.0 if ll < 1e-12 else max(0.0, min(1.0, ((qx - ax) * ex + (qy - ay) * ey) / ll))
            if math.hypot(ax + t * ex - qx, ay + t * ey - qy) < need:
                return False
    return True


#: The routes :meth:`LeaderController._pick` tries for a lane: the usual one,
#: then up the corridor behind the pusher, shifted (in r) from the guider's
#: own row towards the other when guiders stand close to the corridor's line.
ROUTES = ((False, 0.0), (True, 0.0), (True, 0.5), (True, 1.0), (True, -0.5))


def route_lane(rows: Rows, est: dict[str, Point], gid: str, style: int, row: int, x: float,
               y: float, gamma: float, push: Point | None, g: Gains, corridor: bool = False,
               shift: float = 0.0) -> tuple[Point, ...]:
    """The route for ``gid`` to row ``row``'s slot along lane ``style``, on the model.

    Lane row j (1 for style +1, 2 for -1). A guider of row j steps out
    sideways and runs along row j's outside; one of the other row first
    backs out behind the formation (behind both tails and the pusher) and
    crosses to row j's outside. With ``corridor`` (a guider standing
    behind the pusher, where an obstacle closes the way round the back or
    along its own row: boxes on alternating sides) it instead steps into
    the empty corridor behind the pusher (``shift`` further from its own
    row), runs up it and crosses just behind the pusher and behind the
    part of row j standing by it, passing row j's guiders stranded
    further back. At the head it ends
    beside the slot, outside (its own row: lining-up comes in from
    outside), or goes round the leader's front and ends ahead of the
    other row's slot. Offsets from ``est[gid]``, map frame; empty if the
    corridor route does not apply."""
    if gid not in est:
        return ()
    j = 1 if style > 0 else 2
    sj = row_sign(j)
    off = 2 * g.r + g.eps
    width = 2 * g.r + g.s_desired
    along, lateral, pt = frame(x, y, gamma)

    p0 = est[gid]
    pts: list[Point] = []
    if corridor:
        up_corridor = _corridor_legs(rows, est, gid, j, push, gamma, shift, g)
        if up_corridor is None:
            return ()
        pts.extend(up_corridor)
    elif gid in rows[j - 1]:
        pts.extend(outside_lane(rows, est, j, width, gid, gamma))
    else:
        backs = [along(est[i]) for k in (0, 1) for i in rows[k][-1:] if i in est]
        backs.append(along(p0))
        if push is not None:
            backs.append(along(push))
        a_cross = min(backs) - width
        pts.append(pt(a_cross, lateral(p0)))
        pts.append(pt(a_cross, sj * (off + width)))
        pts.extend(outside_lane(rows, est, j, width, None, gamma))
    if row == j:
        pts.append(pt(0.0, sj * (off + width)))
    else:
        fr = 2 * g.r + g.s_desired + g.r
        pts.append(pt(fr, sj * (off + width)))
        pts.append(pt(fr, 0.0))
        # ahead of the slot, within the lining-up order's reach
        pts.append(pt(2 * g.r + g.s_desired, -sj * off))
    return tuple((px - p0[0], py - p0[1]) for px, py in pts)


def _corridor_legs(rows: Rows, est: dict[str, Point], gid: str, j: int, push: Point | None,
                   gamma: float, shift: float, g: Gains) -> list[Point] | None:
    """:func:`route_lane`'s corridor legs (map points): into the corridor,
    up it (``shift`` further from the guider's own row) to just behind the
    pusher and the part of row j standing by it, out to row j's outside and
    along it past row j's guiders stranded further back; None if the
    corridor route does not apply."""
    off = 2 * g.r + g.eps
    width = 2 * g.r + g.s_desired
    sj = row_sign(j)
    own = 1 if gid in rows[0] else 2
    if push is None or gid not in rows[own - 1]:
        return None
    # in the corridor's own frame (see corridor_entry)
    entry = corridor_entry(rows[own - 1], est, gid, gamma, own, off)
    cu = math.atan2(push[1] - entry[1], push[0] - entry[0])
    cx, cy = math.cos(cu), math.sin(cu)
    # run ``shift`` further from its own row (past guiders standing in it)
    si = -row_sign(own)
    entry = (entry[0] + shift * si * -cy, entry[1] + shift * si * cx)

    def up(p: Point) -> float:
        return (p[0] - entry[0]) * cx + (p[1] - entry[1]) * cy

    # It steps out just behind the pusher and behind the part of row j
    # that stands there; guiders of row j stranded further back (behind
    # an obstacle, like this one) it passes in the corridor.
    reach = up(push) - width
    start: str | None = None
    for i in sorted((i for i in rows[j - 1] if i in est and i != gid),
                    key=lambda i: -up(est[i])):
        if up(est[i]) <= reach - width:
            break
        reach = min(reach, up(est[i]) - width)
        start = i
    if reach < 0:
        return None
    c = (entry[0] + reach * cx, entry[1] + reach * cy)
    out = off + width  # row j's outside, from the corridor's centre
    pts = [entry, c, (c[0] + sj * out * -cy, c[1] + sj * out * cx)]
    if start is not None:
        pts.extend(outside_lane(rows, est, j, width, start, gamma))
    return pts


def round_front(rows: Rows,
                est: dict[str, Point], gid: str, own: Side, x: float, y: float,
                gamma: float, smap: StaticMap, g: Gains, fr: float = 0.0
                ) -> list[Point] | None:
    """Row ``own``'s guider ``gid``: its lane along its row's outside and
    across the front of a leader at (x, y) heading gamma, ``fr`` ahead of
    it (at least 2r + s_desired + r), to the other side's outside (map
    points, from where it stands); None if the map closes it."""
    off = 2 * g.r + g.eps
    width = 2 * g.r + g.s_desired
    fr = max(fr, 2 * g.r + g.s_desired + g.r)
    sj = own.sign
    lane = route_lane(rows, est, gid, own.style, own, x, y, gamma, None, g)
    if not lane:
        return None
    _, _, pt = frame(x, y, gamma)
    p0 = est[gid]
    pts = [p0, *((p0[0] + a, p0[1] + b) for a, b in lane),
           pt(fr, sj * (off + width)), pt(fr, -sj * (off + width))]
    return pts if lane_clear(smap, pts, need=g.r + g.lane_clear, step=0.5 * g.r) else None


def gap_clear(smap: StaticMap, est: dict[str, Point],
              rows: Rows, style: int, a: Point,
              b: Point, g: Gains, skip: str = "") -> bool:
    """A corridor lane's step out, from ``a`` to ``b``, just behind lane
    row j's guiders standing by the pusher and past the corner of the
    obstacle behind them: room for a follower between the two, which
    keeps s_desired from one and turns away from anything within
    ``fic_free_block`` on its front diagonal (half of that abreast). The
    map and the model each let a narrower gap pass, and the follower
    would wait in it for ever: at 0.31 m between a box's corner and a
    guider's body it did."""
    ids = [est[i] for i in rows[0 if style > 0 else 1] if i in est and i != skip]
    if not ids:
        return True
    gap = 2 * g.r + g.s_desired + 0.5 * g.fic_free_block
    n = max(1, math.ceil(math.hypot(b[0] - a[0], b[1] - a[1]) / (0.5 * g.r)))
    for i in range(n + 1):
        px, py = a[0] + (b[0] - a[0]) * i / n, a[1] + (b[1] - a[1]) * i / n
        d = min(math.hypot(qx - px, qy - py) for qx, qy in ids) - g.r
        if d + planner.clearance(smap, px, py) < gap:
            return False
    return True


class LaneSearch(NamedTuple):
    """A routed lane being searched for guider ``gid`` from ``p0`` (its
    position when the search began), over as many ticks as the work takes
    (:class:`planner.GridRoute`); ``key`` is what it was asked."""

    gid: str
    p0: Point
    key: tuple[object, ...]
    search: planner.GridRoute


#: Routed lanes whose search has ended, by what they were asked, the
#: oldest dropped first: a standing leader asks the same again once its scan
#: comes round.
_ENDED: collections.OrderedDict[tuple[object, ...], planner.GridRoute] = \
    collections.OrderedDict()
ENDED_KEPT = 256


def lane_search(gid: str, p0: Point, smap: StaticMap, start: Point, goal: Point,
                discs: tuple[tuple[float, float, float], ...],
                fixed: tuple[tuple[float, float, float], ...], need: float, prefer: float,
                escape: float, cell: float) -> LaneSearch:
    """A search for :func:`planner.grid_route`'s route round ``discs`` and
    ``fixed``: the ended one if that was asked before, else a new one."""
    key = (smap, start, goal, discs, fixed, need, prefer, escape, cell)
    ended = _ENDED.get(key)
    if ended is not None:
        _ENDED.move_to_end(key)
        return LaneSearch(gid, p0, key, ended)
    return LaneSearch(gid, p0, key,
                      planner.GridRoute(smap, start, goal, discs, need, prefer, escape, cell,
                                        fixed))


def team_lane_search(est: dict[str, Point], gid: str, goal: Point, x: float, y: float,
                     smap: StaticMap, g: Gains, push: Point) -> LaneSearch:
    """A routed lane for guider ``gid`` from where it stands to ``goal``,
    round the leader at (x, y), the pusher, the objects' line between them
    and the other guiders: it keeps a body's width from each, r + 2
    ``lane_clear`` from the map, and runs down the middle of the passages
    it takes."""
    body = 2 * g.r + 0.25 * g.eps
    wide = max(g.r, g.object_max) + g.r + 0.25 * g.eps  # round the objects' line
    n = max(2, math.ceil(math.hypot(x - push[0], y - push[1]) / g.plan_grid))
    fixed = ((x, y, body), (push[0], push[1], body),
             *((push[0] + (x - push[0]) * i / n, push[1] + (y - push[1]) * i / n, wide)
               for i in range(1, n)))
    discs = tuple((round(qx, 2), round(qy, 2), body) for i, (qx, qy) in sorted(est.items())
                  if i != gid)
    p0 = est[gid]
    return lane_search(gid, p0, smap, (round(p0[0], 2), round(p0[1], 2)), goal, discs, fixed,
                       g.r + 2 * g.lane_clear, g.r, body, g.plan_grid)


def search_on(lane: LaneSearch, work: float) -> bool:
    """Spend ``work`` on ``lane``'s search; whether it has ended (then it is
    remembered for :func:`lane_search`)."""
    if lane.search.done:
        return True
    if not lane.search.advance(work):
        return False
    _ENDED[lane.key] = lane.search
    while len(_ENDED) > ENDED_KEPT:
        _ENDED.popitem(last=False)
    return True


def choose_phi(smap: StaticMap | None, sx: float, sy: float, px: float, py: float,
               gamma: float, row: int, g: Gains) -> float:
    """VEDF rotation for the slot at (sx, sy) for a guider now at (px, py) (map frame)."""
    inward = gamma - row_sign(row) * 0.5 * math.pi
    cands = [wrap(inward), wrap(gamma), wrap(gamma + math.pi)]
    need = g.r + g.lane_clear
    best_phi, best_k = cands[0], math.inf
    for phi in cands:
        bx = sx - g.approach_lane * math.cos(phi)
        by = sy - g.approach_lane * math.sin(phi)
        if smap is not None and not planner.segment_clear(
                smap, (bx, by), (sx, sy), 0.5 * g.r, need):
            continue
        lx, ly = vedf.to_local(px, py, sx, sy, phi)
        if lx < 0:
            return phi
        k = vedf.line_constant(lx, ly, g.alpha)
        if k < best_k:
            best_phi, best_k = phi, k
    # No clear approach lane from a side the guider is behind: one whose
    # field brings it straight in along a segment the map leaves clear
    # (it is within the lining-up reach) beats a field it must loop round.
    # (A guider that came round the leader's front to a slot just below
    # a slanted polygon's tip looped 1.4 m ahead and was lost.)
    if smap is not None and not planner.segment_clear(smap, (px, py), (sx, sy),
                                                      0.5 * g.r, need):
        return best_phi
    for phi in cands:
        if vedf.to_local(px, py, sx, sy, phi)[0] < 0:
            return phi
    return best_phi

"""Boxes on alternating sides: fill ahead, gather, row creep."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from collections.abc import Set as AbstractSet

from robot_agent.controllers import planner, radio
from robot_agent.controllers._common import wrap
from robot_agent.controllers.formation import (
    SIDES,
    Point,
    Rows,
    Side,
    corridor_entry,
    frame,
    slot_map,
)
from robot_agent.controllers.leader.lanes import gap_clear, lane_clear, robots_clear, round_front
from robot_agent.controllers.leader.radio_graph import LINK
from robot_agent.controllers.leader.state import GatherPick, SidePick
from robot_agent.controllers.leader.tactics.shift import Budget, scan_slot
from robot_agent.interfaces import StaticMap
from robot_agent.params import Gains

#: How many slots ahead a fill ahead looks (:meth:`LeaderController._pick_ahead`).
AHEAD_MAX = 5


def pick_ahead(rows: Rows, est: dict[str, Point],
               path: Sequence[Point], seg: int, x: float, y: float, gamma: float,
               push: Point, smap: StaticMap, g: Gains,
               keep: Callable[[], frozenset[str]]
               ) -> SidePick | None:
    """A fill ahead: (guider, side, style, lane, target, phi), or None.

    Boxes on alternating sides, close together: side k's row is stranded
    behind the first box, and its slots beyond are filled round the
    leader's front, a way the second box (ahead, on the other side) is
    about to close. Until the pusher is far enough past the first box for
    the stranded guiders to come up the corridor behind it, side k would
    then get nobody: the leader stops there for ever, short of the
    pusher's room to move on. So at the last stop before that way
    closes (it is clear from here, not from one advance on, and there no
    guider has any lane to side k's slot), the leader fills, one trip at
    a time and nearest first (each within radio reach of the one before),
    the slots of side k it will reach before the corridor opens:
    the other row's tail runs round its front and along side k's outside
    and lines up by itself at the map point of that slot (a rear fill's
    order, with the leader as its reference). It goes on once they stand.
    With no limit on the work: :func:`scan_ahead` spreads it over ticks."""
    return scan_ahead(rows, est, path, seg, x, y, gamma, push, smap, g, keep,
                      Budget(1 << 30))[0]


def scan_ahead(rows: Rows, est: dict[str, Point],
               path: Sequence[Point], seg: int, x: float, y: float, gamma: float,
               push: Point, smap: StaticMap, g: Gains,
               keep: Callable[[], frozenset[str]], budget: Budget,
               start: tuple[int, int] | None = None
               ) -> tuple[SidePick | None, tuple[int, int] | None]:
    """:func:`pick_ahead` within ``budget``: whether some guider has a lane
    to the next stop's slot is a search of the cyclic shift's
    (:func:`scan_slot`), up to some 25 lanes. ``start``: the side (1, 2)
    and that search's option to go on from (a search the budget cut short
    on an earlier tick). Returns the pick, and where to go on from next
    tick if the budget ran out first (None: the search ended)."""
    _, _, s0, _ = planner.project(path, x, y, seg)
    nxt = [planner.point_at(path, s0 + i * g.advance) for i in range(1, AHEAD_MAX + 1)]
    for side in SIDES:
        if start is not None and SIDES.index(side) < SIDES.index(Side(start[0])):
            continue  # this side found nothing on an earlier tick
        n0 = start[1] if start is not None and start[0] == int(side) else 0
        got = _ahead_on(side, rows, est, nxt, x, y, gamma, push, smap, g, keep, budget, n0)
        if isinstance(got, int):
            return None, (int(side), got)
        if got is not None:
            return got, None
    return None, None


def _ahead_on(side: Side, rows: Rows, est: dict[str, Point],
              nxt: Sequence[tuple[float, float, float]], x: float, y: float, gamma: float,
              push: Point, smap: StaticMap, g: Gains, keep: Callable[[], frozenset[str]],
              budget: Budget, start: int) -> SidePick | int | None:
    """:func:`scan_ahead` on ``side``: the pick, None for none, or the
    option of the slot search to go on from next tick (the budget ran out)."""
    off = 2 * g.r + g.eps
    width = 2 * g.r + g.s_desired
    need = g.r + g.lane_clear
    body = 2 * g.r + 0.25 * g.eps
    other = side.other
    theirs = [i for i in rows[other.index] if i in est]
    mine = [i for i in rows[side.index] if i in est]
    if len(theirs) < 3 or len(theirs) - len(mine) < 2:
        return None
    x1, y1, g1 = nxt[0]
    s1 = slot_map(x1, y1, g1, side, off)
    if planner.clearance(smap, s1[0], s1[1]) < need:
        return None
    sj = other.sign
    gid = theirs[-1]
    style = other.style  # along the other row's outside
    p0 = est[gid]
    # (the fills ahead already standing there: it crosses ahead of them)
    along0, _, pt0 = frame(x, y, gamma)
    filled = [along0(est[i]) for i in mine if along0(est[i]) >= 0.5 * g.advance]
    now = round_front(rows, est, gid, other, x, y, gamma, smap, g,
                      max(filled, default=0.0) + width)
    if now is None or round_front(rows, est, gid, other, x1, y1, g1, smap, g) is not None:
        return None  # no way round now, or still one at the next stop
    dx, dy = x1 - x, y1 - y
    base = tuple(i for i in rows[side.index]
                 if i not in est or along0(est[i]) < 0.5 * g.advance)
    rows_b = (base, rows[1]) if side is Side.RIGHT else (rows[0], base)
    found, resume = scan_slot(rows_b, est, side, x1, y1, g1, smap, g, set(), None,
                              (push[0] + dx, push[1] + dy), None, keep(), budget, start)
    if resume is not None:
        return resume
    if found is not None:
        return None  # somebody will have a lane there
    want = _slots_to_fill(nxt, side, push, x, y, smap, g)
    if gid in keep():
        return None
    # the nearest slot not yet filled: each stands within radio reach
    # of the one before
    todo = [(sq, qg) for sq, qg in want if not any(
        math.hypot(est[i][0] - sq[0], est[i][1] - sq[1]) < 0.5 * off for i in mine)]
    if not todo:
        return None
    sq, qg = todo[0]
    pts = [*now, pt0(along0(sq), -sj * (off + width))]
    if not (lane_clear(smap, [*pts, sq], need, 0.5 * g.r)
            and robots_clear(est, gid, [*pts, sq], body)):
        return None
    lane = tuple((px - p0[0], py - p0[1]) for px, py in pts[1:])
    phi = wrap(qg - side.sign * 0.5 * math.pi)
    return SidePick(gid, side, style, lane, sq, phi)


def _slots_to_fill(nxt: Sequence[tuple[float, float, float]], side: Side, push: Point, x: float,
                   y: float, smap: StaticMap, g: Gains) -> list[tuple[Point, float]]:
    """A fill ahead's slots on ``side`` (map point, heading there): at the
    leader's next stops ``nxt``, up to the first with the corridor open
    behind the pusher (room for a guider to step out to side k), or the
    first whose slot no guider fits in."""
    off = 2 * g.r + g.eps
    width = 2 * g.r + g.s_desired
    need = g.r + g.lane_clear
    sj = side.other.sign
    want: list[tuple[Point, float]] = []
    for qx, qy, qg in nxt:
        sq = slot_map(qx, qy, qg, side, off)
        if planner.clearance(smap, sq[0], sq[1]) < need:
            break
        along, lateral, pt = frame(qx, qy, qg)
        pq = (push[0] + qx - x, push[1] + qy - y)
        a_c = along(pq) - width
        if lane_clear(smap, [pt(a_c, lateral(pq)), pt(a_c, -sj * (off + width))],
                      need, 0.5 * g.r):
            break
        want.append((sq, qg))
    return want


def pick_creep(rows: Rows, est: dict[str, Point],
               side: Side, x: float, y: float, gamma: float, push: Point, smap: StaticMap,
               g: Gains, unheard: AbstractSet[str], reach: float
               ) -> SidePick | None:
    """The next step of a row creep on ``side``: (guider, side, style, lane,
    target, phi), or None when that row stands closed up.

    Boxes on alternating sides, close together: the row of side k is
    stranded behind the first box and the second closes the way round the
    leader's front, so no lane reaches side k's slot; the leader, held by
    ``alone`` (its row's head out of radio reach), would wait for ever.
    Its own row steps up instead: target i is the slot less i slots
    along the target heading, for the row's guiders from the head back,
    as far as the one beside the pusher (those behind it follow while the
    ones ahead are short); the first that stands short of its target
    walks there along its own line, turning into the slots' line only at
    the slot (a lane the map, the model's guiders and the pusher leave
    clear), and lines up by itself, as a fill ahead does.
    A step never takes a guider beyond ``reach`` of the one behind it (the
    orders hop along the row), nor closer than a slot to the one ahead:
    a row short by more than that steps up in several rounds."""
    off = 2 * g.r + g.eps
    need = g.r + g.lane_clear
    body = 2 * g.r + 0.25 * g.eps
    along, lateral, pt = frame(x, y, gamma)
    lat = lateral(slot_map(x, y, gamma, side, off))
    back = along(push) - off
    row = rows[side.index]
    short = False  # a guider beside the objects stands short of its slot
    for i, gid in enumerate(row):
        rear = -i * off < back
        if rear and not short:
            return None
        p0 = est.get(gid)
        if p0 is None or gid in unheard:
            return None
        if rear:
            a = math.inf  # behind the pusher: only as far as the ones ahead need
        else:
            a = -i * off
            short = short or along(p0) < a - 0.5 * g.r
        if i > 0 and row[i - 1] in est:
            a = min(a, along(est[row[i - 1]]) - off)
        if i + 1 < len(row) and row[i + 1] in est:
            a = min(a, along(est[row[i + 1]]) + reach)
        if along(p0) > a - 0.5 * g.r:
            continue  # in its place (or ahead of it)
        pts = _creep_lane(p0, a, lat, i == 0, along, lateral, pt, smap,
                          {**est, radio.PUSHER: push}, gid, need, body, g.r)
        if pts is None:
            return None
        lane = tuple((px - p0[0], py - p0[1]) for px, py in pts[1:])
        return SidePick(gid, side, side.style, lane, pts[-1], gamma)
    return None


def _creep_lane(p0: Point, a: float, lat: float, head: bool, along: Callable[[Point], float],
                lateral: Callable[[Point], float], pt: Callable[[float, float], Point],
                smap: StaticMap, robots: dict[str, Point], gid: str, need: float,
                body: float, r: float) -> list[Point] | None:
    """A row creep's lane from ``p0`` to ``a`` along the leader's heading
    (the slots' line at lateral ``lat``), or None if the map or a robot
    closes it: along the guider's own line (the objects bulge towards the
    slots' line), into the slots' line only at the slot itself (``head``);
    failing that, from a guider standing outside the slots' line, a step
    in onto it first and then along it (a gap one row fits: the row's own
    line outside runs past the box's corner)."""
    out = lat if abs(lateral(p0)) < abs(lat) else lateral(p0)
    ways = [[p0, pt(a, out)]]
    if abs(out - lat) > 1e-9:
        ways.append([p0, pt(along(p0), lat), pt(a, lat)])
    for pts in ways:
        if head and a > -0.5 * r and abs(lateral(pts[-1]) - lat) > 1e-9:
            pts.append(pt(a, lat))
        if lane_clear(smap, pts, need, 0.5 * r) and robots_clear(robots, gid, pts, body):
            return pts
    return None


def pick_gather(rows: Rows,
                est: dict[str, Point], hang: frozenset[str], push: Point, x: float,
                y: float, gamma: float, smap: StaticMap, g: Gains, comm: float
                ) -> GatherPick | None:
    """A gather: (guider, side, style, lane, target), or None.

    Guiders ``hang`` on the pusher alone (:func:`_hanging`): a row
    stranded behind the second of two boxes on alternating sides while
    the pusher passes it. Before the team goes on, the one of them
    furthest from the pusher runs up the corridor behind the pusher and
    stands on the other side abreast of the one nearest it (joining that
    row as its tail), within :data:`LINK` of it and of a guider joined
    to the leader: a link that holds when the pusher moves. It is kept
    there while those it links would hang without it."""
    off = 2 * g.r + g.eps
    width = 2 * g.r + g.s_desired
    need = g.r + g.lane_clear
    body = 2 * g.r + 0.25 * g.eps
    link = LINK * comm
    along, lateral, pt = frame(x, y, gamma)
    for hung in SIDES:
        mine = [i for i in rows[hung.index] if i in hang and i in est]
        if not mine:
            continue
        side = hung.other
        sk = side.sign
        anchor = min(mine, key=lambda i: math.hypot(est[i][0] - push[0],
                                                    est[i][1] - push[1]))
        joined = [est[i] for r in rows for i in r if i in est and i not in hang]
        gid = max(mine, key=lambda i: math.hypot(est[i][0] - push[0], est[i][1] - push[1]))
        p0 = est[gid]
        entry = corridor_entry(rows[hung.index], est, gid, gamma, hung, off)
        cu = math.atan2(push[1] - entry[1], push[0] - entry[0])
        cx, cy = math.cos(cu), math.sin(cu)
        style = side.style
        # abreast of the anchor, or a little off; at most beside the pusher
        # (the lane steps out of the corridor behind it)
        spots = [along(est[anchor]) + d for d in (0.0, 0.5 * off, -0.5 * off, off)]
        for a in [*(a for a in spots if a <= along(push) - width), along(push)]:
            tgt = pt(a, lateral(push) + sk * off)
            if math.hypot(tgt[0] - est[anchor][0], tgt[1] - est[anchor][1]) >= link \
                    or not any(math.hypot(tgt[0] - q[0], tgt[1] - q[1]) < link
                               for q in joined):
                continue
            q = (tgt[0] - width * cx, tgt[1] - width * cy)
            t_c = (q[0] - entry[0]) * cx + (q[1] - entry[1]) * cy
            if t_c <= 0:
                continue
            c = (entry[0] + t_c * cx, entry[1] + t_c * cy)
            pts = [p0, entry, c, q]
            if not (lane_clear(smap, [*pts, tgt], need, 0.5 * g.r)
                    and robots_clear(est, gid, [*pts, tgt], body)
                    and gap_clear(smap, est, rows, style, c, q, g, gid)):
                continue
            lane = tuple((px - p0[0], py - p0[1]) for px, py in pts[1:])
            return GatherPick(gid, side, style, lane, tgt)
    return None

"""The cyclic shift (Alg. 4): which tail fills a slot, which way round."""

from __future__ import annotations

import math
from dataclasses import dataclass

from robot_agent.controllers.formation import (
    Point,
    Rows,
    frame,
    outside_lane,
    row_sign,
    slot_map,
)
from robot_agent.controllers.leader.guards import sole_flank
from robot_agent.controllers.leader.lanes import (
    ROUTES,
    LaneSearch,
    gap_clear,
    lane_clear,
    robots_clear,
    route_lane,
    search_on,
    team_lane_search,
)
from robot_agent.controllers.leader.state import SlotPick
from robot_agent.interfaces import StaticMap
from robot_agent.params import Gains

#: The work one tick may spend choosing guiders for the slots, in lanes
#: checked (a lane: its legs against the map, and the standing guiders):
#: the firmware budget. A lane costs 0.1-0.4 ms here, a side with seven
#: candidates and five routes each up to 35 lanes; the rest of a leader's
#: step about 1-2 ms. What is left for the next tick is taken up there
#: (:class:`SideScan`).
WORK_PER_TICK = 12
#: What :func:`candidates` costs, and one routed lane (:func:`grid_pick`),
#: in lanes.
CANDIDATES_COST = 2
ROUTE_COST = 8
#: The work a tick may spend on a routed lane's search, in A* cells expanded
#: (:data:`planner.ROUTE_SETUP_WORK`; about 4 us a cell here): a search that
#: needs more goes on over the next ticks.
ROUTE_WORK = 450


@dataclass(slots=True)
class Budget:
    """The lanes this tick may still check (:data:`WORK_PER_TICK`)."""

    left: int = WORK_PER_TICK

    def take(self, n: int = 1) -> bool:
        if self.left < n:
            return False
        self.left -= n
        return True


def pick_slot(rows: Rows, est: dict[str, Point],
              row: int, x: float, y: float, gamma: float, smap: StaticMap | None, g: Gains,
              busy: set[str], lanes: set[int] | None = None,
              push: Point | None = None, chase: set[int] | None = None,
              keep: frozenset[str] = frozenset()
              ) -> SlotPick | None:
    """Which guider fills row ``row``'s slot, which way round (its style), and its lane.

    The candidates of :meth:`_candidates`, in order, the first whose whole
    lane (:meth:`_lane`) keeps r + ``lane_clear`` from every obstacle and
    wall on the map. ``lanes``: styles already given to a traveller this
    cycle. A style is a lane (+1: along row 1's outside, -1: row 2's), and
    two followers in one lane meet head to tail and push each other off
    it, so a pick that would share one is refused (the side waits for the
    next cycle). One exception, ``chase``: lanes taken by a guider of the
    lane's own row that steps out sideways and crosses the leader's front to
    the other row's slot. A second guider bound for this lane's own slot
    (not crossing) may follow it: both run the same way, it starts behind
    the first (the next tail, or the other row's tail backing out behind
    the formation) and stops at the slot before the front the first goes
    round. After an obstacle stranded a row (paper-one-obstacle), both
    slots then fill in one trip instead of two, the re-symmetrising too.
    ``keep``: radio bridges (:meth:`RadioGraph.bridges`), never picked; a
    corridor lane must also keep clear of the guiders standing. When none
    of those lanes is clear, :func:`grid_pick` may route one. With no
    limit on the work: :func:`scan_slot` spreads it over ticks."""
    return scan_slot(rows, est, row, x, y, gamma, smap, g, busy, lanes, push, chase, keep,
                     Budget(1 << 30))[0]


def scan_slot(rows: Rows, est: dict[str, Point],
              row: int, x: float, y: float, gamma: float, smap: StaticMap | None, g: Gains,
              busy: set[str], lanes: set[int] | None, push: Point | None,
              chase: set[int] | None, keep: frozenset[str], budget: Budget, start: int = 0
              ) -> tuple[SlotPick | None, int | None]:
    """:func:`pick_slot` within ``budget``, from its ``start``-th option (a
    candidate and one of :data:`ROUTES`): the pick, and where to go on from
    next tick if the budget ran out first (None: the options were all tried)."""
    used = lanes or set()
    chasing = chase or set()
    need = g.r + g.lane_clear
    body = 2 * g.r + 0.25 * g.eps
    seen: set[tuple[str, int]] = set()
    if not budget.take(CANDIDATES_COST):
        return None, start
    n = -1
    for gid, style in candidates(rows, est, row, x, y, gamma, smap, g, busy, push):
        crosses = style != (1 if row == 1 else -1)
        follows = style in chasing and not crosses
        if (style in used and not follows) or (gid, style) in seen or gid not in est \
                or gid in keep:
            continue
        if crosses and 0 in used:
            continue  # one crossing of the leader's front at a time
        seen.add((gid, style))
        for corridor, shift in ROUTES:
            n += 1
            if n < start:
                continue
            if not budget.take():
                return None, n
            lane = route_lane(rows, est, gid, style, row, x, y, gamma, push, g, corridor,
                              shift * g.r)
            if lane and (smap is None or _lane_ok(rows, est, gid, style, lane, corridor,
                                                  smap, need, body, g)):
                return SlotPick(gid, style, lane), None
    return None, None


def _lane_ok(rows: Rows, est: dict[str, Point], gid: str, style: int, lane: tuple[Point, ...],
             corridor: bool, smap: StaticMap, need: float, body: float, g: Gains) -> bool:
    """Whether ``gid``'s lane keeps clear of the map and, where it must, of the
    guiders standing."""
    p0 = est[gid]
    pts = [p0, *((p0[0] + a, p0[1] + b) for a, b in lane)]
    if not lane_clear(smap, pts, need, 0.5 * g.r):
        return False
    # the corridor runs past guiders stranded in both rows
    if corridor:
        return robots_clear(est, gid, pts, body) and gap_clear(smap, est, rows, style, pts[2],
                                                               pts[3], g, gid)
    # Round the back, the crossing is laid in the leader's frame: where the
    # path bends, the rows' tails stand askew to it, and the crossing may run
    # through the other row (0.6 x 0.45 m boxes on alternating sides, the path
    # 15 deg up: it ran 0.1 m from the centre of that row's tail, sent on in the
    # same cycle and still there; the follower strayed into the corridor for good).
    return gid in rows[0 if style > 0 else 1] or robots_clear(est, gid, pts[:4], body)


def grid_pick(rows: Rows, est: dict[str, Point],
              row: int, x: float, y: float, gamma: float, smap: StaticMap, g: Gains,
              push: Point, keep: frozenset[str], index: int, pending: LaneSearch | None = None,
              work: float = ROUTE_WORK
              ) -> tuple[SlotPick | None, int | None, LaneSearch | None]:
    """A lane routed on the model (:func:`planner.grid_route`) to the point
    beside row ``row``'s slot, outside, for one candidate: the ``index``-th
    that can be sent, in :func:`candidates`' order, with ``work`` of its
    search this tick. Returns the pick, the next candidate's index (None:
    that was the last) and the search when it has yet to end (``pending``
    goes on with it, while that candidate is still the ``index``-th; then
    the next index is ``index`` again).

    The fixed routes of :func:`route_lane` go along a row's outside, round the
    back or up the corridor behind the pusher, in straight legs. Small
    boxes on alternating sides, each 0.3 m from the side walls, close them
    all once the pusher stands beside the second box: its row is stranded
    behind that box with no room over it, the other row's stragglers stand
    behind the first box, and the straight corridor leg runs into the
    guiders that stand where the corridor bends. The team waited there,
    1.1 m short, for ever. The route keeps r + 2 ``lane_clear`` from the
    map (no way through a gap a guider jams in) and a body's width from
    every guider the model has standing, the leader, the pusher and the
    objects between them, and runs down the middle of the passages it
    takes."""
    ids: list[str] = []
    for gid, _ in candidates(rows, est, row, x, y, gamma, smap, g, set(), push):
        if gid not in ids and gid not in keep and gid in est:
            ids.append(gid)
    if not ids:
        return None, None, None
    k = min(index, len(ids) - 1)
    gid = ids[k]
    lane = pending if pending is not None and pending.gid == gid else \
        _lane_search(est, gid, row, x, y, gamma, smap, g, push)
    if not search_on(lane, work):
        return None, k, lane
    nxt = k + 1 if k + 1 < len(ids) else None
    route = lane.search.result
    if route is None:
        return None, nxt, None
    p0 = lane.p0
    return SlotPick(gid, 1 if row == 1 else -1,
                    tuple((px - p0[0], py - p0[1]) for px, py in route)), nxt, None


def _lane_search(est: dict[str, Point], gid: str, row: int, x: float, y: float, gamma: float,
                 smap: StaticMap, g: Gains, push: Point) -> LaneSearch:
    """The search :func:`grid_pick` asks for guider ``gid``: from where it
    stands to beside row ``row``'s slot, round the leader, the pusher, the
    objects' line between them and the other guiders."""
    off = 2 * g.r + g.eps
    width = 2 * g.r + g.s_desired
    goal = frame(x, y, gamma)[2](0.0, row_sign(row) * (off + width))
    return team_lane_search(est, gid, goal, x, y, smap, g, push)


def candidates(rows: Rows, est: dict[str, Point],
               row: int, x: float, y: float, gamma: float, smap: StaticMap | None,
               g: Gains, busy: set[str], push: Point | None = None
               ) -> list[tuple[str, int]]:
    """(guider, style) candidates for row ``row``'s slot, most wanted first.

    ``push``: the pusher's reading; a guider of the row behind the head
    that alone flanks the pusher on the row's side is no stand-in for a
    stranded tail (see below)."""
    own_style = 1 if row == 1 else -1
    other = 2 if row == 1 else 1
    off = 2 * g.r + g.eps
    width = 2 * g.r + g.s_desired
    need = g.r + g.lane_clear
    step = 0.5 * g.r
    out: list[tuple[str, int]] = []

    def tail(k: int) -> str | None:
        ids = [i for i in rows[k - 1] if i not in busy]
        return ids[-1] if ids else None

    # A stranded tail of the other row (its own lane blocked by an obstacle)
    # joins this row now, round the back and this row's outside, while it
    # is still within radio reach (the paper's e-puck run: "the leader
    # ordered the guider robot to locate in the second row").
    t2 = tail(other)
    if t2 is not None and smap is not None:
        other_slot = slot_map(x, y, gamma, other, off)
        lane2 = outside_lane(rows, est, other, width, t2, gamma)
        if not lane_clear(smap, [*lane2, other_slot], need, step):
            out.append((t2, own_style))
    mine = [i for i in rows[row - 1] if i not in busy]
    theirs = [i for i in rows[other - 1] if i not in busy]
    t = mine[-1] if len(mine) >= 2 else None  # never the row's head itself
    t2 = theirs[-1] if len(theirs) >= 3 else None
    # Re-symmetrise (section IV): a row shorter by two or more takes the
    # other row's tail, round the other row's outside and the leader's front.
    if t2 is not None and len(theirs) - len(mine) >= 2:
        out.append((t2, -own_style))
    if t is not None:
        out.append((t, own_style))
        out.append((t, -own_style))
    if t2 is not None:
        out.append((t2, -own_style))
    # The tail stranded behind an obstacle (no lane from it): the rearmost
    # guider of the row that has one, never the head, and never the
    # pusher's only flank on this side: three boxes on alternating sides,
    # the left row stranded behind the second; its last guider past that
    # box stood by the pusher, was sent on to the head, and the pusher
    # stood for good, the next guider 0.504 m off (push_flank 0.5 m).
    # Nor one standing a slot or more ahead of the pusher, beside the
    # objects: it walls them there (three objects, boxes on alternating
    # sides: the first guider past the second box was sent on, the row's
    # side opened for 0.45 m between the box's end and the head, and the
    # middle object squeezed out into it).
    sole = sole_flank(rows[row - 1], est, push, x, y, gamma, row, smap, g) \
        if push is not None and len(mine) > 2 else None
    along = frame(x, y, gamma)[0]
    ap = along(push) if push is not None else math.inf  # inf: nobody is ahead
    for gid in reversed(mine[1:-1]):
        if gid != sole and not (gid in est and along(est[gid]) - ap >= off):
            out.append((gid, own_style))
    if mine:
        out.append((mine[-1], own_style))
    return out

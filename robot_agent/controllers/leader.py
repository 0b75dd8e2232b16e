"""The leader robot's FSM (Fig. 4, Table I, Algorithm 4) and its orders.

States: ``moving-to-the-goal`` and ``stop``.

What the leader knows: the static map (``AgentConfig.static_map``), its own
pose (``SensePacket.pose``), the roster (who is in which row at which rank,
section II-A), its own sensors, and what the radio brings (state gossip). It
keeps a *model* of the formation: the rows as id lists from head to tail, and
where each stopped guider stands, estimated from its own pose only: at t = 0
the prepared formation of the paper's assumptions (heads at p_k^L of eq. (8),
ranks back at 2r + eps), afterwards the reference point at which it ordered
a guider to line up. It never reads another robot's world position.

Side readings (E1L/E2L). A side k is *guarded* when

* a robot stands in its slot: a range-and-bearing reading within
  ``slot_free`` (2r + eps + advance_extra) of p_k^L, or
* an obstacle (anything a side ray sees that no range-and-bearing reading
  explains: an obstacle or a wall) is within s_max on a ray within
  30..130 deg of that side: the obstacle replaces the row (section IV).

* the map says no guider fits in the slot (clearance below r +
  ``lane_clear``): an obstacle just beyond the side rays' reach.
* no guider has a lane into the slot that the map leaves clear (obstacles
  close every way round, as with boxes on alternating sides): the leader
  goes on rather than wait for ever, and fills the side once a lane opens.

E2L (moving -> stop): a side is not guarded. E1L (stop -> moving): both are,
nobody is lining up, and (our guard, not in Table I) the pusher's
range-and-bearing reading is within the object chain's length plus
``lead_wait``: the leader never runs away from the objects it leads.
The leader brakes on a ramp towards the point where a head leaves its slot,
so it stops one slot further on each cycle.

Algorithm 4, in ``stop``: when every live guider is in ``stop`` (gossip) and
nobody is travelling, for each side that is not guarded (so its front-side
s_{+-pi/3} is free, as Alg. 4 asks) it orders a tail to follow in contact;
when a moving guider is within ``lineup_order`` (2r + s_max) of the
reference point it orders lining-up, with the VEDF rotation phi chosen here.

Which tail, which way round (the asymmetric formation of section IV). The
tail of row k goes round the outside of its own row (style +1 for row 1,
-1 for row 2) when the map says that lane, from its estimated position to the
slot, keeps r + ``lane_clear`` from obstacles and walls. When an obstacle
blocks it -- paper-one-obstacle: the box stands in row 1's lane with 0.15 m
below it, so no row-1 guider can pass -- the tail is *stranded*: it takes the
other row's route instead (style of the other row: behind the formation,
along the other row's outside and round the leader's front) and lines up at
p_k^L coming from ahead. While the obstacle guards side k no guider is needed
there, so the stranded row waits, the box replaces it and only the other row
cycles (the asymmetric formation); once the team is past the obstacle the
side is unguarded again and the leader re-symmetrises the formation by
ordering row k's tails round the other side to p_k^L one by one, until the
tail's own lane is clear again. If no route is clear the tail of the other
row is tried, and as a last resort the own route.

The VEDF rotation phi (eq. (8), third element) is chosen, among arriving
towards the leader (gamma +- pi/2, from outside the row), from behind
(gamma) and from ahead (gamma + pi), as the first whose approach lane (the
segment ``approach_lane`` long ending at p_k^L) is clear on the map and from
which the moving guider, as the leader sees it, is behind the point in the
field's frame (so it slides in along its field line without looping round).
Failing both, one from which the guider is behind the point and the segment
from it to the point is clear on the map (a slot just below a slanted
polygon's corner, the guider come round the leader's front).

Faulty guiders (section V-B): every guider gossips its state; an entry not
refreshed for ``dead_after`` is a dead guider, provided the leader still hears
a guider its model puts within radio range of it (for a traveller: anyone).
Cut off from a whole group (running alone between two boxes, beyond its rows'
radio reach), it hears all of the group's entries age together: that is
silence, not deaths, and it orders none of them until they are heard
again. (In ``paper-two-obstacles`` it took all 14 guiders for dead within
0.15 s, running through the gap.) The leader drops a dead guider from its
rows and from the travellers and orders the next tail instead; its body,
still standing, is a wall like any obstacle. A guider taken for dead whose
gossip comes back (it was only out of radio reach, alone behind the
formation) is re-adopted: as its row's tail if it stands, else as a
traveller bound for the row its gossip names.

Rear fill (not in the paper). The pusher gossips which of its sides are
flanked. When it stands with a side free and the model's row on that side
ends ahead of it, cycling at the front would never bring a guider there:
the leader orders the other row's tail (that row longer by two or more) to
a point beside the pusher that the map leaves clear, by a lane round the
back or round the front (:meth:`LeaderController._pick_rear`); the guider
lines up there by itself and joins the row as its tail. If neither lane is
clear, a guider of the other row standing behind the pusher crosses the
empty corridor behind it. While a rear fill is possible there is no E1L,
even with the pusher within ``lead_wait``: moving on would only leave it
further behind. Rear fills are ordered at the path's end too. With no word
from the pusher (nobody relays between it and the rows ahead) the model's
guess of its free side stands in. While no rear fill is possible the leader
may cycle on, but never more than the object chain, ``lead_wait`` and one
row's length ahead of the pusher (E2L then).

A traveller the leader has seen standing still for ``dead_after`` short of
the lining-up reach (its lane ended at a slot the leader has since moved on
from) gets E2G from twice that reach.

Boxes on alternating sides (not in the paper). At the second box the row on
its side is stranded behind it while the first box, on the other side, closes
the way round the back. A stranded guider then runs up the empty corridor
behind the pusher and crosses just behind it to the other row's outside
(``_lane`` with ``corridor``); rear fills may take that corridor too, and their
lanes keep clear of the guiders the model has standing. Failing every way,
the row's rearmost guider ahead of the pusher walks back beside it
(``_fall_back``). A side counted as guarded only for want of a lane never lets
the leader go on so far that nobody is within ``radio_keep`` of its radio
range: it would hear no one and take the whole team for dead.

Stranded guiders of the lane's own row (behind the first box, when the
second strands the other row) run up the corridor too: a corridor lane steps
out behind the part of the lane's row that stands by the pusher, not behind
that row's stranded tail, and may run a little off the corridor's line to
pass guiders standing close to it.

Boxes on alternating sides, close together (not in the paper). Three more
rules, each from a deadlock seen in ``alternating`` (0.9 m between boxes):

* Fill ahead (:meth:`LeaderController._pick_ahead`). Past the first box, the
  row it stranded is fed round the leader's front, a way the second box is
  about to close; the corridor behind the pusher opens only once the pusher
  is past the first box. At the last stop before the front closes, the other
  row's tails fill the slots of that side the leader will reach in between,
  nearest first, each lining up by itself at the slot's map point.
* Wall orders (``radio.wall_order``). Beside the second box the pusher's
  rays (s_max = 0.15 m) may just miss it, 0.16 m off, with no room for a
  guider: it would wait for a flank for ever. The leader, whose map has the
  box there, orders it to count that side as flanked for the box's length.
* Gathers (:meth:`LeaderController._pick_gather`). The row stranded behind
  the second box hangs on the pusher alone (:func:`_hanging`): when it moves
  on, the row is unheard and taken for dead. Before the team goes on (no
  E1L, no wall order), the row's furthest guider runs up the corridor and
  stands across from the row's nearest one, a link the model counts on
  (:data:`_LINK`), kept there while the row would hang without it.

Routed lanes (not in the paper). The lanes above are fixed shapes: a row's
outside, round the back, up the corridor, in straight legs. Where none of
them is clear for any guider (small boxes on alternating sides, 0.3 m from
the walls: the second box's row is stranded behind it with no room over it,
and the corridor bends past guiders standing askew), the leader routes one
on its model (:meth:`LeaderController._grid_pick`, :func:`planner.grid_route`):
A* on a grid that keeps r + 2 ``lane_clear`` from the map and a body's width
from every guider it has standing, from itself, the pusher and the objects
between them, down the middle of the passages, to the slot's outside. A
guider that alone flanks the pusher on its row's side over the pusher's way
to the leader is never sent as a stand-in for a stranded tail
(:meth:`LeaderController._sole_flank`), and a lane round the back keeps clear
of the guiders standing up to the other row's outside (where the path bends
the crossing, laid in the leader's frame, runs askew to the rows).

Row creep (not in the paper; :meth:`LeaderController._pick_creep`). Boxes
on alternating sides, 0.65 m apart: the leader stands beside the second box,
the other side's row is stranded behind the first, and the second closes the
way round the leader's front. No lane reaches the free side's slot, and the
leader may not go on (``alone``: that row's head stands out of its radio
keep); nobody is under way and the pusher stands too (its gossip), holding
with the objects packed against the leader, so nobody comes into the radio
keep and the leader would wait for ever. That row then steps up instead,
one guider at a time from its head back (the head into the slot, each next a slot
behind the one ahead), each step short enough to stay within the radio keep
of the guider behind it, in rounds until the row stands closed up as far as
the pusher; the guiders behind the pusher follow while those ahead of them
are short. Each walks along its own line (the objects bulge towards the
slots' line) and lines up by itself, as a fill ahead does. No E1L while the
row creeps.

Keeping the radio (not in the paper; orders and gossip hop along the rows).
The leader keeps a radio graph of its model (:class:`_Radio`: itself, the
pusher, the guiders where it has them standing, linked within radio range).
It never orders away a guider that alone relays for others
(a *bridge*: a row stretched back past an obstacle hangs on one guider), nor
one without which others would be joined to it only through the pusher or
through links longer than :data:`_LINK` of the range (:func:`_hanging`), and
it does not go on while the pusher's gossip no longer reaches it (no chain of
links joins them), except between two obstacles it senses, where nobody can
walk beside it.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from robot_agent.controllers import planner, radio, vedf
from robot_agent.controllers._common import cached_gains, clamp, detected, sector, wrap
from robot_agent.interfaces import AgentConfig, Command, Payload, SensePacket, StaticMap
from robot_agent.params import Gains

MOVE = "moving-to-the-goal"
STOP_S = "stop"

Point = tuple[float, float]


@dataclass(frozen=True, slots=True)
class Traveller:
    """A guider the leader has ordered to move."""

    id: str
    row: int
    """The row whose slot it will fill."""
    style: int
    phase: str
    """``fic`` or ``line`` (the last order given)."""
    n: int
    """The number of that order."""
    phi: float
    since: int
    """Tick of the first order."""
    lane: tuple[Point, ...] = ()
    """The E1G order's lane (offsets from the guider's estimated position)."""
    rear: bool = False
    """A rear fill: it lines up beside the pusher (ref ``P``) and joins its
    row as the tail."""
    target: Point = (0.0, 0.0)
    """Rear fill: the map point beside the pusher it was sent to."""
    seen: Point | None = None
    """Where the leader last saw it (range and bearing), map frame."""
    still: int = 0
    """Ticks the leader has seen it stand still (at its lane's end, short of
    the lining-up reach because the leader moved on after the order)."""
    ahead: bool = False
    """A fill ahead (with ``rear``: it lines up by itself at ``target``, a
    slot the leader has yet to reach) and joins its row ahead of the head."""


@dataclass(frozen=True, slots=True)
class LeaderState:
    mode: str
    path: tuple[Point, ...]
    """Planned waypoints (empty until the first tick, when the pose is known)."""
    seg: int
    """Current path segment."""
    done: bool
    """Arrived at the path's end: stays in stop."""
    gamma: float
    """Target heading, map frame, rad."""
    rows: tuple[tuple[str, ...], tuple[str, ...]]
    """Rows 1 and 2 as the leader models them, head first."""
    est: tuple[tuple[str, float, float], ...]
    """Estimated map position of each guider in a row (where it stopped)."""
    travellers: tuple[Traveller, ...]
    gossip: radio.Table
    dead: tuple[str, ...]
    next_n: int
    phis: tuple[float, float]
    """Last VEDF rotation per row, map frame."""
    ticks: int
    push_last: tuple[float, float] | None = None
    """Where the pusher was last seen (range and bearing), map frame."""
    pusher_heard: bool = False
    """The pusher's gossip has reached the leader at least once."""
    wall: tuple[int, int, float] | None = None
    """The wall order the pusher has yet to acknowledge: (n, sides, run)."""
    creep: int = 0
    """The row (1, 2) stepping up a slot at a time (row creep), 0 for none."""


@dataclass(frozen=True, slots=True)
class _LSec:
    obst: tuple[tuple[int, ...], tuple[int, ...]]
    """Rays that may see an obstacle guarding row 1's side (right), row 2's (left)."""


_LSECS: dict[tuple[tuple[float, ...], float], _LSec] = {}


def _lsec(angles: Sequence[float], g: Gains) -> _LSec:
    key = (tuple(angles), g.side_sector)
    s = _LSECS.get(key)
    if s is None:
        hi = 0.5 * math.pi + g.side_sector
        lo = math.radians(30)
        s = _LSec(obst=(sector(angles, -hi, -lo), sector(angles, lo, hi)))
        _LSECS[key] = s
    return s


def _row_sign(row: int) -> float:
    """-1 for row 1 (right of the leader), +1 for row 2 (left)."""
    return -1.0 if row == 1 else 1.0


def slot_map(x: float, y: float, gamma: float, row: int, offset: float) -> Point:
    """p_k^L of eq. (8) in the map frame."""
    a = gamma + _row_sign(row) * 0.5 * math.pi
    return (x + offset * math.cos(a), y + offset * math.sin(a))


def side_guards(percept: SensePacket, theta: float, gamma: float, config: AgentConfig,
                g: Gains) -> tuple[tuple[bool, bool], tuple[bool, bool], tuple[float, float],
                                   tuple[bool, bool]]:
    """((guarded 1, guarded 2), (robot in slot 1, 2), (remaining advance 1, 2),
    (obstacle on side 1, 2)).

    The remaining advance is how much further the leader may go before the
    robot in that slot leaves it (inf when no robot is in it)."""
    off = 2 * g.r + g.eps
    r = g.r
    angles = config.robot.sensor_angles
    sec = _lsec(angles, g)
    nb = [(n.distance * math.cos(n.bearing), n.distance * math.sin(n.bearing))
          for n in percept.neighbours if n.id != "P"]
    robot = [False, False]
    rem = [math.inf, math.inf]
    obst = [False, False]
    for k in (0, 1):
        a = gamma - theta + _row_sign(k + 1) * 0.5 * math.pi
        sx, sy = off * math.cos(a), off * math.sin(a)
        fx, fy = math.cos(gamma - theta), math.sin(gamma - theta)
        for px, py in nb:
            d = math.hypot(px - sx, py - sy)
            if d < g.slot_free:
                robot[k] = True
                # how far the leader can still go before this robot is slot_free behind
                along = (px - sx) * fx + (py - sy) * fy
                lat = (px - sx) * -fy + (py - sy) * fx
                ahead = math.sqrt(max(0.0, g.slot_free ** 2 - lat * lat))
                rem[k] = min(rem[k], ahead + along)
        for i in sec.obst[k]:
            rho = percept.ranges[i]
            if rho >= g.s_max:
                continue
            hx = (r + rho) * math.cos(angles[i])
            hy = (r + rho) * math.sin(angles[i])
            if any(math.hypot(hx - px, hy - py) < 1.3 * r for px, py in nb):
                continue
            obst[k] = True
            break
    guard = (robot[0] or obst[0], robot[1] or obst[1])
    return guard, (robot[0], robot[1]), (rem[0], rem[1]), (obst[0], obst[1])


def _behind(est: dict[str, Point], tail: str, gamma: float, off: float) -> Point:
    """One slot (``off``) behind ``tail``'s estimated position along gamma."""
    tx, ty = est[tail]
    return (tx - off * math.cos(gamma), ty - off * math.sin(gamma))


def _no_guider_fits(smap: StaticMap, p: Point, g: Gains) -> bool:
    """The map leaves a guider standing at ``p`` less than ``lane_clear``
    (clearance below r + lane_clear): the leader's test for a slot that is
    the obstacle's, and for a pusher's side an obstacle walls."""
    return planner.clearance(smap, p[0], p[1]) < g.r + g.lane_clear


def _lane_clear(smap: StaticMap, pts: Sequence[Point], need: float, step: float) -> bool:
    for i in range(len(pts) - 1):
        if not planner.segment_clear(smap, pts[i], pts[i + 1], step, need):
            return False
    return True


def _frame(x: float, y: float, gamma: float
           ) -> tuple[Callable[[Point], float], Callable[[Point], float],
                      Callable[[float, float], Point]]:
    """The frame at (x, y) heading gamma: a point's distance along gamma, its
    lateral offset (positive to the left), and the point at (along, lateral)."""
    ux, uy = math.cos(gamma), math.sin(gamma)
    nx, ny = -uy, ux

    def along(p: Point) -> float:
        return (p[0] - x) * ux + (p[1] - y) * uy

    def lateral(p: Point) -> float:
        return (p[0] - x) * nx + (p[1] - y) * ny

    def pt(a: float, lat: float) -> Point:
        return (x + a * ux + lat * nx, y + a * uy + lat * ny)

    return along, lateral, pt


def _robots_clear(est: dict[str, Point], skip: str, pts: Sequence[Point], need: float) -> bool:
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
_ROUTES = ((False, 0.0), (True, 0.0), (True, 0.5), (True, 1.0), (True, -0.5))

#: A radio link the model counts on, as a fraction of the reach: its guider
#: positions are a few cm off (rows 2r + eps = 0.25 m apart across the corridor
#: stand 0.5 m apart, within 0.54 m of 0.6).
_LINK = 0.9

#: How far ahead (m) a wall order's run is looked for on the map.
_WALL_LOOK = 4.0

#: How many slots ahead a fill ahead looks (:meth:`LeaderController._pick_ahead`).
_AHEAD_MAX = 5

#: The path's sharpest turn at its start and between its lead-in legs (see
#: :meth:`LeaderController._plan`), and the most lead-in legs.
_TURN_MAX = math.radians(25.0)
_LEAD_MAX = 6


@dataclass(frozen=True, slots=True)
class _Radio:
    """The model's radio graph: the leader (node 0), the pusher (node 1, when
    seen) and where the model has each guider standing, linked when closer
    than the reach."""

    ids: tuple[str, ...]
    adj: tuple[tuple[int, ...], ...]

    @staticmethod
    def build(rows: tuple[tuple[str, ...], tuple[str, ...]], est: dict[str, Point],
              leader: Point, push: Point | None, reach: float,
              lead_reach: float | None = None) -> _Radio:
        """``lead_reach``: the leader's own links' reach, if not ``reach``."""
        ids, pos = ["L"], [leader]
        if push is not None:
            ids.append("P")
            pos.append(push)
        for i in (i for r in rows for i in r if i in est):
            ids.append(i)
            pos.append(est[i])
        n = len(ids)
        lr = reach if lead_reach is None else lead_reach
        adj = tuple(tuple(b for b in range(n) if b != a and math.hypot(
            pos[a][0] - pos[b][0], pos[a][1] - pos[b][1]) < (lr if 0 in (a, b) else reach))
            for a in range(n))
        return _Radio(tuple(ids), adj)

    def _spread(self, a: int, seen: set[int]) -> None:
        seen.add(a)
        todo = [a]
        while todo:
            for b in self.adj[todo.pop()]:
                if b not in seen:
                    seen.add(b)
                    todo.append(b)

    def reach(self, skip: str | None = None) -> frozenset[str]:
        """The ids the leader's node is joined to (without ``skip``'s node)."""
        seen: set[int] = set()
        if skip is not None and skip in self.ids:
            seen.add(self.ids.index(skip))
        self._spread(0, seen)
        return frozenset(self.ids[a] for a in seen) - {skip}

    def pieces(self, skip: int = -1) -> int:
        seen = {skip}
        count = 0
        for a in range(len(self.ids)):
            if a not in seen:
                count += 1
                self._spread(a, seen)
        return count

    def bridges(self) -> frozenset[str]:
        """The standing guiders whose leaving would split the graph into more
        pieces: ordering one away would leave the guiders it alone relays for
        unheard, taken for dead. Pieces, not the leader's own: the model is a
        few cm off, and a group it puts just out of the leader's reach may
        still be heard."""
        whole = self.pieces()
        return frozenset(self.ids[a] for a in range(len(self.ids))
                         if self.ids[a] not in ("L", "P") and self.adj[a]
                         and self.pieces(a) > whole)


def _hanging(rows: tuple[tuple[str, ...], tuple[str, ...]], est: dict[str, Point],
             leader: Point, push: Point | None, config: AgentConfig,
             without: str | None = None) -> frozenset[str]:
    """Standing guiders the model's radio joins to the leader only through
    the pusher or links longer than :data:`_LINK` of the reach: a row
    stranded behind an obstacle the pusher is passing. When the pusher moves
    on, or the model is a few cm off, they are unheard and taken for dead.
    ``without``: as if that guider had left."""
    full, strict = _graphs(rows, est, leader, push, config)
    return full.reach(without) - strict.reach(without) - {"L", "P"}


def _graphs(rows: tuple[tuple[str, ...], tuple[str, ...]], est: dict[str, Point],
            leader: Point, push: Point | None, config: AgentConfig) -> tuple[_Radio, _Radio]:
    """The model's radio graph at the full reach, and the one of links it
    counts on (:data:`_LINK`, no pusher; the leader's own links at the full
    reach: it knows where it stands)."""
    reach = config.robot.comm_range
    return (_Radio.build(rows, est, leader, push, reach),
            _Radio.build(rows, est, leader, None, _LINK * reach, reach))


def _hang_keep(full: _Radio, strict: _Radio,
               rows: tuple[tuple[str, ...], tuple[str, ...]]) -> frozenset[str]:
    """The standing guiders without which others would hang (:func:`_hanging`),
    from the two graphs of :func:`_graphs`."""
    now = full.reach() - strict.reach()
    return frozenset(i for r in rows for i in r
                     if full.reach(i) - strict.reach(i) - now - {"L", "P", i})


def _corridor_entry(own: Sequence[str], est: dict[str, Point], gid: str, gamma: float,
                    row: int, off: float) -> Point:
    """Where ``gid``, standing in row ``row`` (its guiders ``own``), steps into
    the corridor: one slot inwards, square to the line to its nearest row-mate
    (the path may bend between the guider and the leader, so gamma is not
    the corridor's axis there)."""
    p0 = est[gid]
    mates = [i for i in own if i in est and i != gid]
    nxt = min(mates, key=lambda i: math.hypot(est[i][0] - p0[0], est[i][1] - p0[1]),
              default=None)
    h = gamma if nxt is None else math.atan2(est[nxt][1] - p0[1], est[nxt][0] - p0[0])
    if math.cos(h - gamma) < 0:
        h += math.pi
    si = -_row_sign(row)  # from the guider's row towards the corridor
    return (p0[0] + off * math.cos(h + si * 0.5 * math.pi),
            p0[1] + off * math.sin(h + si * 0.5 * math.pi))


def _outside_lane(rows: tuple[tuple[str, ...], tuple[str, ...]], est: dict[str, Point],
                  row: int, width: float, start_from: str | None, gamma: float
                  ) -> list[Point]:
    """The lane a follower takes along the outside of ``row``, tail to head.

    Positions offset outwards by ``width`` from the estimated guider positions,
    rearmost first by where they stand along gamma (a rear fill joins its row
    as the tail in the list, but may stand ahead of guiders stranded behind an
    obstacle); from ``start_from`` on, only those not behind it."""
    ux, uy = math.cos(gamma), math.sin(gamma)
    ids = sorted((i for i in rows[row - 1] if i in est),
                 key=lambda i: est[i][0] * ux + est[i][1] * uy)
    if start_from is not None and start_from in ids:
        a0 = est[start_from][0] * ux + est[start_from][1] * uy
        ids = [start_from] + [i for i in ids if i != start_from
                              and est[i][0] * ux + est[i][1] * uy >= a0]
    pts: list[Point] = []
    sgn = _row_sign(row)
    for j, gid in enumerate(ids):
        x, y = est[gid]
        if j + 1 < len(ids):
            nx, ny = est[ids[j + 1]]
            h = math.atan2(ny - y, nx - x) if math.hypot(nx - x, ny - y) > 1e-6 else gamma
        else:
            h = gamma
        a = h + sgn * 0.5 * math.pi
        pts.append((x + width * math.cos(a), y + width * math.sin(a)))
    return pts


@functools.lru_cache(maxsize=256)
def _routed(smap: StaticMap, start: Point, goal: Point,
            discs: tuple[tuple[float, float, float], ...], need: float, prefer: float,
            escape: float, cell: float) -> tuple[Point, ...] | None:
    """:func:`planner.grid_route`, remembered: a standing leader asks the same
    question every tick until somebody moves."""
    return planner.grid_route(smap, start, goal, discs, need, prefer, escape, cell)


class LeaderController:
    def initial_state(self, config: AgentConfig) -> LeaderState:
        rows: list[list[tuple[int, str]]] = [[], []]
        for m in config.team:
            if m.role == "guider" and m.row in (1, 2):
                rows[m.row - 1].append((m.rank, m.id))
        r1 = tuple(i for _, i in sorted(rows[0]))
        r2 = tuple(i for _, i in sorted(rows[1]))
        table = tuple(sorted((m.id, 0, m.row, -1, 0) for m in config.team if m.role == "guider"))
        return LeaderState(
            mode=STOP_S, path=(), seg=0, done=False, gamma=0.0, rows=(r1, r2), est=(),
            travellers=(), gossip=table, dead=(), next_n=0, phis=(0.0, 0.0), ticks=0,
        )

    def state_name(self, state: LeaderState) -> str:
        return state.mode

    # ------------------------------------------------------------------ planning
    def _plan(self, s: LeaderState, x: float, y: float, th: float, config: AgentConfig,
              g: Gains) -> LeaderState:
        smap = config.static_map
        off = 2 * g.r + g.eps
        est: list[tuple[str, float, float]] = []
        spacing = off
        for m in config.team:
            if m.role != "guider":
                continue
            hx, hy = slot_map(x, y, th, m.row, off)
            est.append((m.id, hx - m.rank * spacing * math.cos(th),
                        hy - m.rank * spacing * math.sin(th)))
        if smap is None:
            return replace(s, path=((x, y), (x + math.cos(th), y + math.sin(th))), gamma=th,
                           est=tuple(sorted(est)))
        big = max(g.r, g.object_max)
        # the leader stops where the chain of objects behind it is centred on the goal
        offs = []
        acc = g.r
        for i, ro in enumerate(config.object_radii):
            acc += (g.eps / 2 if i == 0 else g.eps / 2) + ro
            offs.append(acc)
            acc += ro
        final_offset = sum(offs) / len(offs) if offs else 0.0
        # an obstacle in a row's lane but beyond the pusher's side rays from the
        # path: run next to it, so that it walls the corridor where it is sensed.
        # A chain of three objects only bends towards one that takes half a
        # guider or more of the slot (its face within 2r + eps + r/2 of the
        # path): bent 0.15 m or more towards a face farther out (0.31-0.35 m
        # off the axis), its rear object was left behind past the obstacle's
        # end; not bent, those layouts went through (README, "Random layouts").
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
        # turns by at most _TURN_MAX a chain's length at a time.
        chain = 2 * g.r + g.eps + sum(2 * o for o in config.object_radii)
        # Past an obstacle the path ran next to, a chain of three objects
        # (0.92 m from the leader to the pusher) ramps back over its own
        # length, not the 0.5 m lead-in: bent across the obstacle's end by a
        # short ramp, its rear object rode out into the pocket beyond it.
        # Two objects keep the short ramp (README, "Running next to obstacles").
        ramp = 2 * (2 * g.r + g.eps)
        tail = max(ramp, g.chain) if three else None
        lead: list[Point] = []
        at, h = (x, y), th
        while True:
            path = planner.plan(smap, at, clear, g.plan_wall, clear, final_offset, band,
                                ramp, near, tail)
            if len(path) < 2 or len(lead) == _LEAD_MAX:
                break
            turn = wrap(math.atan2(path[1][1] - path[0][1], path[1][0] - path[0][0]) - h)
            if abs(turn) <= _TURN_MAX:
                break
            h = wrap(h + math.copysign(_TURN_MAX, turn))
            q = (at[0] + chain * math.cos(h), at[1] + chain * math.sin(h))
            if planner.segment_clearance(smap, at, q, 0.5 * g.r) < clear:
                break
            lead.append(at)
            at = q
        path = (*lead, *path)
        gamma = math.atan2(path[1][1] - path[0][1], path[1][0] - path[0][0]) \
            if len(path) > 1 else th
        return replace(s, path=path, seg=0, gamma=gamma, est=tuple(sorted(est)))

    # ------------------------------------------------------------------ step
    def step(self, state: LeaderState, percept: SensePacket, config: AgentConfig
             ) -> tuple[LeaderState, Command, Sequence[Payload]]:
        g = cached_gains(config)
        percept = detected(percept, g)
        pose = percept.pose
        if pose is None:  # no localisation: stand still, say so
            return state, Command(0.0, 0.0), [self._beacon(state)]
        x, y, th = pose.x, pose.y, pose.theta
        s = state
        if not s.path:
            s = self._plan(s, x, y, th, config, g)
        tick = percept.tick
        table = radio.merge_gossip(s.gossip, percept.inbox, None, g.dead_ticks)
        # --- faulty guiders (section V-B)
        dead = list(s.dead)
        sent = {t.id for t in s.travellers}
        silent = [e[0] for e in table
                  if e[4] > (g.dead_ticks_moving if e[0] in sent else g.dead_ticks)
                  and e[0] not in dead and e[0] != radio.PUSHER]
        if silent:  # who still hears whom: only worked out when someone is silent
            witnessed = self._witnessed(table, s, sent, config.robot.comm_range, g)
            dead.extend(i for i in silent if witnessed(i))
        # A guider taken for dead that is heard of again was only out of radio
        # reach (behind the formation, alone): it is re-adopted, as the tail
        # of the row its gossip names when it stands, else as a traveller.
        revived = [e for e in table if e[0] in dead and e[4] <= g.dead_ticks // 2]
        dead = [i for i in dead if all(e[0] != i for e in revived)]
        dead_t = tuple(sorted(dead))
        # unheard but not taken for dead (cut off with a group): no orders
        unheard = {e[0] for e in table if e[4] > g.dead_ticks and e[0] not in sent
                   and e[0] not in dead_t and e[0] != radio.PUSHER}
        rows = (tuple(i for i in s.rows[0] if i not in dead_t),
                tuple(i for i in s.rows[1] if i not in dead_t))
        est = {i: (px, py) for i, px, py in s.est}
        travellers = [t for t in s.travellers if t.id not in dead_t]
        off = 2 * g.r + g.eps
        for rv in revived:
            k = 0 if rv[2] == 1 else 1
            if any(t.id == rv[0] for t in travellers) or rv[0] in rows[k] or rv[0] in rows[1 - k]:
                continue
            if rv[1] == radio.CODES["stop"]:
                if rows[k] and rows[k][-1] in est:
                    est[rv[0]] = _behind(est, rows[k][-1], s.gamma, off)
                else:
                    est[rv[0]] = slot_map(x, y, s.gamma, k + 1, off)
                mine = (*rows[k], rv[0])
                rows = (mine, rows[1]) if k == 0 else (rows[0], mine)
            else:
                phase = "line" if rv[1] == radio.CODES["lining-up"] else "fic"
                travellers.append(Traveller(rv[0], k + 1, 1 if k == 0 else -1, phase, rv[3],
                                            s.phis[k], tick))
        # --- travellers that have lined up become heads
        still: list[Traveller] = []
        for t in travellers:
            e = radio.entry(table, t.id)
            if e is not None and e[3] >= t.n and e[1] == radio.CODES["stop"]:
                # done: a lined-up head, a rear fill, or a re-adopted guider that
                # stopped by itself (its end of the row unknown: the tail)
                k = t.row - 1
                others = tuple(i for i in rows[1 - k] if i != t.id)
                if t.ahead:
                    # in the row by where it stands: ahead of the heads it passed
                    est[t.id] = t.target
                    along_g = _frame(0.0, 0.0, s.gamma)[0]
                    rest = [i for i in rows[k] if i != t.id]
                    at = next((n for n, i in enumerate(rest)
                               if i in est and along_g(est[i]) < along_g(t.target)), len(rest))
                    mine = (*rest[:at], t.id, *rest[at:])
                elif t.phase != "line":
                    mine = tuple(i for i in rows[k] if i != t.id)
                    if t.rear:
                        est[t.id] = t.target
                    elif mine and mine[-1] in est:
                        est[t.id] = _behind(est, mine[-1], s.gamma, off)
                    mine = mine + (t.id,)
                else:
                    mine = (t.id,) + tuple(i for i in rows[k] if i != t.id)
                    est[t.id] = slot_map(x, y, s.gamma, t.row, off)
                rows = (mine, others) if k == 0 else (others, mine)
            else:
                still.append(t)
        travellers = still
        # --- path following and gamma
        path = s.path
        seg, _, _, remaining = planner.project(path, x, y, s.seg)
        done = s.done or remaining < g.lead_arrive
        gamma = s.gamma
        if s.mode == MOVE:
            seg_h = math.atan2(path[seg + 1][1] - path[seg][1], path[seg + 1][0] - path[seg][0])
            gamma = seg_h
        guard, robot_in, rem, obst = side_guards(percept, th, gamma, config, g)
        push: Point | None = None  # the pusher's range-and-bearing reading, map frame
        for nb in percept.neighbours:
            if nb.id == "P":
                push = (x + nb.distance * math.cos(th + nb.bearing),
                        y + nb.distance * math.sin(th + nb.bearing))
        push_last = push if push is not None else s.push_last
        # The model's radio graphs (:func:`_graphs`), built once a tick and
        # only on a tick that needs them.
        graphs: list[tuple[_Radio, _Radio]] = []

        def model_radio() -> tuple[_Radio, _Radio]:
            if not graphs:
                graphs.append(_graphs(rows, est, (x, y), push_last, config))
            return graphs[0]

        # Radio bridges (never ordered away), worked out only on a tick that
        # picks a guider; at the radio's full range: at less, the model sees
        # false bridges (paper-one-obstacle took 28 s longer with 0.85 of it).
        bridges: list[frozenset[str]] = []

        def keep() -> frozenset[str]:
            if not bridges:
                full, strict = model_radio()
                # and a guider without which others would hang on the pusher
                # or on a weak link (a gather's guider among them: it stays)
                bridges.append(full.bridges() | _hang_keep(full, strict, rows))
            return bridges[0]

        sensed_obst = obst
        nolane = [False, False]
        # the first pick for each side (no guider busy yet), kept for Alg. 4
        # below, which would make the same call again this tick
        first_pick: list[tuple[str, int, tuple[Point, ...]] | None] = [None, None]
        if config.static_map is not None:
            # A slot the map says no guider fits in is the obstacle's: it guards
            # that side even where it lies beyond the side rays' reach.
            gl, ol = list(guard), list(obst)
            for k in (0, 1):
                if _no_guider_fits(config.static_map,
                                   slot_map(x, y, gamma, k + 1, 2 * g.r + g.eps), g):
                    gl[k] = ol[k] = True
                elif not gl[k]:
                    first_pick[k] = self._pick(rows, est, k + 1, x, y, gamma,
                                               config.static_map, g, set(unheard), None,
                                               push_last, None, keep(), True)
                    if first_pick[k] is None:
                        # No guider has a clear lane into the slot: obstacles close
                        # every way (a slanted face beside it, a box at the leader's
                        # front and another behind). Waiting would wait for ever; the
                        # side counts as the obstacles' until the leader has moved on
                        # far enough for a lane to open.
                        gl[k] = ol[k] = nolane[k] = True
            guard, obst = (gl[0], gl[1]), (ol[0], ol[1])
        mode = s.mode
        if mode == MOVE and (done or not (guard[0] and guard[1])):
            # E2L (or arrived). Resynchronise the rows: if the other side's head
            # is about to leave its slot too, creep on until it has, so both
            # tails go together (as at 26 s in the paper's Fig. 5).
            k = 0 if guard[0] else 1  # the guarded side, if any
            if done or not (guard[0] or guard[1]) or not robot_in[k] \
                    or rem[k] > g.resync * g.advance or obst[k]:
                mode = STOP_S
        # The pusher's own word on its flanks (gossip), when fresh: rows 1, 2.
        rep = radio.entry(table, radio.PUSHER)
        p_flank: tuple[bool, bool] | None = None
        if rep is not None and rep[4] <= g.dead_ticks:
            p_flank = (bool(rep[2] & radio.FLANK_RIGHT), bool(rep[2] & radio.FLANK_LEFT))
        # The side a rear fill should go to: the pusher stands, unflanked there.
        want_rear: int | None = None
        if p_flank is not None and rep is not None and rep[1] == radio.CODES["stop"] \
                and not (p_flank[0] and p_flank[1]) and push_last is not None:
            want_rear = 0 if not p_flank[0] else 1
            if not p_flank[0] and not p_flank[1] and len(rows[1]) < len(rows[0]):
                want_rear = 1
        elif p_flank is None and push_last is not None \
                and not self._pusher_near(percept, g):
            # no word from the pusher (nobody relays between it and the rows
            # ahead): the model's guess of its free side
            want_rear = self._model_free_side(rows, est, push_last, gamma, config, g)
        rear_busy = any(t.rear for t in travellers)
        if mode == MOVE and push_last is not None and \
                math.hypot(x - push_last[0], y - push_last[1]) > self._reach(rows, g):
            mode = STOP_S  # never run away from the objects it leads
        # A side counted as the obstacles' only because no lane reaches it lets
        # the leader go on alone; it never goes on so far that nobody is left
        # within radio reach (it would hear no one, order no one, and take the
        # whole team for dead). Between two real obstacles it may: nobody can
        # walk beside it there.
        alone = (nolane[0] or nolane[1]) and not any(
            n.distance < g.radio_keep * config.robot.comm_range for n in percept.neighbours)
        # Nor once the pusher's gossip no longer reaches it: no chain of radio
        # links joins them, and the guiders beside it are all it still hears.
        p_heard = rep[4] <= g.dead_ticks // 2 if rep is not None else not s.pusher_heard
        alone = alone or not (sensed_obst[0] and sensed_obst[1] or p_heard)
        if mode == MOVE and alone:
            mode = STOP_S
        rear_pick = None
        if mode == STOP_S and want_rear is not None and push_last is not None \
                and not rear_busy:
            rear_pick = self._pick_rear(rows, est, want_rear, push_last, x, y, gamma,
                                        config.static_map, g, keep())
            if rear_pick is not None and rear_pick[0] in unheard:
                rear_pick = None
        ahead_pick = None
        if mode == STOP_S and not done and guard[0] and guard[1] and not alone \
                and not rear_busy and rear_pick is None and push_last is not None \
                and config.static_map is not None:
            ahead_pick = self._pick_ahead(rows, est, path, seg, x, y, gamma, push_last,
                                          config.static_map, g, keep)
            if ahead_pick is not None and ahead_pick[0] in unheard:
                ahead_pick = None
        gather = None
        if mode == STOP_S and not done and guard[0] and guard[1] and not alone \
                and not rear_busy and rear_pick is None and ahead_pick is None \
                and push_last is not None and config.static_map is not None:
            full, strict = model_radio()
            hang = full.reach() - strict.reach() - {"L", "P"}
            if hang:
                gather = self._pick_gather(rows, est, hang, push_last, x, y, gamma,
                                           config.static_map, g, config.robot.comm_range)
                if gather is not None and gather[0] in unheard:
                    gather = None
        # Row creep: held by ``alone`` with a side no lane reaches, the row of
        # that side steps up, its head into the slot, then each guider behind
        # it a slot, until the part beside the objects is closed up again.
        alive_guiders = [a for a in table if a[0] not in dead_t and a[0] != radio.PUSHER]
        all_stop = all(a[1] == radio.CODES["stop"] for a in alive_guiders)
        creep = s.creep
        creep_pick = None
        if mode == STOP_S and not done and rear_pick is None and ahead_pick is None \
                and gather is None and push_last is not None \
                and config.static_map is not None:
            # held for good: nothing under way, and the pusher stands (it holds,
            # the objects packed against the leader), so it will not come into
            # the radio keep
            held = alone and not travellers and all_stop \
                and rep is not None and rep[4] <= g.dead_ticks \
                and rep[1] == radio.CODES["stop"] and self._pusher_near(percept, g)
            ks = [creep - 1] if creep else [k for k in (0, 1) if held and nolane[k]]
            for k in ks:
                creep_pick = self._pick_creep(rows, est, k, x, y, gamma, push_last,
                                              config.static_map, g, unheard,
                                              g.radio_keep * config.robot.comm_range)
                if creep_pick is not None:
                    creep = k + 1
                    break
            if creep_pick is None and not any(t.ahead for t in travellers):
                creep = 0
        if mode == STOP_S and not done and guard[0] and guard[1] and not alone \
                and not any(t.phase == "line" for t in travellers) and not rear_busy \
                and rear_pick is None and ahead_pick is None and gather is None \
                and not creep \
                and (self._pusher_near(percept, g)
                     or self._pusher_unflanked(rows, est, push_last, x, y, gamma, config, g)):
            mode = MOVE  # E1L
        # --- Algorithm 4 (orders), only in stop
        next_n = s.next_n
        # Wall orders: a side the pusher finds free (it stands) that an
        # obstacle on the map walls, just beyond its rays' reach
        wall = s.wall
        if wall is not None and rep is not None and rep[3] >= wall[0]:
            wall = None
        if wall is None and gather is None and p_flank is not None and rep is not None \
                and rep[1] == radio.CODES["stop"] and push_last is not None \
                and config.static_map is not None:
            sides, run = 0, math.inf
            for k in (0, 1):
                d = 0.0 if p_flank[k] else self._walled_run(config.static_map, push_last,
                                                               gamma, k, config, g)
                if d > 0.0:
                    sides |= radio.FLANK_RIGHT if k == 0 else radio.FLANK_LEFT
                    run = min(run, d)
            if sides:
                wall = (next_n, sides, run)
                next_n += 1
        phis = list(s.phis)
        smap = config.static_map
        if mode == STOP_S and not travellers and all_stop and rear_pick is not None \
                and want_rear is not None and (done or (guard[0] and guard[1])):
            # a rear fill; at the path's end too, with the objects still short
            # of the goal: the pusher may still need a guider beside it
            gid, style, lane, tgt = rear_pick
            from_behind = style == (1 if want_rear == 0 else -1)
            travellers.append(Traveller(gid, want_rear + 1, style, "fic", next_n,
                                        wrap(gamma if from_behind else gamma + math.pi), tick,
                                        lane, True, tgt))
            next_n += 1
        if mode == STOP_S and not travellers and all_stop and gather is not None:
            gid, k, style, lane, tgt = gather
            travellers.append(Traveller(gid, k + 1, style, "fic", next_n, gamma, tick, lane,
                                        True, tgt))
            next_n += 1
        if mode == STOP_S and not travellers and all_stop and ahead_pick is not None:
            gid, k, style, lane, tgt, phi = ahead_pick
            travellers.append(Traveller(gid, k + 1, style, "fic", next_n, phi, tick, lane,
                                        True, tgt, ahead=True))
            next_n += 1
        if mode == STOP_S and not travellers and all_stop and creep_pick is not None:
            gid, k, style, lane, tgt, phi = creep_pick
            travellers.append(Traveller(gid, k + 1, style, "fic", next_n, phi, tick, lane,
                                        True, tgt, ahead=True))
            next_n += 1
        if mode == STOP_S and not done:
            if not travellers and all_stop:
                busy: set[str] = set(unheard)
                lanes: set[int] = set()
                chase: set[int] = set()
                for k in (0, 1):
                    if guard[k]:
                        continue
                    pick = first_pick[k]
                    if pick is None or busy - unheard or lanes or chase:
                        pick = self._pick(rows, est, k + 1, x, y, gamma, smap, g, busy, lanes,
                                          push_last, chase, keep(), True)
                    if pick is None:
                        continue
                    gid, style, lane = pick
                    busy.add(gid)
                    lanes.add(style)
                    if style != (1 if k == 0 else -1):
                        lanes.add(0)
                        if gid in rows[0 if style > 0 else 1]:
                            chase.add(style)
                    travellers.append(Traveller(gid, k + 1, style, "fic", next_n, phis[k], tick,
                                                lane))
                    next_n += 1
            # lining-up orders for moving guiders near their reference point
            nbrs = {n.id: n for n in percept.neighbours}
            upd: list[Traveller] = []
            for t in travellers:
                n = nbrs.get(t.id)
                if t.phase == "fic" and n is not None and not t.rear:
                    px = x + n.distance * math.cos(th + n.bearing)
                    py = y + n.distance * math.sin(th + n.bearing)
                    sx, sy = slot_map(x, y, gamma, t.row, off)
                    moved = t.seen is None or math.hypot(px - t.seen[0], py - t.seen[1]) \
                        > 0.05 * g.r
                    t = replace(t, seen=(px, py), still=0 if moved else t.still + 1)
                    reach = g.lineup_order
                    if t.still > g.dead_ticks:
                        # holding at the end of a lane planned before the leader
                        # moved on: the field brings it in from a little further
                        reach = 2.0 * g.lineup_order
                    if math.hypot(px - sx, py - sy) < reach:
                        phi = self._choose_phi(smap, sx, sy, px, py, gamma, t.row, g)
                        phis[t.row - 1] = phi
                        t = replace(t, phase="line", n=next_n, phi=phi)
                        next_n += 1
                upd.append(t)
            travellers = upd
        # --- motion
        if mode == MOVE:
            cmd = self._drive(path, seg, x, y, th, percept.v, remaining, rem, robot_in, g)
        else:
            cmd = Command(0.0, 0.0)
        # --- outbox: beacon + unacknowledged orders
        out: list[Payload] = []
        orders: list[Payload] = []
        for t in travellers:
            e = radio.entry(table, t.id)
            if e is not None and e[3] >= t.n:
                continue
            goal = None
            if t.rear and t.id in est:
                goal = (t.target[0] - est[t.id][0], t.target[1] - est[t.id][1])
            orders.append(radio.order(t.id, t.n, t.phase, t.row, t.style, gamma, t.phi,
                                      t.lane if t.phase == "fic" else (),
                                      "P" if t.rear and not t.ahead else "L", t.rear, goal))
        new = replace(
            s, mode=mode, seg=seg, done=done, gamma=gamma, rows=rows,
            est=tuple(sorted((i, p[0], p[1]) for i, p in est.items())),
            travellers=tuple(travellers), gossip=table, dead=dead_t, next_n=next_n,
            phis=(phis[0], phis[1]), ticks=s.ticks + 1 if mode == s.mode else 0,
            push_last=push_last, pusher_heard=s.pusher_heard or rep is not None, wall=wall,
            creep=creep,
        )
        out.append(self._beacon(new))
        out.extend(orders)
        if wall is not None:
            out.append(radio.wall_order(*wall))
        return new, cmd, out

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _witnessed(table: radio.Table, s: LeaderState, sent: set[str], reach: float,
                   g: Gains) -> Callable[[str], bool]:
        """Whether the silence of guider ``i`` may be told a death (section
        V-B): for a guider standing in a row, while one the model puts within
        radio ``reach`` of it (a guider standing in a row, or the pusher) is
        heard; for a traveller, while anyone is. Cut off from a whole group
        (it ran ahead of its rows, or the guider that linked them left), the
        leader hears the group's entries age together, the farther ones
        first: that is silence, not a dozen deaths (``paper-two-obstacles``:
        all 14 in 0.15 s, the leader alone in the gap between the boxes)."""
        fresh = {e[0] for e in table if e[4] <= g.dead_ticks // 4}
        at = {i: (px, py) for i, px, py in s.est if i not in sent}
        if s.push_last is not None:
            at[radio.PUSHER] = s.push_last

        def witnessed(i: str) -> bool:
            if i in sent or i not in at:
                return bool(fresh)
            p = at[i]
            return any(j != i and j in at
                       and math.hypot(at[j][0] - p[0], at[j][1] - p[1]) <= reach
                       for j in fresh)
        return witnessed

    @staticmethod
    def _pusher_near(percept: SensePacket, g: Gains) -> bool:
        """The pusher (range and bearing) is within the object chain plus ``lead_wait``."""
        for n in percept.neighbours:
            if n.id == "P":
                return n.distance <= g.chain + g.lead_wait
        return False

    @staticmethod
    def _reach(rows: tuple[tuple[str, ...], tuple[str, ...]], g: Gains) -> float:
        """How far ahead of the pusher the leader may ever get: the object chain
        plus ``lead_wait`` plus one full row."""
        n_row = max(len(rows[0]), len(rows[1]), 1)
        return g.chain + g.lead_wait + n_row * (2 * g.r + g.eps)

    @staticmethod
    def _pusher_unflanked(rows: tuple[tuple[str, ...], tuple[str, ...]], est: dict[str, Point],
                          push: Point | None, x: float, y: float, gamma: float,
                          config: AgentConfig, g: Gains) -> bool:
        """The model says the pusher cannot push: on one of its sides no guider of
        that row stands within ``push_flank`` and the map has no obstacle there.

        Then waiting for it (E1L's pusher guard) would wait for ever: a row that
        ends ahead of the pusher only grows back towards it by the cycles at the
        front. The leader then goes on cycling, up to the object chain plus a
        full row's length ahead of the pusher (it never runs away further)."""
        if push is None:
            return False
        if math.hypot(x - push[0], y - push[1]) > LeaderController._reach(rows, g):
            return False
        return LeaderController._model_free_side(rows, est, push, gamma, config, g) is not None

    @staticmethod
    def _walled_run(smap: StaticMap, push: Point, gamma: float, k: int, config: AgentConfig,
                    g: Gains) -> float:
        """How far along gamma from ``push`` an obstacle on the map walls the
        pusher's side k (0: right): the gap between the pusher's side and it
        is narrower than any object and than a guider, or the point a slot
        out (2r + eps, where a guider would stand) keeps less than r +
        ``lane_clear`` from it, as the leader's own slot test has it (no
        guider fits there: a box 0.35 m off the path, beyond the pusher's
        rays, left the pusher waiting beside it for ever); from where the
        pusher stands or from up to one slot ahead of it (the objects it
        pushes are beside the obstacle already: before a triangle's apex the
        pusher's side had 0.22 m, too narrow for a guider's lane and beyond
        its rays, and the wall began 0.1 m on); 0 if it is not walled there."""
        sk = _row_sign(k + 1)
        gap = min([2 * g.r, *(2 * o for o in config.object_radii)])
        step = 0.5 * g.r
        ux, uy = math.cos(gamma), math.sin(gamma)
        nx, ny = sk * -uy, sk * ux
        slot = 2 * g.r + g.eps

        def walled(d: float) -> bool:
            px, py = push[0] + d * ux + g.r * nx, push[1] + d * uy + g.r * ny
            if planner.clearance(smap, px, py) < gap:
                return True
            return _no_guider_fits(smap, (push[0] + d * ux + slot * nx,
                                          push[1] + d * uy + slot * ny), g)

        d = 0.0
        while not walled(d):
            d += step
            if d > 2 * g.r + g.eps + 1e-9:
                return 0.0
        while d < _WALL_LOOK and walled(d):
            d += step
        return d

    @staticmethod
    def _model_free_side(rows: tuple[tuple[str, ...], tuple[str, ...]], est: dict[str, Point],
                         push: Point, gamma: float, config: AgentConfig, g: Gains
                         ) -> int | None:
        """The first side (0: row 1's) on which, by the model, no guider of that
        row stands within ``push_flank`` of the pusher and the map has no
        obstacle; None if both are flanked."""
        off = 2 * g.r + g.eps
        for k in (0, 1):
            sk = _row_sign(k + 1)
            fx = push[0] + sk * off * -math.sin(gamma)
            fy = push[1] + sk * off * math.cos(gamma)
            if any(math.hypot(est[i][0] - fx, est[i][1] - fy) < g.push_flank - off
                   for i in rows[k] if i in est):
                continue
            smap = config.static_map
            if smap is not None and planner.clearance(smap, fx, fy) < g.r + g.s_max:
                continue
            return k
        return None

    def _beacon(self, s: LeaderState) -> Payload:
        line = [t for t in s.travellers if t.phase == "line"]
        phi = line[0].phi if line else s.phis[1]
        return {"kind": "leader", "gamma": float(s.gamma), "phi": float(phi),
                "phi1": float(s.phis[0]), "phi2": float(s.phis[1]), "mode": s.mode}

    def _drive(self, path: Sequence[Point], seg: int, x: float, y: float, th: float, v: float,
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

    def _lane(self, rows: tuple[tuple[str, ...], tuple[str, ...]], est: dict[str, Point],
              gid: str, style: int, row: int, x: float, y: float, gamma: float,
              push: Point | None, g: Gains, corridor: bool = False,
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
        sj = _row_sign(j)
        off = 2 * g.r + g.eps
        width = 2 * g.r + g.s_desired
        along, lateral, pt = _frame(x, y, gamma)

        p0 = est[gid]
        pts: list[Point] = []
        if corridor:
            own = 1 if gid in rows[0] else 2
            if push is None or gid not in rows[own - 1]:
                return ()
            # in the corridor's own frame (see _corridor_entry)
            entry = _corridor_entry(rows[own - 1], est, gid, gamma, own, off)
            cu = math.atan2(push[1] - entry[1], push[0] - entry[0])
            cx, cy = math.cos(cu), math.sin(cu)
            # run ``shift`` further from its own row (past guiders standing in it)
            si = -_row_sign(own)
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
                return ()
            c = (entry[0] + reach * cx, entry[1] + reach * cy)
            out = off + width  # row j's outside, from the corridor's centre
            pts.append(entry)
            pts.append(c)
            pts.append((c[0] + sj * out * -cy, c[1] + sj * out * cx))
            if start is not None:
                pts.extend(_outside_lane(rows, est, j, width, start, gamma))
        elif gid in rows[j - 1]:
            pts.extend(_outside_lane(rows, est, j, width, gid, gamma))
        else:
            backs = [along(est[i]) for k in (0, 1) for i in rows[k][-1:] if i in est]
            backs.append(along(p0))
            if push is not None:
                backs.append(along(push))
            a_cross = min(backs) - width
            pts.append(pt(a_cross, lateral(p0)))
            pts.append(pt(a_cross, sj * (off + width)))
            pts.extend(_outside_lane(rows, est, j, width, None, gamma))
        if row == j:
            pts.append(pt(0.0, sj * (off + width)))
        else:
            fr = 2 * g.r + g.s_desired + g.r
            pts.append(pt(fr, sj * (off + width)))
            pts.append(pt(fr, 0.0))
            # ahead of the slot, within the lining-up order's reach
            pts.append(pt(2 * g.r + g.s_desired, -sj * off))
        return tuple((px - p0[0], py - p0[1]) for px, py in pts)

    def _pick_rear(self, rows: tuple[tuple[str, ...], tuple[str, ...]], est: dict[str, Point],
                   k: int, push: Point, x: float, y: float, gamma: float,
                   smap: StaticMap | None, g: Gains, keep: frozenset[str] = frozenset()
                   ) -> tuple[str, int, tuple[Point, ...], Point] | None:
        """A rear fill for side ``k`` (0: row 1): the other row's tail, its lane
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
        and never its head."""
        other = 1 - k
        theirs = [i for i in rows[other] if i in est]
        mine = [i for i in rows[k] if i in est]
        if len(theirs) < 2 or len(theirs) - len(mine) < 2:
            return self._fall_back(mine, est, k, push, x, y, gamma, smap, g, keep)
        gid = theirs[-1]
        off = 2 * g.r + g.eps
        width = 2 * g.r + g.s_desired
        along, lateral, pt = _frame(x, y, gamma)
        need = g.r + g.lane_clear
        sk = _row_sign(k + 1)

        p0 = est[gid]
        backs = [along(est[i]) for r in (theirs, mine) for i in r[-1:]]
        backs += [along(p0), along(push)]
        crossings = sorted({min(backs) - width, along(push) - width})
        ap = along(push)
        style_behind = 1 if k == 0 else -1  # the formation on its left going to row 1's side
        body = 2 * g.r + 0.25 * g.eps
        entry = _corridor_entry(theirs, est, gid, gamma, other + 1, off)
        cu = math.atan2(push[1] - entry[1], push[0] - entry[0])
        cx, cy = math.cos(cu), math.sin(cu)
        aheads = (0.0, 0.5 * off, off, -0.5 * off)
        for ahead in aheads if gid not in keep else ():  # a radio bridge stays
            tgt = pt(ap + ahead, lateral(push) + sk * off)
            for a_cross in crossings:
                if along(p0) < a_cross:
                    continue
                pts = [p0, pt(a_cross, lateral(p0)), pt(a_cross, lateral(tgt)),
                       pt(along(tgt) - width, lateral(tgt))]
                if smap is None or (_lane_clear(smap, [*pts, tgt], need, 0.5 * g.r)
                                    and _robots_clear(est, gid, [*pts, tgt], body)):
                    lane = tuple((px - p0[0], py - p0[1]) for px, py in pts[1:])
                    return gid, style_behind, lane, tgt
            # up the empty corridor behind the pusher (an obstacle, or guiders
            # stranded behind one, close the way round the back)
            q = (tgt[0] - width * cx, tgt[1] - width * cy)
            t_c = (q[0] - entry[0]) * cx + (q[1] - entry[1]) * cy
            if t_c > 0:
                c = (entry[0] + t_c * cx, entry[1] + t_c * cy)
                pts = [p0, entry, c, q]
                if smap is None or (_lane_clear(smap, [*pts, tgt], need, 0.5 * g.r)
                                    and _robots_clear(est, gid, [*pts, tgt], body)):
                    lane = tuple((px - p0[0], py - p0[1]) for px, py in pts[1:])
                    return gid, style_behind, lane, tgt
            # from ahead: the other row's own lane round the leader's front
            style = -style_behind
            front = [(p0[0] + a, p0[1] + b)
                     for a, b in self._lane(rows, est, gid, style, k + 1, x, y, gamma, None, g)]
            lat_out = sk * (off + width)
            pts = [p0, *front, pt(0.0, lat_out), pt(along(tgt) + width, lat_out),
                   pt(along(tgt) + width, lateral(tgt))]
            if smap is None or _lane_clear(smap, [*pts, tgt], need, 0.5 * g.r):
                lane = tuple((px - p0[0], py - p0[1]) for px, py in pts[1:])
                return gid, style, lane, tgt
        # No lane for the tail (an obstacle behind the formation and another
        # ahead): a guider of the other row standing behind the pusher walls
        # nothing there; the nearest one crosses the empty corridor behind
        # the pusher, straight to side k, and comes in from behind.
        behind = sorted((i for i in theirs[1:-1]
                         if along(est[i]) <= ap - width and i not in keep),
                        key=lambda i: -along(est[i]))
        for gid in behind:
            p0 = est[gid]
            for ahead in aheads:
                tgt = pt(ap + ahead, lateral(push) + sk * off)
                pts = [p0, pt(along(p0), lateral(tgt)), pt(along(tgt) - width, lateral(tgt))]
                if smap is None or (_lane_clear(smap, [*pts, tgt], need, 0.5 * g.r)
                                    and _robots_clear(est, gid, [*pts, tgt], body)):
                    lane = tuple((px - p0[0], py - p0[1]) for px, py in pts[1:])
                    return gid, style_behind, lane, tgt
        return self._fall_back(mine, est, k, push, x, y, gamma, smap, g, keep)

    def _pick_ahead(self, rows: tuple[tuple[str, ...], tuple[str, ...]], est: dict[str, Point],
                    path: Sequence[Point], seg: int, x: float, y: float, gamma: float,
                    push: Point, smap: StaticMap, g: Gains,
                    keep: Callable[[], frozenset[str]]
                    ) -> tuple[str, int, int, tuple[Point, ...], Point, float] | None:
        """A fill ahead: (guider, side k, style, lane, target, phi), or None.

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
        order, with the leader as its reference). It goes on once they stand."""
        off = 2 * g.r + g.eps
        width = 2 * g.r + g.s_desired
        need = g.r + g.lane_clear
        body = 2 * g.r + 0.25 * g.eps
        _, _, s0, _ = planner.project(path, x, y, seg)
        nxt = [planner.point_at(path, s0 + i * g.advance) for i in range(1, _AHEAD_MAX + 1)]
        for k in (0, 1):
            other = 1 - k
            theirs = [i for i in rows[other] if i in est]
            mine = [i for i in rows[k] if i in est]
            if len(theirs) < 3 or len(theirs) - len(mine) < 2:
                continue
            x1, y1, g1 = nxt[0]
            s1 = slot_map(x1, y1, g1, k + 1, off)
            if planner.clearance(smap, s1[0], s1[1]) < need:
                continue
            sj = _row_sign(other + 1)
            gid = theirs[-1]
            style = 1 if other == 0 else -1  # along the other row's outside
            p0 = est[gid]
            # (the fills ahead already standing there: it crosses ahead of them)
            along0, _, pt0 = _frame(x, y, gamma)
            filled = [along0(est[i]) for i in mine if along0(est[i]) >= 0.5 * g.advance]
            now = self._round_front(rows, est, gid, other, x, y, gamma, smap, g,
                                    max(filled, default=0.0) + width)
            if now is None or self._round_front(rows, est, gid, other, x1, y1, g1, smap,
                                                g) is not None:
                continue  # no way round now, or still one at the next stop
            dx, dy = x1 - x, y1 - y
            base = tuple(i for i in rows[k] if i not in est or along0(est[i]) < 0.5 * g.advance)
            rows_b = (base, rows[1]) if k == 0 else (rows[0], base)
            if self._pick(rows_b, est, k + 1, x1, y1, g1, smap, g, set(), None,
                          (push[0] + dx, push[1] + dy), None, keep()) is not None:
                continue  # somebody will have a lane there
            # the slots to fill: up to the first stop with the corridor open
            # behind the pusher (room for a guider to step out to side k)
            want: list[tuple[Point, float]] = []
            for qx, qy, qg in nxt:
                sq = slot_map(qx, qy, qg, k + 1, off)
                if planner.clearance(smap, sq[0], sq[1]) < need:
                    break
                along, lateral, pt = _frame(qx, qy, qg)
                pq = (push[0] + qx - x, push[1] + qy - y)
                a_c = along(pq) - width
                if _lane_clear(smap, [pt(a_c, lateral(pq)), pt(a_c, -sj * (off + width))],
                               need, 0.5 * g.r):
                    break
                want.append((sq, qg))
            if gid in keep():
                continue
            # the nearest slot not yet filled: each stands within radio reach
            # of the one before
            todo = [(sq, qg) for sq, qg in want if not any(
                math.hypot(est[i][0] - sq[0], est[i][1] - sq[1]) < 0.5 * off for i in mine)]
            if not todo:
                continue
            sq, qg = todo[0]
            pts = [*now, pt0(along0(sq), -sj * (off + width))]
            if not (_lane_clear(smap, [*pts, sq], need, 0.5 * g.r)
                    and _robots_clear(est, gid, [*pts, sq], body)):
                continue
            lane = tuple((px - p0[0], py - p0[1]) for px, py in pts[1:])
            phi = wrap(qg - _row_sign(k + 1) * 0.5 * math.pi)
            return gid, k, style, lane, sq, phi
        return None

    @staticmethod
    def _pick_creep(rows: tuple[tuple[str, ...], tuple[str, ...]], est: dict[str, Point],
                    k: int, x: float, y: float, gamma: float, push: Point, smap: StaticMap,
                    g: Gains, unheard: set[str], reach: float
                    ) -> tuple[str, int, int, tuple[Point, ...], Point, float] | None:
        """The next step of a row creep on side k: (guider, k, style, lane,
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
        along, lateral, pt = _frame(x, y, gamma)
        lat = lateral(slot_map(x, y, gamma, k + 1, off))
        back = along(push) - off
        row = rows[k]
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
            # along its own line (the objects bulge towards the slots' line),
            # into the slot's line only at the slot itself
            out = lat if abs(lateral(p0)) < abs(lat) else lateral(p0)
            pts = [p0, pt(a, out)]
            if i == 0 and a > -0.5 * g.r:
                pts.append(pt(a, lat))
            if not (_lane_clear(smap, pts, need, 0.5 * g.r)
                    and _robots_clear({**est, radio.PUSHER: push}, gid, pts, body)):
                return None
            lane = tuple((px - p0[0], py - p0[1]) for px, py in pts[1:])
            return gid, k, 1 if k == 0 else -1, lane, pts[-1], gamma
        return None

    def _pick_gather(self, rows: tuple[tuple[str, ...], tuple[str, ...]],
                     est: dict[str, Point], hang: frozenset[str], push: Point, x: float,
                     y: float, gamma: float, smap: StaticMap, g: Gains, comm: float
                     ) -> tuple[str, int, int, tuple[Point, ...], Point] | None:
        """A gather: (guider, side k, style, lane, target), or None.

        Guiders ``hang`` on the pusher alone (:func:`_hanging`): a row
        stranded behind the second of two boxes on alternating sides while
        the pusher passes it. Before the team goes on, the one of them
        furthest from the pusher runs up the corridor behind the pusher and
        stands on the other side abreast of the one nearest it (joining that
        row as its tail), within :data:`_LINK` of it and of a guider joined
        to the leader: a link that holds when the pusher moves. It is kept
        there while those it links would hang without it."""
        off = 2 * g.r + g.eps
        width = 2 * g.r + g.s_desired
        need = g.r + g.lane_clear
        body = 2 * g.r + 0.25 * g.eps
        link = _LINK * comm
        along, lateral, pt = _frame(x, y, gamma)
        for kh in (0, 1):
            mine = [i for i in rows[kh] if i in hang and i in est]
            if not mine:
                continue
            k = 1 - kh
            sk = _row_sign(k + 1)
            anchor = min(mine, key=lambda i: math.hypot(est[i][0] - push[0],
                                                        est[i][1] - push[1]))
            joined = [est[i] for r in rows for i in r if i in est and i not in hang]
            gid = max(mine, key=lambda i: math.hypot(est[i][0] - push[0], est[i][1] - push[1]))
            p0 = est[gid]
            entry = _corridor_entry(rows[kh], est, gid, gamma, kh + 1, off)
            cu = math.atan2(push[1] - entry[1], push[0] - entry[0])
            cx, cy = math.cos(cu), math.sin(cu)
            style = 1 if k == 0 else -1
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
                if not (_lane_clear(smap, [*pts, tgt], need, 0.5 * g.r)
                        and _robots_clear(est, gid, [*pts, tgt], body)
                        and self._gap_clear(smap, est, rows, style, c, q, g, gid)):
                    continue
                lane = tuple((px - p0[0], py - p0[1]) for px, py in pts[1:])
                return gid, k, style, lane, tgt
        return None

    def _round_front(self, rows: tuple[tuple[str, ...], tuple[str, ...]],
                     est: dict[str, Point], gid: str, other: int, x: float, y: float,
                     gamma: float, smap: StaticMap, g: Gains, fr: float = 0.0
                     ) -> list[Point] | None:
        """Row ``other``'s guider ``gid``: its lane along its row's outside and
        across the front of a leader at (x, y) heading gamma, ``fr`` ahead of
        it (at least 2r + s_desired + r), to the other side's outside (map
        points, from where it stands); None if the map closes it."""
        off = 2 * g.r + g.eps
        width = 2 * g.r + g.s_desired
        fr = max(fr, 2 * g.r + g.s_desired + g.r)
        sj = _row_sign(other + 1)
        style = 1 if other == 0 else -1
        lane = self._lane(rows, est, gid, style, other + 1, x, y, gamma, None, g)
        if not lane:
            return None
        _, _, pt = _frame(x, y, gamma)
        p0 = est[gid]
        pts = [p0, *((p0[0] + a, p0[1] + b) for a, b in lane),
               pt(fr, sj * (off + width)), pt(fr, -sj * (off + width))]
        return pts if _lane_clear(smap, pts, need=g.r + g.lane_clear, step=0.5 * g.r) else None

    @staticmethod
    def _fall_back(mine: Sequence[str], est: dict[str, Point], k: int, push: Point, x: float,
                   y: float, gamma: float, smap: StaticMap | None, g: Gains,
                   keep: frozenset[str] = frozenset()
                   ) -> tuple[str, int, tuple[Point, ...], Point] | None:
        """A rear fill from row k itself: its rearmost guider standing ahead of
        the pusher (never the head) walks back along the row's line to a point
        beside the pusher, coming in from ahead.

        The last resort: the first box just behind the pusher closes every way
        from behind and the second one, ahead on the other side, the way round
        the leader's front (boxes on alternating sides, close together)."""
        off = 2 * g.r + g.eps
        width = 2 * g.r + g.s_desired
        along, lateral, pt = _frame(x, y, gamma)
        need = g.r + g.lane_clear
        sk = _row_sign(k + 1)

        ap = along(push)
        fall = [i for i in mine[1:] if along(est[i]) > ap + off + width and i not in keep]
        if not fall:
            return None
        gid = min(fall, key=lambda i: along(est[i]))
        p0 = est[gid]
        for ahead in (0.0, 0.5 * off, off, 1.5 * off):
            tgt = pt(ap + ahead, lateral(push) + sk * off)
            if along(p0) < along(tgt) + width:
                break
            pts = [p0, pt(along(tgt) + width, lateral(tgt))]
            if smap is None or _lane_clear(smap, [*pts, tgt], need, 0.5 * g.r):
                lane = tuple((px - p0[0], py - p0[1]) for px, py in pts[1:])
                return gid, -1 if k == 0 else 1, lane, tgt
        return None

    def _pick(self, rows: tuple[tuple[str, ...], tuple[str, ...]], est: dict[str, Point],
              row: int, x: float, y: float, gamma: float, smap: StaticMap | None, g: Gains,
              busy: set[str], lanes: set[int] | None = None,
              push: Point | None = None, chase: set[int] | None = None,
              keep: frozenset[str] = frozenset(), route: bool = False
              ) -> tuple[str, int, tuple[Point, ...]] | None:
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
        ``keep``: radio bridges (:meth:`_Radio.bridges`), never picked; a
        corridor lane must also keep clear of the guiders standing. With
        ``route``, when none of those lanes is clear and no other guider is
        sent this cycle, a routed lane (:meth:`_grid_pick`)."""
        used = lanes or set()
        chasing = chase or set()
        need = g.r + g.lane_clear
        body = 2 * g.r + 0.25 * g.eps
        seen: set[tuple[str, int]] = set()
        for gid, style in self._candidates(rows, est, row, x, y, gamma, smap, g, busy, push):
            crosses = style != (1 if row == 1 else -1)
            follows = style in chasing and not crosses
            if (style in used and not follows) or (gid, style) in seen or gid not in est \
                    or gid in keep:
                continue
            if crosses and 0 in used:
                continue  # one crossing of the leader's front at a time
            seen.add((gid, style))
            for corridor, shift in _ROUTES:
                lane = self._lane(rows, est, gid, style, row, x, y, gamma, push, g, corridor,
                                  shift * g.r)
                if not lane:
                    continue
                if smap is not None:
                    p0 = est[gid]
                    pts = [p0, *((p0[0] + a, p0[1] + b) for a, b in lane)]
                    if not _lane_clear(smap, pts, need, 0.5 * g.r):
                        continue
                    # the corridor runs past guiders stranded in both rows
                    if corridor and not (_robots_clear(est, gid, pts, body)
                                         and self._gap_clear(smap, est, rows, style, pts[2],
                                                             pts[3], g, gid)):
                        continue
                    # Round the back, the crossing is laid in the leader's
                    # frame: where the path bends, the rows' tails stand
                    # askew to it, and the crossing may run through the
                    # other row (0.6 x 0.45 m boxes on alternating sides, the
                    # path 15 deg up: it ran 0.1 m from the centre of that
                    # row's tail, sent on in the same cycle and still there;
                    # the follower strayed into the corridor for good).
                    if not corridor and gid not in rows[0 if style > 0 else 1] \
                            and not _robots_clear(est, gid, pts[:4], body):
                        continue
                return gid, style, lane
        if route and smap is not None and push is not None and not busy:
            return self._grid_pick(rows, est, row, x, y, gamma, smap, g, push, keep)
        return None

    def _grid_pick(self, rows: tuple[tuple[str, ...], tuple[str, ...]], est: dict[str, Point],
                   row: int, x: float, y: float, gamma: float, smap: StaticMap, g: Gains,
                   push: Point, keep: frozenset[str]
                   ) -> tuple[str, int, tuple[Point, ...]] | None:
        """A lane routed on the model (:func:`planner.grid_route`) for the first
        candidate that has one, to the point beside row ``row``'s slot, outside.

        The fixed routes of :meth:`_lane` go along a row's outside, round the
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
        off = 2 * g.r + g.eps
        width = 2 * g.r + g.s_desired
        body = 2 * g.r + 0.25 * g.eps
        style = 1 if row == 1 else -1
        goal = _frame(x, y, gamma)[2](0.0, _row_sign(row) * (off + width))
        wide = max(g.r, g.object_max) + g.r + 0.25 * g.eps  # round the objects' line
        n = max(2, math.ceil(math.hypot(x - push[0], y - push[1]) / g.plan_grid))
        fixed = [(x, y, body), (push[0], push[1], body),
                 *((push[0] + (x - push[0]) * i / n, push[1] + (y - push[1]) * i / n, wide)
                   for i in range(1, n))]
        tried: set[str] = set()
        for gid, _ in self._candidates(rows, est, row, x, y, gamma, smap, g, set(), push):
            if gid in tried or gid in keep or gid not in est:
                continue
            tried.add(gid)
            discs = tuple((round(qx, 2), round(qy, 2), body) for i, (qx, qy) in sorted(est.items())
                          if i != gid) + tuple(fixed)
            p0 = est[gid]
            route = _routed(smap, (round(p0[0], 2), round(p0[1], 2)), goal, discs,
                            g.r + 2 * g.lane_clear, g.r, body, g.plan_grid)
            if route is not None:
                return gid, style, tuple((px - p0[0], py - p0[1]) for px, py in route)
        return None

    @staticmethod
    def _gap_clear(smap: StaticMap, est: dict[str, Point],
                   rows: tuple[tuple[str, ...], tuple[str, ...]], style: int, a: Point,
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

    def _candidates(self, rows: tuple[tuple[str, ...], tuple[str, ...]], est: dict[str, Point],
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
            lane2 = _outside_lane(rows, est, other, width, t2, gamma)
            if not _lane_clear(smap, [*lane2, other_slot], need, step):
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
        sole = self._sole_flank(rows[row - 1], est, push, x, y, gamma, row, smap, g) \
            if push is not None and len(mine) > 2 else None
        along = _frame(x, y, gamma)[0]
        ap = along(push) if push is not None else math.inf  # inf: nobody is ahead
        for gid in reversed(mine[1:-1]):
            if gid != sole and not (gid in est and along(est[gid]) - ap >= off):
                out.append((gid, own_style))
        if mine:
            out.append((mine[-1], own_style))
        return out

    @staticmethod
    def _sole_flank(mine: Sequence[str], est: dict[str, Point], push: Point, x: float,
                    y: float, gamma: float, row: int, smap: StaticMap | None, g: Gains
                    ) -> str | None:
        """The guider of ``mine`` (row ``row``) without which the pusher, by the
        model, finds the row's side free somewhere on its way from ``push`` to
        where the objects pack against the leader (``Gains.chain`` behind it): no
        other guider of the row within ``push_flank`` of it, 20 deg or more
        off its heading (as the pusher counts one), and no obstacle within a
        guider's width (2r) of its side; None if it has no such one, or if
        two guiders each stand alone there somewhere on the way."""
        sk = _row_sign(row)
        ux, uy = math.cos(gamma), math.sin(gamma)
        nx, ny = sk * -uy, sk * ux
        gap = 2 * g.r
        travel = max(0.0, (x - push[0]) * ux + (y - push[1]) * uy - g.chain)
        lo = math.sin(math.radians(20.0))
        ids = [i for i in mine if i in est]
        step = 0.5 * g.r
        needed: str | None = None
        for n in range(int(travel / step) + 1):
            px, py = push[0] + n * step * ux, push[1] + n * step * uy
            if smap is not None and planner.clearance(smap, px + g.r * nx, py + g.r * ny) < gap:
                continue
            by = []
            for i in ids:
                dx, dy = est[i][0] - px, est[i][1] - py
                d = math.hypot(dx, dy)
                if 0.0 < d <= g.push_flank and nx * dx + ny * dy > d * lo:
                    by.append(i)
                    if len(by) > 1:
                        break
            if len(by) == 1:
                if needed is not None and needed != by[0]:
                    return None  # two guiders each alone somewhere: leave it to the cycle
                needed = by[0]
        return needed

    def _choose_phi(self, smap: StaticMap | None, sx: float, sy: float, px: float, py: float,
                    gamma: float, row: int, g: Gains) -> float:
        """VEDF rotation for the slot at (sx, sy) for a guider now at (px, py) (map frame)."""
        inward = gamma - _row_sign(row) * 0.5 * math.pi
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

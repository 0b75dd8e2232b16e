"""One tick's context: what the leader knows this tick, built once, read by
the guards, the tactics and the orders (``Tick``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from robot_agent.controllers import planner, radio
from robot_agent.controllers.formation import SIDES, Point, Rows, Side, slot_map
from robot_agent.controllers.leader.guards import (
    model_free_side,
    no_guider_fits,
    pusher_near,
    side_guards,
)
from robot_agent.controllers.leader.health import Health
from robot_agent.controllers.leader.radio_graph import RadioGraph, graphs, hang_keep
from robot_agent.controllers.leader.state import (
    MOVE,
    LeaderState,
    RearRoute,
    SideScan,
    SlotPick,
    Traveller,
)
from robot_agent.controllers.leader.tactics.shift import (
    ROUTE_COST,
    Budget,
    grid_pick,
    scan_slot,
)
from robot_agent.interfaces import AgentConfig, SensePacket, StaticMap
from robot_agent.params import Gains

Pair = tuple[bool, bool]


@dataclass(slots=True)
class Tick:
    """The leader's tick: pose, model, path, side guards and the pusher's word.

    Per-side pairs are (row 1's side, row 2's side). ``mode`` is the mode as
    the tick's transitions leave it so far (E2L and the leader's own guards
    may set ``stop`` before the tactics run)."""

    s: LeaderState
    percept: SensePacket
    config: AgentConfig
    g: Gains
    x: float
    y: float
    th: float
    table: radio.Table
    health: Health
    seg: int
    remaining: float
    """Path length left, m."""
    done: bool
    gamma: float
    mode: str
    guard: Pair = (False, False)
    """Side guarded: a robot in its slot, an obstacle (sensed or on the map), no lane."""
    robot_in: Pair = (False, False)
    rem: tuple[float, float] = (math.inf, math.inf)
    """How much further the leader may go before the robot in a slot leaves it, m."""
    obst: Pair = (False, False)
    """The side is the obstacles' (sensed, on the map, or no lane reaches it)."""
    sensed_obst: Pair = (False, False)
    """An obstacle the side rays see."""
    nolane: Pair = (False, False)
    """Guarded only for want of a lane into the slot."""
    first_pick: list[SlotPick | None] = field(default_factory=lambda: [None, None])
    """The cyclic shift's first pick per side (nobody busy yet), kept for Alg. 4."""
    push: Point | None = None
    """The pusher's range-and-bearing reading this tick, map frame."""
    push_last: Point | None = None
    report: radio.PusherReport | None = None
    """The pusher's gossip entry, if any."""
    p_flank: Pair | None = None
    """The pusher's own word on its flanks, when fresh."""
    want_rear: Side | None = None
    """The side a rear fill should go to."""
    alone: bool = False
    """Going on would leave the leader out of radio reach of everyone."""
    scans: list[SideScan] = field(default_factory=lambda: [SideScan(), SideScan()])
    """Each side's search for a guider: the state's, then as the tick leaves
    it (:func:`search_side`)."""
    budget: Budget = field(default_factory=Budget)
    """The work left this tick for choosing guiders (the firmware budget)."""
    rear_scan: tuple[int, int] | None = None
    """A rear fill's search the budget cut short this tick: its side and the
    lane to go on from (the leader holds meanwhile)."""
    rear_route: RearRoute | None = None
    """A routed rear fill's search going on next tick."""
    ahead_scan: tuple[int, int] | None = None
    """The same for a fill ahead's search: its side and the option of its
    slot search to go on from."""
    _graphs: tuple[RadioGraph, RadioGraph] | None = None
    _keep: frozenset[str] | None = None

    @property
    def tick(self) -> int:
        return self.percept.tick

    @property
    def rows(self) -> Rows:
        return self.health.rows

    @property
    def est(self) -> dict[str, Point]:
        return self.health.est

    @property
    def travellers(self) -> list[Traveller]:
        return self.health.travellers

    @property
    def unheard(self) -> set[str]:
        return self.health.unheard

    @property
    def smap(self) -> StaticMap | None:
        return self.config.static_map

    @property
    def both_guarded(self) -> bool:
        return self.guard[0] and self.guard[1]

    @property
    def searching(self) -> bool:
        """A tactic's search the budget cut short this tick: the leader holds."""
        return self.rear_scan is not None or self.ahead_scan is not None

    @property
    def rear_busy(self) -> bool:
        return any(t.rear for t in self.travellers)

    @property
    def all_stop(self) -> bool:
        """Every live guider's gossip says ``stop`` (Alg. 4)."""
        dead = self.health.dead
        return all(a[1] == radio.CODES["stop"] for a in self.table
                   if a[0] not in dead and a[0] != radio.PUSHER)

    def model_radio(self) -> tuple[RadioGraph, RadioGraph]:
        """The model's radio graphs (:func:`graphs`), built once a tick and
        only on a tick that needs them."""
        if self._graphs is None:
            self._graphs = graphs(self.rows, self.est, (self.x, self.y), self.push_last,
                                  self.config)
        return self._graphs

    def keep(self) -> frozenset[str]:
        """Guiders never ordered away: radio bridges, at the radio's full range
        (at less, the model sees false bridges: paper-one-obstacle took 28 s
        longer with 0.85 of it), and those without which others would hang on
        the pusher or on a weak link (a gather's guider among them: it stays)."""
        if self._keep is None:
            full, strict = self.model_radio()
            self._keep = full.bridges() | hang_keep(full, strict, self.rows)
        return self._keep


def follow_path(s: LeaderState, x: float, y: float, g: Gains
                ) -> tuple[int, float, bool, float]:
    """(segment, path left, done, gamma): gamma follows the path's segment
    while the leader moves, and stays while it stands."""
    path = s.path
    seg, _, _, remaining = planner.project(path, x, y, s.seg)
    done = s.done or remaining < g.lead_arrive
    gamma = s.gamma
    if s.mode == MOVE:
        gamma = math.atan2(path[seg + 1][1] - path[seg][1], path[seg + 1][0] - path[seg][0])
    return seg, remaining, done, gamma


def sense_sides(t: Tick) -> None:
    """E1L/E2L's side readings (:func:`side_guards`), then the map's: a slot the
    map says no guider fits in is the obstacle's, even beyond the side rays'
    reach; a side no guider has a clear lane into (obstacles close every way:
    a slanted face beside it, a box at the leader's front and another behind)
    counts as the obstacles' until the leader has moved on far enough for a
    lane to open: waiting would wait for ever."""
    g = t.g
    guard, t.robot_in, t.rem, obst = side_guards(t.percept, t.th, t.gamma, t.config, g)
    t.sensed_obst = obst
    for nb in t.percept.neighbours:
        if nb.id == "P":
            t.push = (t.x + nb.distance * math.cos(t.th + nb.bearing),
                      t.y + nb.distance * math.sin(t.th + nb.bearing))
    t.push_last = t.push if t.push is not None else t.s.push_last
    smap = t.config.static_map
    if smap is not None:
        gl, ol, nl = list(guard), list(obst), [False, False]
        scans = t.scans
        t.scans = [SideScan(), SideScan()]  # kept only by a side still searching
        order = SIDES if t.tick % 2 == 0 else SIDES[::-1]  # turns at the budget
        for side in order:
            k = side.index
            if no_guider_fits(smap, slot_map(t.x, t.y, t.gamma, side, 2 * g.r + g.eps), g):
                gl[k] = ol[k] = True
            elif not gl[k]:
                t.first_pick[k], t.scans[k] = search_side(t, side, smap, scans[k])
                if t.first_pick[k] is None and t.scans[k].none:
                    gl[k] = ol[k] = nl[k] = True
        guard, obst = (gl[0], gl[1]), (ol[0], ol[1])
        t.nolane = (nl[0], nl[1])
    t.guard, t.obst = guard, obst


def search_side(t: Tick, side: Side, smap: StaticMap, scan: SideScan
                ) -> tuple[SlotPick | None, SideScan]:
    """This tick's share of a side's search for a guider (:class:`SideScan`):
    the fixed lanes (:func:`scan_slot`), then routed ones (:func:`grid_pick`),
    as far as the tick's budget goes. A side whose search has yet to end a
    pass waits; one whose last pass found nothing counts as the obstacles'
    while the next runs. No routing while a guider is unheard or the pusher
    unseen."""
    g = t.g
    if not scan.routing:
        pick, resume = scan_slot(t.rows, t.est, side, t.x, t.y, t.gamma, smap, g,
                                 set(t.unheard), None, t.push_last, None, t.keep(), t.budget,
                                 scan.next)
        if pick is not None:
            return pick, SideScan()
        if resume is not None:
            return None, scan._replace(next=resume)
        scan = scan._replace(next=0, routing=True, route_next=0)
    if t.push_last is None or t.unheard:
        return None, SideScan(none=True)
    if not t.budget.take(ROUTE_COST):
        return None, scan
    pick, nxt, pending = grid_pick(t.rows, t.est, side, t.x, t.y, t.gamma, smap, g,
                                   t.push_last, t.keep(), scan.route_next, scan.route)
    if pick is not None:
        return pick, SideScan()
    if nxt is None:
        return None, SideScan(none=True)
    return None, scan._replace(route_next=nxt, route=pending)


def pusher_word(t: Tick) -> None:
    """The pusher's report (gossip) and the side a rear fill should go to:
    where the pusher stands unflanked by its own word, else (no word: nobody
    relays between it and the rows ahead) by the model's guess."""
    g = t.g
    e = radio.entry(t.table, radio.PUSHER)
    rep = t.report = radio.PusherReport.of(e) if e is not None else None
    if rep is not None and rep.age <= g.dead_ticks:
        t.p_flank = (rep.right, rep.left)
    pf, rows = t.p_flank, t.rows
    if pf is not None and rep is not None and rep.stopped \
            and not (pf[0] and pf[1]) and t.push_last is not None:
        t.want_rear = Side.RIGHT if not pf[0] else Side.LEFT
        if not pf[0] and not pf[1] and len(rows[1]) < len(rows[0]):
            t.want_rear = Side.LEFT
    elif pf is None and t.push_last is not None and not pusher_near(t.percept, g):
        t.want_rear = model_free_side(rows, t.est, t.push_last, t.gamma, t.config, g)


def radio_alone(t: Tick) -> bool:
    """Going on would cut the leader off. A side counted as the obstacles'
    only because no lane reaches it lets the leader go on alone, but never
    so far that nobody is left within ``radio_keep`` of its radio range (it
    would hear no one and take the whole team for dead); nor once the
    pusher's gossip no longer reaches it (no chain of links joins them),
    except between two obstacles it senses, where nobody can walk beside it."""
    g, rep = t.g, t.report
    alone = (t.nolane[0] or t.nolane[1]) and not any(
        n.distance < g.radio_keep * t.config.robot.comm_range for n in t.percept.neighbours)
    p_heard = rep.age <= g.dead_ticks // 2 if rep is not None else not t.s.pusher_heard
    return alone or not (t.sensed_obst[0] and t.sensed_obst[1] or p_heard)

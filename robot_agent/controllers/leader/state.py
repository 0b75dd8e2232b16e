"""The leader's state: its modes, its model of the formation, the travellers."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

from robot_agent.controllers import radio
from robot_agent.controllers.formation import (
    Point,
    Rows,
    Side,
)

if TYPE_CHECKING:
    from robot_agent.controllers.leader.lanes import LaneSearch

MOVE = "moving-to-the-goal"
STOP_S = "stop"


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


class SideScan(NamedTuple):
    """One side's search for a guider to fill its slot, spread over ticks
    (the firmware budget, :data:`tactics.shift.WORK_PER_TICK`): the fixed
    lanes from option ``next`` on, then, when none is clear (``routing``),
    a routed lane for one candidate a tick from candidate ``route_next``
    on; ``route``: that candidate's search while it takes more than a
    tick's work. ``none``: the last whole pass found nothing (the side is the
    obstacles' until a lane turns up); before the first pass ends, neither
    is known and the side waits."""

    next: int = 0
    routing: bool = False
    route_next: int = 0
    none: bool = False
    route: LaneSearch | None = None


class RearRoute(NamedTuple):
    """A routed rear fill's search (:func:`tactics.rear.scan_rear_route`),
    spread over ticks: the side (1, 2) it fills, the candidate it goes on
    from, and that candidate's search while it takes more than a tick's work."""

    side: int
    next: int = 0
    route: LaneSearch | None = None


class LeadIn(NamedTuple):
    """The path being planned behind its lead-in (:func:`path.plan`), one
    planner call a tick: the legs so far, where the next one starts and the
    heading there, and the path planned from that point."""

    lead: tuple[Point, ...]
    at: Point
    h: float
    path: tuple[Point, ...]
    fallback: tuple[Point, ...] = ()
    """Once an obstacle has cut a leg's turn short (``path._lead_step``):
    the whole path as it stood then; ``()`` before."""
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """The leader's pose when the path was first planned (x, y, heading)."""
    first: tuple[Point, ...] = ()
    """The path planned from there, before any leg."""
    loose: tuple[Point, ...] = ()
    """Once the legs turning by ``path.TURN_MAX`` have given up, and the
    lead-in is planned again with legs turning by up to ``path.TURN_TIGHT``:
    the path those first legs fell back to; ``()`` before."""
    skip: int = 0
    """How many of ``path.LEAD_TURNS`` the next leg skips (taken back: they
    led into a dead end)."""
    back: LeadIn | None = None
    """The lead-in before the last leg that had a smaller turn left to try,
    to take it back from a dead end; None when there is none."""
    backs: int = 0
    """Legs taken back so far."""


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
    rows: Rows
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
    wall: radio.WallOrder | None = None
    """The wall order the pusher has yet to acknowledge."""
    creep: int = 0
    """The row (1, 2) stepping up a slot at a time (row creep), 0 for none."""
    scans: tuple[SideScan, SideScan] = (SideScan(), SideScan())
    """Each side's search for a guider (:func:`tick.sense_sides`)."""
    rear_scan: tuple[int, int] | None = None
    """A rear fill's search still under way: the side (1, 2) and the lane
    it goes on from (:func:`tactics.rear.scan_rear`)."""
    rear_route: RearRoute | None = None
    """A routed rear fill's search still under way."""
    ahead_scan: tuple[int, int] | None = None
    """A fill ahead's search still under way: the side (1, 2) and the option
    of its slot search it goes on from (:func:`tactics.alternating.scan_ahead`)."""
    grid_ready: bool = False
    """The map's clearance grid for routed lanes is computed (the tick after
    the plan's: each costs a few ms, too much for one step)."""
    lead_in: LeadIn | None = None
    """The path's lead-in while it is planned (the path is empty meanwhile)."""
    tactic: str = ""
    """Debug: the tactic that held the leader this tick and why (see
    :data:`robot_agent.controllers.leader.tactics.TACTICS`), empty for none."""


class SlotPick(NamedTuple):
    """The cyclic shift's pick for a slot at the leader."""

    guider: str
    style: int
    """Its lane (:attr:`Side.style` of the row whose outside it runs along)."""
    lane: tuple[Point, ...]
    """Offsets from the guider's estimated position, map frame."""


class RearPick(NamedTuple):
    """A rear fill's (or fall-back's) pick: a point beside the pusher."""

    guider: str
    style: int
    lane: tuple[Point, ...]
    target: Point
    """Map frame: where it lines up by itself."""
    drops: tuple[str, ...] = ()
    """Guiders its leaving cuts off from the leader's radio, taken for dead
    when it is ordered (:func:`tactics.rear.route_candidates`)."""


class GatherPick(NamedTuple):
    """A gather's pick: it lines up by itself at ``target`` beside the
    pusher and joins ``side``'s row as its tail."""

    guider: str
    side: Side
    style: int
    lane: tuple[Point, ...]
    target: Point


class SidePick(NamedTuple):
    """A fill ahead's or row creep's pick: it lines up by itself at ``target``
    and joins ``side``'s row by where it stands."""

    guider: str
    side: Side
    style: int
    lane: tuple[Point, ...]
    target: Point
    phi: float
    """VEDF rotation, map frame."""


@dataclass(frozen=True, slots=True)
class Pick:
    """A tactic's decision: who goes where, which way round, and why."""

    kind: str
    """The tactic: ``rear-fill``, ``fall-back``, ``fill-ahead``, ``gather``, ``creep``."""
    guider: str
    side: Side
    """The row it joins."""
    style: int
    """Its lane (:attr:`Side.style`)."""
    lane: tuple[Point, ...]
    target: Point
    """Map frame: the point it lines up at by itself."""
    phi: float
    """VEDF rotation, map frame."""
    ahead: bool = False
    """It joins its row by where it stands (a fill ahead or a creep step)."""
    ready: bool = True
    """Orderable this tick (a rear fill waits while a side is unguarded on the way)."""
    why: str = ""
    drops: tuple[str, ...] = ()
    """Guiders taken for dead when it is ordered: those its guider alone
    relays for, stranded behind an obstacle (re-adopted if heard again)."""

    def traveller(self, n: int, tick: int) -> Traveller:
        """The traveller its order (number ``n``) makes."""
        return Traveller(self.guider, int(self.side), self.style, "fic", n, self.phi, tick,
                         self.lane, True, self.target, ahead=self.ahead)

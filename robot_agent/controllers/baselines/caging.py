"""Caging: approach, surround, transport (Pereira, Campos and Kumar 2004; Fink,
Michael and Kumar 2007), a reconstruction (``docs/baselines.md``).

Every robot runs this program, whatever its role in the roster: caging has no
leader, pusher or guider. Its priors (``METHOD_PRIORS["caging"]``) are the
object sensor (each object's range and bearing within ``neighbour_range``)
and the goal beacon's bearing; besides, the range-and-bearing board's
neighbours and the radio. No map, no pose.

*The cage.* Each robot cages the object nearest to it (Pereira et al.'s
controllers cage one object; the object sensor reports every object in view,
the cage uses the nearest): centre c, ring radius R = r_o + r +
``ring_margin``, in the robot's own frame. Two objects side by side start
in one formation of robots round both; which object is nearest sorts the
robots into a ring round each as they move. (Caging the group of all
objects in view with one ring instead, the eight robots of
paper-caging-comparison flattened against the box and stood there for the
whole run, O2 never leaving their ring: not Fig. 7's story, in which the
box breaks the formation and O2 escapes.)

*Modes* (one function each: :func:`approach`, :func:`surround`, and
:func:`surround` with the goal term for transport):

* ``approach``: farther than ``approach_band`` outside the ring: head for
  the ring, pushed off neighbours.
* ``surround``: on the ring: a radial term to R, a tangential term that
  moves towards the larger of the gaps to its two ring neighbours (which
  spreads the ring evenly), a slow counter-clockwise orbit (the "orbital
  motion" of the paper's section VI-D), and repulsion from close neighbours.
* ``transport``: when this robot sees *closure* and so do both its ring
  neighbours (their last radio word), the same field plus a common
  translation towards the goal beacon (Pereira et al.: the robots "drag or
  flow the trapped object to the goal"), with the radial term pulling in
  only: pushing off the objects too, the robots behind them stood where it
  cancelled the translation and nothing moved (measured: the objects had
  not moved in 40 s of transport). Closure failing (here or at a
  neighbour) falls back to ``surround``.

*Closure (local).* The robot's ring neighbours are the nearest robots on the
ring (radius within ``ring_band`` of R) on either side of it, by angle
round c; closure holds when both exist, it stands within ``ring_band`` of R
and both gaps (centre distance - 2r) are below ``closure_fraction`` of the
object's diameter: a disc cannot pass a gap narrower than its
diameter (its coverage diameter, Vongmasa and Sudsang), which is the
sufficient condition of ``docs/baselines.md``.

Obstacles are not in the algorithm: Pereira et al. 2004 (the paper's [15],
the one it compares with) assume free space; the robots meet the box as
bodies do. (Caging among obstacles is Fink, Hsieh and Kumar 2008, the
paper's [17]. Tried here as a potential field's obstacle term, 4 /s per
metre inside s_max, on what the range ring sees and no neighbour or object
explains: the cage rode up over the box in paper-caging-comparison, the
objects 1.8 m from the goal after 150 s, where without it they stall at the
box 3.8 m from it.) The
largest ring gap, the observer's measure of how open the cage is, is the
world's (``world_server.cage``), not an input here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

from robot_agent.controllers.baselines._common import clip_norm, drive, seen_objects
from robot_agent.interfaces import STOP, AgentConfig, Command, Message, Payload, SensePacket

APPROACH = "approach"
SURROUND = "surround"
TRANSPORT = "transport"
SEARCH = "search"


@dataclass(frozen=True, slots=True)
class CagingParams:
    """The field's gains, resolved for one robot (r = ``robot.radius``)."""

    ring_margin: float
    """m, clearance between the object's outline and the robots' bodies on the
    ring: 0.25 r (2.5 cm), room to orbit without rubbing the objects (choice)."""
    approach_band: float
    """m beyond R at which approach gives way to surround: 1 r (choice)."""
    ring_band: float
    """m: a robot within this of R counts as on the ring: 1 r (choice)."""
    closure_fraction: float
    """Of the object's diameter: the largest gap that counts as closed,
    0.9 (below the coverage diameter, with a margin for the objects' give)."""
    k_radial: float
    """1/s: radial speed per metre off the ring, 2 (choice: settles in ~0.5 s)."""
    k_spread: float
    """1/s: tangential speed per metre of gap difference, 1.5 (choice)."""
    orbit_speed: float
    """m/s of counter-clockwise orbit on the ring: 0.3 max_speed (choice: the
    paper's caging robots "transport objects to a goal with orbital motion";
    at 0.1 the ring barely turned)."""
    repel_within: float
    """m, surface to surface: neighbours nearer than this push the robot off:
    0.5 r (choice)."""
    k_repel: float
    """1/s: repulsion speed per metre inside ``repel_within``, 4 (choice)."""
    transport_speed: float
    """m/s of the common translation to the goal: 0.4 max_speed (choice: the
    cage's robots must still keep up with the radial and spreading terms)."""
    turn_gain: float
    """rad/s per rad of heading error of the drive: 4 (choice)."""

    @staticmethod
    def of(config: AgentConfig) -> CagingParams:
        r, v = config.robot.radius, config.robot.max_speed
        return CagingParams(
            ring_margin=0.25 * r, approach_band=r, ring_band=r, closure_fraction=0.9,
            k_radial=2.0, k_spread=1.5, orbit_speed=0.3 * v, repel_within=0.5 * r,
            k_repel=4.0, transport_speed=0.4 * v, turn_gain=4.0)


@dataclass(frozen=True, slots=True)
class CagingState:
    mode: str
    """``search`` (nothing in view), ``approach``, ``surround`` or ``transport``."""
    closure: bool
    """Whether this robot saw closure last tick (what it told its neighbours)."""
    ticks: int
    """Ticks in the current mode."""


class RingMate(NamedTuple):
    """A ring neighbour: its id and the gap to it (m, surface to surface)."""

    id: str
    gap: float


class Cage(NamedTuple):
    """The cage as this robot sees it, in its own frame."""

    cx: float
    cy: float
    """Centre of the caged object, m."""
    radius: float
    """R, the ring radius, m."""
    rho: float
    """This robot's distance from the centre, m."""
    pred: RingMate | None
    """The clockwise ring neighbour."""
    succ: RingMate | None
    """The counter-clockwise ring neighbour."""
    closure: bool


def cage(percept: SensePacket, config: AgentConfig, p: CagingParams) -> Cage | None:
    """The cage round the nearest object in view (``None``: none in view)."""
    seen = seen_objects(percept.objects, config)
    if not seen:
        return None
    obj = min(seen, key=lambda o: math.hypot(o.x, o.y))
    r = config.robot.radius
    cx, cy = obj.x, obj.y
    radius = obj.radius + r + p.ring_margin
    rho = math.hypot(cx, cy)
    own = math.atan2(-cy, -cx)  # this robot's angle round the centre
    pred: tuple[float, RingMate] | None = None
    succ: tuple[float, RingMate] | None = None
    for n in percept.neighbours:
        nx, ny = n.distance * math.cos(n.bearing), n.distance * math.sin(n.bearing)
        if abs(math.hypot(nx - cx, ny - cy) - radius) > p.ring_band:
            continue
        d = math.remainder(math.atan2(ny - cy, nx - cx) - own, 2.0 * math.pi)
        mate = RingMate(n.id, n.distance - 2.0 * r)
        if d >= 0.0 and (succ is None or d < succ[0]):
            succ = (d, mate)
        elif d < 0.0 and (pred is None or d > pred[0]):
            pred = (d, mate)
    limit = p.closure_fraction * 2.0 * obj.radius
    closure = (pred is not None and succ is not None and abs(rho - radius) <= p.ring_band
               and pred[1].gap < limit and succ[1].gap < limit)
    return Cage(cx, cy, radius, rho, pred[1] if pred else None, succ[1] if succ else None,
                closure)


def _repulsion(percept: SensePacket, config: AgentConfig, p: CagingParams
               ) -> tuple[float, float]:
    """Away from neighbours nearer than ``repel_within`` (surface to surface)."""
    r = config.robot.radius
    vx = vy = 0.0
    for n in percept.neighbours:
        overlap = 2.0 * r + p.repel_within - n.distance
        if overlap > 0.0:
            vx -= p.k_repel * overlap * math.cos(n.bearing)
            vy -= p.k_repel * overlap * math.sin(n.bearing)
    return vx, vy


def approach(c: Cage, percept: SensePacket, config: AgentConfig, p: CagingParams
             ) -> tuple[float, float]:
    """Towards the ring at full speed, off close neighbours."""
    v = config.robot.max_speed
    rx, ry = _repulsion(percept, config, p)
    return clip_norm(v * c.cx / c.rho + rx, v * c.cy / c.rho + ry, v)


def surround(c: Cage, percept: SensePacket, config: AgentConfig, p: CagingParams,
             goal: float | None) -> tuple[float, float]:
    """The ring's field (radial, spreading, orbit, repulsion), plus the common
    translation towards the goal bearing ``goal`` when transporting."""
    ux, uy = -c.cx / c.rho, -c.cy / c.rho  # outward from the centre
    tx, ty = -uy, ux  # counter-clockwise
    radial = p.k_radial * (c.radius - c.rho)
    if goal is not None:
        # transporting: the ring only pulls in, never pushes off the objects, or
        # the robots behind them would stand where the two terms cancel
        radial = min(radial, 0.0)
    gap_succ = c.succ.gap if c.succ else c.radius
    gap_pred = c.pred.gap if c.pred else c.radius
    tangential = p.orbit_speed + p.k_spread * 0.5 * (gap_succ - gap_pred)
    rx, ry = _repulsion(percept, config, p)
    vx = radial * ux + tangential * tx + rx
    vy = radial * uy + tangential * ty + ry
    if goal is not None:
        vx += p.transport_speed * math.cos(goal)
        vy += p.transport_speed * math.sin(goal)
    return clip_norm(vx, vy, config.robot.max_speed)


def _mates_closed(c: Cage, inbox: Sequence[Message]) -> bool:
    """Whether both ring neighbours said closure in their last radio word."""
    if c.pred is None or c.succ is None:
        return False
    said = {m.sender: m.payload.get("cage") is True for m in inbox}
    return said.get(c.pred.id, False) and said.get(c.succ.id, False)


def next_mode(s: CagingState, c: Cage, inbox: Sequence[Message], p: CagingParams) -> str:
    """approach -> surround on reaching the ring's band (back beyond twice it);
    surround <-> transport on closure here and at both ring neighbours."""
    off = c.rho - c.radius
    if s.mode in (SEARCH, APPROACH):
        return APPROACH if off > p.approach_band else SURROUND
    if off > 2.0 * p.approach_band:
        return APPROACH
    return TRANSPORT if c.closure and _mates_closed(c, inbox) else SURROUND


class CagingController:
    """Every robot's caging program; see the module docstring."""

    def initial_state(self, config: AgentConfig) -> CagingState:
        return CagingState(SEARCH, False, 0)

    def step(self, state: CagingState, percept: SensePacket, config: AgentConfig
             ) -> tuple[CagingState, Command, Sequence[Payload]]:
        p = CagingParams.of(config)
        c = cage(percept, config, p)
        if c is None or c.rho < 1e-9:
            # nothing in view: turn in place to look (the object sensor has
            # neighbour_range; in a caging setup the robots start within it)
            mode = SEARCH
            cmd = Command(0.0, 0.5 * config.robot.max_turn_rate) if c is None else STOP
            closure = False
        else:
            mode = next_mode(state, c, percept.inbox, p)
            if mode == APPROACH:
                vx, vy = approach(c, percept, config, p)
            else:
                vx, vy = surround(c, percept, config, p,
                                  percept.goal_bearing if mode == TRANSPORT else None)
            cmd = drive(vx, vy, p.turn_gain, config)
            closure = c.closure
        ticks = state.ticks + 1 if mode == state.mode else 0
        return CagingState(mode, closure, ticks), cmd, ({"cage": closure},)

    def state_name(self, state: CagingState) -> str:
        return state.mode

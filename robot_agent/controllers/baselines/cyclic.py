"""The cyclic shift without obstacles: the paper's predecessor (Eoh et al.,
Robotica 2017), as section III and IV of the paper describe it.

Section IV names the three things the paper changed, and this is the
predecessor with none of them changed (a reconstruction, ``docs/baselines.md``):

1. *The VEDF origin is the next head robot*: a tail lines up one step
   (``Gains.advance``) ahead of its row's current head, along the team's
   heading gamma, from its range-and-bearing reading of that head, whatever
   stands there. (The paper: "the back of the head robot can be an
   obstacle ... the guider robot will collide with obstacles", Fig. 1(a).)
2. *Transitions by lining-up order*: no leader's orders. Every robot knows
   the roster (row and rank at t = 0), and the order of a row after k
   shifts is the roster's turned k times (the tail becomes the head): the
   guider at rank q is at place (q + k) mod m. The tail of each row sets
   off by itself when the leader has stopped for shift k, and reports its
   arrival; shift k is over when both rows' movers have arrived.
3. *Symmetric formation only*: both rows shift every cycle; the leader
   advances one step per cycle along a straight line to the goal (the
   predecessor assumes no obstacles: it plans no path round them), and, as
   the paper's leader does (``leader.guards.pusher_near``), only while the
   pusher is within the object chain plus ``lead_wait`` of it.

The radio carries one small flooded record, ``{"cs": [go, done1, done2],
"g": gamma}``: ``go`` the last shift the leader stopped for, ``done1`` and
``done2`` the last shift each row's mover finished (-1: none), each merged
by maximum, so every robot relays what it heard. The pusher is the paper's
own (:class:`~robot_agent.controllers.pusher.PusherController`): it pushes
while flanked on both sides, which is what the predecessor's pusher does.

Priors (``METHOD_PRIORS["cyclic-shift"]``): those of the paper's method,
the leader's own pose and the map (of which it uses the goal and the arena's
size only: its path is straight).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

from robot_agent.controllers._common import cached_gains, detected, neighbour, wrap
from robot_agent.controllers.guider import FIC, LINE, STOP_S, follow_in_contact, line_up
from robot_agent.controllers.leader.guards import pusher_near
from robot_agent.controllers.pusher import PusherController
from robot_agent.interfaces import AgentConfig, Command, Controller, Message, Payload, SensePacket

MOVING = "moving-to-the-goal"
KEY = "cs"

#: The leader's cruising speed, of max_speed: 0.5 (choice: it only ever
#: advances one step a cycle, and must stop within it).
LEAD_SPEED = 0.5
#: Its steering: rad/s per rad of heading error, and per metre off its line.
LEAD_K_HEADING = 2.0
LEAD_K_LATERAL = 4.0
#: E3G's s_eps for the predecessor's guiders, of r: 0.1 (the paper's guiders
#: use 0.3 r, ``s_eps_r``). Each head is placed from the one before, so each
#: arrival's error is handed on: measured on paper-no-obstacle, at 0.3 r the
#: movers stopped 3 cm short heading 0.3 rad inward, the rows crept 7 cm into
#: the corridor in six shifts and pinched O1 for good (120 s on); at 0.1 r
#: they stay within 1.4 cm of their lines.
S_EPS_R = 0.1


class Progress(NamedTuple):
    """The shifts as the team knows them: -1 for none yet."""

    go: int
    """The last shift the leader stopped for (its tails may set off)."""
    done1: int
    """The last shift row 1's mover finished."""
    done2: int
    """Row 2's."""

    def completed(self) -> int:
        """Shifts both rows have finished."""
        return min(self.done1, self.done2) + 1

    def done(self, row: int) -> int:
        return self.done1 if row == 1 else self.done2

    def merge(self, inbox: Sequence[Message]) -> tuple[Progress, float | None]:
        """Merged with what the inbox says, and the gamma it carries (if any)."""
        go, d1, d2, gamma = self.go, self.done1, self.done2, None
        for m in inbox:
            rec: Any = m.payload.get(KEY)
            if (isinstance(rec, list) and len(rec) == 3
                    and all(type(x) is int for x in rec)):
                go, d1, d2 = max(go, rec[0]), max(d1, rec[1]), max(d2, rec[2])
                g = m.payload.get("g")
                if isinstance(g, float) and math.isfinite(g):
                    gamma = g
        return Progress(go, d1, d2), gamma


NONE = Progress(-1, -1, -1)


def payload(p: Progress, gamma: float | None) -> dict[str, Any]:
    out: dict[str, Any] = {KEY: [p.go, p.done1, p.done2]}
    if gamma is not None:
        out["g"] = gamma
    return out


# ------------------------------------------------------------------ leader


@dataclass(frozen=True, slots=True)
class CyclicLeaderState:
    mode: str
    """``moving-to-the-goal`` or ``stop``."""
    gamma: float | None
    """The straight line's heading, map frame, rad (set on the first tick)."""
    origin: tuple[float, float]
    """Where the line starts: the leader's position at t = 0, m."""
    start: float
    """Along the line, m: where the current advance began."""
    progress: Progress
    ticks: int


def _room_ahead(x: float, y: float, gamma: float, config: AgentConfig) -> float:
    """Distance along gamma to the arena's border, m (the map's walls)."""
    smap = config.static_map
    if smap is None:
        return math.inf
    w, h = smap.size
    c, s = math.cos(gamma), math.sin(gamma)
    best = math.inf
    if c > 1e-9:
        best = min(best, (w - x) / c)
    if c < -1e-9:
        best = min(best, -x / c)
    if s > 1e-9:
        best = min(best, (h - y) / s)
    if s < -1e-9:
        best = min(best, -y / s)
    return best


class CyclicLeader:
    """The predecessor's leader: one step a cycle along a straight line."""

    def initial_state(self, config: AgentConfig) -> CyclicLeaderState:
        return CyclicLeaderState(MOVING, None, (0.0, 0.0), 0.0, NONE, 0)

    def state_name(self, state: CyclicLeaderState) -> str:
        return state.mode

    def step(self, state: CyclicLeaderState, percept: SensePacket, config: AgentConfig
             ) -> tuple[CyclicLeaderState, Command, Sequence[Payload]]:
        g = cached_gains(config)
        pose, smap = percept.pose, config.static_map
        if pose is None or smap is None:  # no localization: it cannot lead
            return state, Command(0.0, 0.0), ()
        s = state
        if s.gamma is None:
            s = replace(s, gamma=math.atan2(smap.goal[1] - pose.y, smap.goal[0] - pose.x),
                        origin=(pose.x, pose.y))
        gamma = s.gamma if s.gamma is not None else 0.0
        progress, _ = s.progress.merge(percept.inbox)
        c, sn = math.cos(gamma), math.sin(gamma)
        ox, oy = pose.x - s.origin[0], pose.y - s.origin[1]
        along, lateral = ox * c + oy * sn, -ox * sn + oy * c
        done = progress.completed()
        mode, start = s.mode, s.start
        if mode == MOVING and along >= start + g.advance - 0.005:
            mode, progress = STOP_S, progress._replace(go=max(progress.go, done))
        elif (mode == STOP_S and done > progress.go and pusher_near(percept, g)
              and _room_ahead(pose.x, pose.y, gamma, config) > g.advance + g.r + g.s_max):
            mode, start = MOVING, along
        cmd = Command(0.0, 0.0)
        if mode == MOVING:
            v = min(LEAD_SPEED * g.v_max, 2.0 * (start + g.advance - along) + 0.01)
            w = LEAD_K_HEADING * wrap(gamma - pose.theta) - LEAD_K_LATERAL * lateral
            cmd = Command(max(0.0, v), max(-g.w_max, min(g.w_max, w)))
        ticks = s.ticks + 1 if mode == s.mode else 0
        new = replace(s, mode=mode, start=start, progress=progress, ticks=ticks)
        return new, cmd, (payload(progress, gamma),)


# ------------------------------------------------------------------ guider


@dataclass(frozen=True, slots=True)
class CyclicGuiderState:
    mode: str
    """``stop``, ``following-in-contact`` or ``lining-up``."""
    row: int
    rank0: int
    """Its rank at t = 0 (0 at the head)."""
    size: int
    """Robots in its row."""
    progress: Progress
    gamma: float | None
    """The team's heading, as the leader's record carries it."""
    shift: int
    """The shift it is moving in (-1: none)."""
    head: str
    """The id of the head it lines up ahead of, during a shift."""
    lost: int
    ticks: int


def head_of(config: AgentConfig, row: int, size: int, completed: int) -> str:
    """The id at the head of ``row`` after ``completed`` shifts (lining-up order)."""
    rank = (-completed) % size
    for m in config.team:
        if m.role == "guider" and m.row == row and m.rank == rank:
            return m.id
    raise KeyError(f"no guider of row {row} at rank {rank}")


def _target(percept: SensePacket, head: str, gamma: float, advance: float
            ) -> tuple[float, float] | None:
    """The VEDF origin, one step ahead of ``head`` along gamma, from this
    robot in a map-oriented frame (None: the head out of reach)."""
    nb = neighbour(percept.neighbours, head)
    if nb is None:
        return None
    a = percept.heading + nb.bearing
    return (nb.distance * math.cos(a) + advance * math.cos(gamma),
            nb.distance * math.sin(a) + advance * math.sin(gamma))


class CyclicGuider:
    """The predecessor's guider: stop, following-in-contact, lining-up, by itself."""

    def initial_state(self, config: AgentConfig) -> CyclicGuiderState:
        me = config.member(config.robot_id)
        size = sum(1 for m in config.team if m.role == "guider" and m.row == me.row)
        return CyclicGuiderState(STOP_S, me.row, me.rank, size, NONE, None, -1, "", -1, 0)

    def state_name(self, state: CyclicGuiderState) -> str:
        return state.mode

    def _set_off(self, s: CyclicGuiderState, config: AgentConfig) -> CyclicGuiderState:
        """Its own E1G: the leader stopped for shift k, this guider is its row's tail."""
        k = s.progress.completed()
        if (s.mode == STOP_S and s.gamma is not None and s.size > 1 and s.progress.go >= k
                and s.progress.done(s.row) < k and (s.rank0 + k) % s.size == s.size - 1):
            return replace(s, mode=FIC, shift=k, head=head_of(config, s.row, s.size, k),
                           lost=-1, ticks=0)
        return s

    def step(self, state: CyclicGuiderState, percept: SensePacket, config: AgentConfig
             ) -> tuple[CyclicGuiderState, Command, Sequence[Payload]]:
        g = cached_gains(config)
        percept = detected(percept, g)
        progress, gamma = state.progress.merge(percept.inbox)
        s = self._set_off(replace(state, progress=progress,
                                  gamma=state.gamma if gamma is None else gamma), config)
        cmd = Command(0.0, 0.0)
        style = 1 if s.row == 1 else -1
        gam = s.gamma
        if s.mode != STOP_S and gam is not None:
            seen = min(percept.ranges) < g.s_max if percept.ranges else False
            s = replace(s, lost=0 if seen else (-1 if s.lost < 0 else s.lost + 1))
            t = _target(percept, s.head, gam, g.advance)
            if t is not None and s.mode == FIC and math.hypot(*t) < 2 * g.r + g.s_max:
                s = replace(s, mode=LINE, ticks=0)  # its own E2G
            if t is not None and s.mode == LINE and math.hypot(*t) < S_EPS_R * g.r:
                done = (s.progress._replace(done1=s.shift) if s.row == 1
                        else s.progress._replace(done2=s.shift))
                s = replace(s, mode=STOP_S, progress=done, shift=-1, ticks=0)  # E3G
            elif t is not None and s.mode == LINE:
                cmd = line_up(t[0], t[1], percept.heading, percept.v, percept.omega, gam, g,
                              config.dt)
            else:
                cmd = follow_in_contact(percept.ranges, config.robot.sensor_angles, style, g,
                                        s.lost, config.dt, percept.neighbours)
        s = replace(s, ticks=s.ticks + 1)
        return s, cmd, (payload(s.progress, s.gamma),)


def controller(role: str) -> Controller[Any]:
    """The predecessor's controller for ``role``."""
    if role == "leader":
        return CyclicLeader()
    if role == "guider":
        return CyclicGuider()
    return PusherController()

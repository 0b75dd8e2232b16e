"""The pusher robot's FSM (Fig. 4, Table I, Algorithm 3).

States: ``stop`` and ``pushing``; both events are the pusher's own.

A side is *flanked* when something stands beside the pusher on it: a range
ray within 50..150 deg on that side (nearer the front they see the object it
pushes) reads below s_max (a guider, an obstacle, a wall), or a guider's
range-and-bearing reading lies on that side within
``push_flank`` (centre to centre). The second clause is the "|p_i^G - p^P|"
term of E1P: right after a tail leaves, the next guider of the row stands
2r + eps ahead, 0.05 m beyond any ray's reach at s_max = 0.15 m.

* E2P (stop -> pushing): both sides flanked.
* E1P (pushing -> stop): a side not flanked (no guider nor obstacle there),
  which includes no guider near at all when no obstacle flanks either.
* Extra hold (not in Table I): while the leader's range-and-bearing reading is
  within the length of the object chain plus ``push_pack_slack``, the objects
  are packed against the leader; the pusher stands (state ``stop``) rather
  than crush them sideways out of the corridor.

Pushing (Alg. 3): forward at ``push_speed``, turning towards the side whose
reading is larger (the freer side: Alg. 3's counter-clockwise when the left
is free, clockwise when the right is), as a weak, clipped proportional law
on the difference of the side readings, plus a turn towards
b_L + clip(K (b_o - b_L), +-0.35 rad), b_o the bearing of the object ahead
(front rays), b_L the leader's (range and bearing). With K = 1 that is: keep
the object ahead dead ahead, but never head more than 0.35 rad off the
leader, so the chain is pushed towards the leader and the corridor's rows
keep it straight. (The textbook push-towards-a-goal law, b_o + K (b_o - b_L),
slides the pusher round behind the object instead. Tried with K = 1 on
three runs that failed at the time (two alternating-box layouts before
``plan_hug``, and the e-puck experiment with G4 killed at 60 s), it left
the farther object 3.0, 5.1 and 0.76 m from the goal instead of 0.79,
1.42 and 0.10 m.)
The centring turn never leans the chain further: while the pusher heads more
than ``push_lean`` off the leader's bearing, a centring turn away from the
leader counts for nothing (:func:`centring_turn`). The object-ahead term
holds whatever heading the centring turn gives, and a row's gap (one guider
dead, another cycling) reads as free (docs/history/2026-12-24-chain-lean.md).
With an object ahead the turn is bounded by the speed, |w| <= v /
``push_turn_radius``: an arc, never a pivot on the spot (a pivot pries the
object ahead, the e-puck team's small ball, out of the chain sideways).
When the leader is beyond range-and-bearing reach (a chain of three
objects is nearly as long as the reach, and longer once it buckles) the
same law holds with the compass direction in which the pusher last saw the
leader in place of its bearing. (Keeping the nearest object dead ahead
instead, it turned 62 deg off the corridor onto the rear object of a
buckled chain, drove it into a guider of the row and stood there pushing
for good.) Before it has ever seen the leader (the start: it drives up to
the objects) it keeps the object ahead dead ahead.

Wall orders (not in the paper): where the path runs 0.15 m or so from an
obstacle, the pusher's side rays may just miss it (s_max = 0.15 m from the
surface) while no guider fits between. The leader, whose map puts the
obstacle there, then orders the pusher (radio, hop by hop) to count that side
as flanked for the next ``run`` metres of its own travel (odometry).

Radio: every tick the pusher gossips its state and which of its sides are
flanked (``radio.PUSHER`` entry, with the number of the last wall order); the
guiders pass it on to the leader, which orders a guider to the unflanked
side (the leader's ``rear fill``) instead of waiting for a pusher that cannot
push. It relays the guiders' gossip and the
leader's orders too, as a guider does: a guider behind the formation may have
nobody else in radio reach.

Uses ``ranges``, ``neighbours`` and the gossip in ``inbox``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from robot_agent.controllers import radio
from robot_agent.controllers._common import (
    cached_gains,
    clamp,
    detected,
    min_over,
    sector,
    wrap,
)
from robot_agent.interfaces import AgentConfig, Command, Payload, SensePacket
from robot_agent.params import Gains

STOP_S = "stop"
PUSHING = "pushing"


@dataclass(frozen=True, slots=True)
class PusherState:
    mode: str
    """``stop`` or ``pushing``."""
    ticks: int
    gossip: radio.Table = ()
    """The team's state gossip, relayed like a guider does."""
    relayed: tuple[tuple[int, int], ...] = ()
    """Orders relayed recently (see ``radio.relay_orders``)."""
    wall_n: int = -1
    """Number of the last wall order (the leader's), -1 before any."""
    wall: int = 0
    """Flank bits of that order: sides an obstacle walls, by the leader's map."""
    wall_run: float = 0.0
    """How much further (odometry, m) those sides stay walled."""
    lead_dir: float | None = None
    """Map-frame (compass) direction to the leader when last in range-and-bearing
    reach; None before the first sighting."""


_SEC: dict[tuple[float, ...], tuple[tuple[int, ...], tuple[int, ...]]] = {}


def _sides(angles: Sequence[float]) -> tuple[tuple[int, ...], tuple[int, ...]]:
    key = tuple(angles)
    s = _SEC.get(key)
    if s is None:
        d = math.radians
        s = (sector(angles, d(50), d(150)), sector(angles, d(-150), d(-50)))
        _SEC[key] = s
    return s


def _object_bearing(ranges: Sequence[float], angles: Sequence[float], s_max: float
                    ) -> float | None:
    """Direction of the nearest thing within 30 deg of the front (the object
    being pushed), rad, interpolated between the two closest rays; None if none."""
    best_i, best = -1, s_max
    for i, a in enumerate(angles):
        if abs(wrap(a)) <= math.radians(30) and ranges[i] < best:
            best_i, best = i, ranges[i]
    if best_i < 0:
        return None
    # weight the rays that see it by closeness
    num = den = 0.0
    for i, a in enumerate(angles):
        if abs(wrap(a)) <= math.radians(30) and ranges[i] < s_max:
            wgt = (s_max - ranges[i]) ** 2
            num += wgt * wrap(a)
            den += wgt
    return num / den if den > 0 else wrap(angles[best_i])


def _towards(lead: float, obj: float | None, g: Gains) -> float:
    """The push heading (robot frame) for the leader's bearing ``lead``: the
    object ahead (bearing ``obj``) kept between the pusher and the leader,
    b_L + clip(K (b_o - b_L), +-0.35 rad)."""
    if obj is None:
        return lead
    return lead + clamp(g.push_align_gain * wrap(obj - lead), -0.35, 0.35)


def centring_turn(sl: float, sr: float, lead: float | None, g: Gains) -> float:
    """Alg. 3's turn towards the freer side (left reading ``sl``, right
    ``sr``), a weak clipped P law, except that it never leans the chain
    further: while the pusher heads more than ``push_lean`` off the leader's
    bearing ``lead`` (robot frame; None when never seen), a turn away from the
    leader counts for nothing."""
    w = clamp(g.push_center_gain * (sl - sr), -g.push_center_max, g.push_center_max)
    if lead is not None and abs(lead) > g.push_lean and w * lead < 0.0:
        return 0.0
    return w


def chain_length(config: AgentConfig) -> float:
    """Leader-to-pusher centre distance with the objects packed between them
    (eq. (1)): ``Gains.chain``."""
    return cached_gains(config).chain


def flanks(percept: SensePacket, config: AgentConfig, g: Gains
           ) -> tuple[bool, bool, float, float]:
    """(left flanked, right flanked, left reading, right reading)."""
    left_i, right_i = _sides(config.robot.sensor_angles)
    sl = min_over(percept.ranges, left_i, g.s_max)
    sr = min_over(percept.ranges, right_i, g.s_max)
    fl = sl < g.s_max
    fr = sr < g.s_max
    if not (fl and fr):
        lo = math.radians(20)
        for n in percept.neighbours:
            if n.id == "L" or n.distance > g.push_flank:
                continue
            sb = math.sin(n.bearing)
            if abs(n.bearing) < lo or abs(n.bearing) > math.pi - lo:
                continue
            if sb > 0:
                fl = True
            else:
                fr = True
    return fl, fr, sl, sr


class PusherController:
    def initial_state(self, config: AgentConfig) -> PusherState:
        return PusherState(STOP_S, 0)

    def state_name(self, state: PusherState) -> str:
        return state.mode

    def step(self, state: PusherState, percept: SensePacket, config: AgentConfig
             ) -> tuple[PusherState, Command, Sequence[Payload]]:
        g = cached_gains(config)
        percept = detected(percept, g)
        fl, fr, sl, sr = flanks(percept, config, g)
        mine, relay, relayed = radio.relay_orders(radio.PUSHER, percept.inbox, state.relayed,
                                                  percept.tick, g.retry_ticks)
        wall_n, wall = state.wall_n, state.wall
        wall_run = state.wall_run - abs(percept.v) * config.dt
        for o in mine:
            wo = radio.WallOrder.decode(o)  # None for a malformed order: ignored
            if wo is not None and wo.n > wall_n:
                wall_n, wall, wall_run = wo.n, wo.sides, wo.run
        if wall_run > 0.0:
            # an obstacle the rays cannot reach (just beyond s_max) but the
            # leader's map puts beside this side: it walls the side too
            fl = fl or bool(wall & radio.FLANK_LEFT)
            fr = fr or bool(wall & radio.FLANK_RIGHT)
        else:
            wall_run = 0.0
        lead = None
        for n in percept.neighbours:
            if n.id == "L":
                lead = n
        packed = lead is not None and lead.distance < chain_length(config) + g.push_pack_slack
        mode = PUSHING if (fl and fr and not packed) else STOP_S
        ticks = state.ticks + 1 if mode == state.mode else 0
        bits = (radio.FLANK_LEFT if fl else 0) | (radio.FLANK_RIGHT if fr else 0)
        own = radio.PusherReport(radio.CODES[mode], bits, wall_n, 0).entry()
        table = radio.merge_gossip(state.gossip, percept.inbox, own, g.dead_ticks)
        out = (radio.gossip_payload(table, g.dead_ticks), *relay)
        lead_dir = state.lead_dir if lead is None else wrap(percept.heading + lead.bearing)
        new = PusherState(mode, ticks, table, relayed, wall_n, wall, wall_run, lead_dir)
        if mode == STOP_S:
            return new, Command(0.0, 0.0), out
        lead_b = lead.bearing if lead is not None else (
            None if lead_dir is None else wrap(lead_dir - percept.heading))
        w = centring_turn(sl, sr, lead_b, g)
        obj = _object_bearing(percept.ranges, config.robot.sensor_angles, g.s_max)
        v = g.push_speed
        if lead is not None:
            w += g.push_leader_gain * wrap(_towards(lead.bearing, obj, g))
            if abs(lead.bearing) > 0.5 * math.pi:
                v = 0.0  # facing away from the leader: turn in place first
        elif lead_b is not None:
            # the leader beyond range-and-bearing reach (a long object chain):
            # towards where it was last seen (compass)
            w += g.push_leader_gain * wrap(_towards(lead_b, obj, g))
        elif obj is not None:
            # never seen the leader yet (at the start): keep the object dead ahead
            w += g.push_leader_gain * wrap(obj)
        w = clamp(w, -0.5 * g.w_max, 0.5 * g.w_max)
        if lead is not None:
            # slow down over the last stretch before the objects are packed
            gap = lead.distance - chain_length(config) - g.push_pack_slack
            v = min(v, max(0.2 * g.push_speed, 2.0 * gap))
        if obj is not None and v > 0.0:
            # against the objects, an arc, never a pivot: turning on the spot
            # pries the object ahead out of the chain sideways
            w = clamp(w, -v / g.push_turn_radius, v / g.push_turn_radius)
        return new, Command(v, w), out

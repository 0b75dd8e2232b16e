"""The guider robot's FSM (Fig. 4, Table I, Algorithms 1 and 2).

States: ``stop``, ``following-in-contact``, ``lining-up``.

* E1G (stop -> following-in-contact) and E2G (following-in-contact ->
  lining-up) are the leader's orders (Table I: commander Leader). They reach
  the guider hop by hop over the neighbour radio (``radio.relay_orders``);
  each carries the row (slot) to join, the side to keep the boundary on, the
  leader's target heading gamma and the VEDF rotation phi of eq. (8), both
  map-frame, so the guider needs only its compass and its range-and-bearing
  reading of ``L``.
* E3G (lining-up -> stop) is the guider's own: |p_self - p_k^L| < s_eps, with
  p_k^L of eq. (8) built from the range-and-bearing reading of the leader:
  p_k^L - p_self = d (cos(h + b), sin(h + b)) + (2r + eps)(cos(gamma -+ pi/2),
  sin(gamma -+ pi/2)) (row 1 on the leader's right: minus), h the compass
  heading, (d, b) the reading.

Following in contact (Alg. 1), per the order's ``style`` sigma (+1: the
boundary on the left, turning counter-clockwise when contact is lost, the
1st-row rule; -1: mirrored, the 2nd-row rule). With s the side reading
(minimum over the rays within 45..135 deg on the boundary side):

* nothing seen (all rays at s_max, or the boundary side empty): arc towards
  the boundary side (Alg. 1, first case), radius ``fic_lost_radius`` so the
  guider wraps round a robot's back or an obstacle's corner;
* s < s_desired: turn away; s_desired < s <= s_max: turn towards (Alg. 1,
  second and third cases), here as a proportional law sigma K (s - s_desired)
  instead of bang-bang, which would zig-zag at 20 Hz;
* something ahead (rays within 30 deg of the front below ``fic_front_block``,
  or rays 30..75 deg on the free side below ``fic_free_block``): turn in place away from the
  boundary. Not in Alg. 1, which assumes the guider never meets a robot head
  on; a tail starting behind its own row does. Counting the free side's
  diagonal makes a gap narrower than the robot plus s_desired on each side
  (the corridor's mouth behind the pusher) closed: the follower goes round
  it instead of into it.

The boundary is whatever the rays see: the row's robots, other guiders,
obstacles or walls (Alg. 1: "along the robot formation or surrounding
obstacles"). s_desired is chosen so that the follower cannot enter the
corridor between the rows (2 (r + s_desired) > corridor width).

With a lane in the order (the leader's route, as odometry offsets) the
follower steers along it instead (:func:`follow_lane`). One that has come
no nearer its waypoint for ``lane_stall`` (20 s) squeezes until it has
passed that waypoint: a heading is free with no margin beyond its body,
and the contact law stops bending it.
(A routed lane ran between two standing guiders 0.26 m apart, body to
body; wanting r + ``lane_margin`` beside each, the follower turned in place
there for the last 440 s of the run, and the leader waited for it.)

Lining-up (Alg. 2): the field of eq. (3) around p_k^L, rotated by phi;
the guider steers along +f (``vedf.approach_heading``), which brings it into
p_k^L heading phi, with the bang-bang tracker of eqs. (4)-(7) on a virtual
target at its own position moving along the field line at a speed ramped
down near the point. Within ``line_direct`` of the point it aims straight at
it (the field is singular at its origin). If the leader is out of
range-and-bearing reach it keeps following in contact.

No world position is used: the controller reads ``ranges``, ``neighbours``,
``heading``, ``v``/``omega`` and ``inbox`` only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from robot_agent.controllers import bangbang, radio, vedf
from robot_agent.controllers._common import (
    cached_gains,
    clamp,
    detected,
    min_over,
    neighbour,
    sector,
    wrap,
)
from robot_agent.interfaces import AgentConfig, Command, Neighbour, Payload, SensePacket
from robot_agent.params import Gains

STOP_S = "stop"
FIC = "following-in-contact"
LINE = "lining-up"

#: ``GuiderState.lost`` while the guider turns in place to the order's gamma
#: before following: a tail may have stopped facing anywhere (it arrived along
#: its field line), Alg. 1 assumes it faces along the row.
ALIGN = -2
#: Heading error, rad, at which the alignment ends.
ALIGN_TOL = 0.15


@dataclass(frozen=True, slots=True)
class GuiderState:
    mode: str
    """``stop``, ``following-in-contact`` or ``lining-up``."""
    row: int
    """The row the guider belongs to (1 right of the leader, 2 left)."""
    style: int
    """Boundary side while following in contact: +1 left (1st-row rule), -1 right."""
    target_row: int
    """The row whose reference point it lines up at (from the last order)."""
    gamma: float
    """Leader's target heading from the last order, map frame, rad."""
    phi: float
    """VEDF rotation from the last order, map frame, rad."""
    order_n: int
    """Number of the last order executed (-1: none)."""
    relayed: tuple[tuple[int, int], ...]
    """Orders relayed recently: (order number, tick)."""
    gossip: radio.Table
    ticks: int
    """Ticks spent in the current mode."""
    lost: int = -1
    """Ticks since the follower last saw anything (-1: not since the order;
    ``ALIGN``: still turning to the order's gamma)."""
    lane: tuple[tuple[float, float], ...] = ()
    """The lane of the last E1G order: waypoints, map-frame offsets from where
    the guider stood when it got the order, m (empty: plain Alg. 1)."""
    wp: int = 0
    """Index of the lane waypoint being steered for."""
    dx: float = 0.0
    """Odometry: map-frame displacement since the order (compass and speed), m."""
    dy: float = 0.0
    ref: str = "L"
    """The robot whose range-and-bearing reading anchors the reference point:
    ``L`` (eq. (8)'s p_k^L) or ``P`` (beside the pusher: a rear fill)."""
    auto: bool = False
    """The E1G order said: line up as soon as the lane's end is reached (a
    rear fill, out of the leader's sight)."""
    goal: tuple[float, float] | None = None
    """Rear fill: the point to line up at, in the lane's odometry offsets (the
    leader's map-checked estimate; the pusher's reading is used only when the
    order carries none)."""
    fix: tuple[float, float] | None = None
    """Lining up at a fixed point (odometry offsets) instead of at a moving
    robot's reading: a rear fill stands where the pusher was when it arrived,
    not chase it along an obstacle."""
    near: float = math.inf
    """Following a lane: the nearest it has come to its current waypoint, m."""
    stall: int = 0
    """Ticks since it last came 1 cm nearer its current waypoint; once at
    ``lane_stall`` it squeezes until the waypoint is passed."""


@dataclass(frozen=True, slots=True)
class _Sectors:
    """Index sets into the follower's synthetic ring (see :func:`_ring_angles`)."""

    angles: tuple[float, ...]
    cos: tuple[float, ...]
    sin: tuple[float, ...]
    n_real: int
    """The first ``n_real`` entries are the physical rays, in sensor order."""
    side_l: tuple[int, ...]
    side_r: tuple[int, ...]
    diag_l: tuple[int, ...]
    diag_r: tuple[int, ...]
    front: tuple[int, ...]
    free_l: tuple[int, ...]
    """The left diagonal: the free side of a follower keeping its boundary right."""
    free_r: tuple[int, ...]


_SECTORS: dict[tuple[float, ...], _Sectors] = {}

#: Spacing of the virtual rays added to a sparse ring, rad.
_GRID = math.radians(15.0)


def _ring_angles(angles: Sequence[float]) -> tuple[float, ...]:
    """The physical ray directions, then virtual ones filling every gap wider
    than 15 deg (the e-puck's eight IR leave 50-70 deg gaps on its sides).

    A virtual ray has no range reading of its own: it only sees the robots
    that the range-and-bearing board reports (``_synthetic``)."""
    out = [wrap(a) for a in angles]
    k = int(round(2 * math.pi / _GRID))
    for j in range(k):
        a = wrap(-math.pi + (j + 1) * _GRID)
        if all(abs(wrap(a - b)) > 0.5 * _GRID + 1e-9 for b in out[:len(angles)]):
            out.append(a)
    return tuple(out)


def _sectors(angles: Sequence[float]) -> _Sectors:
    key = tuple(angles)
    s = _SECTORS.get(key)
    if s is None:
        d = math.radians
        ring = _ring_angles(angles)
        s = _Sectors(
            angles=ring, cos=tuple(math.cos(a) for a in ring),
            sin=tuple(math.sin(a) for a in ring), n_real=len(angles),
            side_l=sector(ring, d(45), d(135)),
            side_r=sector(ring, d(-135), d(-45)),
            diag_l=sector(ring, d(20), d(60)),
            diag_r=sector(ring, d(-60), d(-20)),
            front=sector(ring, d(-30), d(30)),
            free_l=sector(ring, d(30), d(75)),
            free_r=sector(ring, d(-75), d(-30)),
        )
        _SECTORS[key] = s
    return s


def _synthetic(ranges: Sequence[float], sec: _Sectors, nbrs: Sequence[Neighbour], r: float,
               horizon: float, s_max: float) -> list[float]:
    """The follower's ring: each ray's reading, lowered to where it would meet
    the disc of a robot the range-and-bearing board reports, up to ``horizon``
    (surface to surface). Robots are the formation the follower keeps in
    contact with; this bridges the gaps between a row's robots, the blind
    sectors of a sparse ring, and a dead guider's body, all of which made a
    ray-only follower lose its row."""
    n = len(sec.angles)
    out = [horizon] * n
    for i in range(sec.n_real):
        v = ranges[i]
        if v < s_max:  # s_max reads "nothing seen"
            out[i] = v
    cs, sn = sec.cos, sec.sin
    rr = r * r
    for nb in nbrs:
        dist = nb.distance
        if dist - 2 * r >= horizon:
            continue
        px, py = dist * math.cos(nb.bearing), dist * math.sin(nb.bearing)
        for i in range(n):
            t = px * cs[i] + py * sn[i]
            if t <= 0.0:
                continue
            h = px * sn[i] - py * cs[i]
            if h * h >= rr:
                continue
            hit = t - math.sqrt(rr - h * h) - r
            if hit < out[i]:
                out[i] = max(0.0, hit)
    return out


def follow_in_contact(ranges: Sequence[float], angles: Sequence[float], sigma: int,
                      g: Gains, lost: int = 0, dt: float = 0.05,
                      nbrs: Sequence[Neighbour] = ()) -> Command:
    """Algorithm 1 (with the refinements of the module docstring) as a wheel command.

    ``lost``: ticks since anything was seen (-1: nothing yet since the order).
    ``nbrs``: the range-and-bearing readings (the robots the follower keeps
    contact with, seen up to ``fic_horizon``). With nothing within the
    horizon but a robot in range-and-bearing reach, the follower heads for a
    tangent point of the nearest one, on its boundary side (re-acquiring the
    formation); with nobody in reach, Alg. 1's arc, and after an arc of
    1.5 pi without finding anything, straight on (Alg. 1's last case)."""
    sec = _sectors(angles)
    s_max = g.s_max
    hz = g.fic_horizon
    ring = _synthetic(ranges, sec, nbrs, g.r, hz, s_max)
    front = min_over(ring, sec.front, hz)
    free_diag = min_over(ring, sec.free_r if sigma > 0 else sec.free_l, hz)
    if sigma > 0:
        side = min_over(ring, sec.side_l, hz)
        diag = min_over(ring, sec.diag_l, hz)
    else:
        side = min_over(ring, sec.side_r, hz)
        diag = min_over(ring, sec.diag_r, hz)
    if front < g.fic_front_block or free_diag < g.fic_free_block:
        return Command(0.0, -sigma * g.fic_turn_rate)
    near = min(side, diag * 0.8) if diag < hz else side
    if near >= hz * 0.999:
        best = None
        for nb in nbrs:
            if best is None or nb.distance < best.distance:
                best = nb
        if best is not None:
            # head for the tangent point that puts the robot on the boundary side
            off = math.asin(min(1.0, (2 * g.r + g.s_desired) / max(best.distance, 1e-9)))
            aim = wrap(best.bearing - sigma * off)
            w = clamp(2.0 * aim, -g.fic_turn_rate, g.fic_turn_rate)
            return Command(g.fic_speed * max(0.0, math.cos(aim)), w)
        v = g.fic_lost_speed
        w = v / g.fic_lost_radius
        if lost < 0 or lost * dt * w > 1.5 * math.pi:
            return Command(g.fic_speed, 0.0)
        return Command(v, sigma * w)
    if near > s_max:
        # beyond the rays' reach, within the horizon: Alg. 1's arc towards the
        # boundary, ended as soon as the boundary is within s_max again
        v = g.fic_lost_speed
        return Command(v, sigma * v / g.fic_lost_radius)
    w = sigma * clamp(g.fic_gain * (near - g.s_desired), -g.fic_turn_rate, g.fic_turn_rate)
    v = g.fic_speed * (1.0 - 0.5 * abs(w) / g.w_max)
    return Command(v, w)


def _free(ring: Sequence[float], sec: _Sectors, a: float, r: float, margin: float,
          look: float) -> bool:
    """True if a disc of radius r moving along direction ``a`` (robot frame)
    meets no ring hit within ``look`` of its surface, passing each one with
    ``margin`` to spare."""
    ca, sa = math.cos(a), math.sin(a)
    for i, rho in enumerate(ring):
        d = r + rho
        px, py = d * sec.cos[i], d * sec.sin[i]
        along = px * ca + py * sa
        if along <= -0.3 * r or along > r + look:
            continue
        if abs(px * sa - py * ca) < r + margin:
            return False
    return True


def _taken(ex: float, ey: float, heading: float, nbrs: Sequence[Neighbour],
           room: float) -> bool:
    """A robot the range-and-bearing board reads stands within ``room`` of the
    point (ex, ey) (map-frame offset from this guider): a waypoint nobody can
    reach. A guider killed in a lane lies there for good; the next one sent
    along the lane would circle round it for ever, going back for the
    waypoint it passed on the body's far side."""
    c, s = math.cos(heading), math.sin(heading)
    px, py = c * ex + s * ey, -s * ex + c * ey  # robot frame
    return any(math.hypot(n.distance * math.cos(n.bearing) - px,
                          n.distance * math.sin(n.bearing) - py) < room for n in nbrs)


def follow_lane(ranges: Sequence[float], angles: Sequence[float], sigma: int, g: Gains,
                lane: Sequence[tuple[float, float]], wp: int, dx: float, dy: float,
                heading: float, nbrs: Sequence[Neighbour] = (), omega: float = 0.0,
                squeeze: bool = False) -> tuple[Command, int]:
    """Following in contact along the lane the leader gave (see the module docstring).

    (dx, dy): odometry displacement since the order; ``lane`` waypoints are
    offsets from the same origin. Steers for waypoint ``wp`` (moving on once
    within ``lane_tol`` or past it), bends the heading with Alg. 1's contact
    law on the boundary side (``sigma``), and takes the free direction
    nearest that heading when something stands in the way. Holds still at
    the lane's end (the leader's lining-up order comes from there). With
    ``squeeze`` (stalled: see ``GuiderState.stall``) a heading is free with
    no margin beyond the body and the contact law does not bend it. Returns
    the command and the waypoint index."""
    sec = _sectors(angles)
    n = len(lane)
    while wp < n - 1:
        ax, ay = lane[wp]
        bx, by = lane[wp + 1]
        ex, ey = bx - ax, by - ay
        L2 = ex * ex + ey * ey
        t = ((dx - ax) * ex + (dy - ay) * ey) / L2 if L2 > 1e-12 else 1.0
        near = math.hypot(ax - dx, ay - dy)
        if near < g.lane_tol or (t > 0.0 and near < 2.5 * g.lane_tol) \
                or _taken(ax - dx, ay - dy, heading, nbrs, 2 * g.r):
            wp += 1
        else:
            break
    tx, ty = lane[wp][0] - dx, lane[wp][1] - dy
    dist = math.hypot(tx, ty)
    if wp == n - 1 and dist < g.lane_tol:
        return Command(0.0, 0.0), wp
    hz = g.fic_horizon
    ring = _synthetic(ranges, sec, nbrs, g.r, hz, g.s_max)
    want = wrap(math.atan2(ty, tx) - heading)
    if sigma > 0:
        side = min(min_over(ring, sec.side_l, hz), 0.8 * min_over(ring, sec.diag_l, hz))
    else:
        side = min(min_over(ring, sec.side_r, hz), 0.8 * min_over(ring, sec.diag_r, hz))
    margin = 0.0 if squeeze else g.lane_margin
    if side < g.s_max and not squeeze:
        # Alg. 1's contact law as a bend of the lane heading: away when nearer
        # than s_desired, towards (gently) when beyond it
        want = wrap(want + sigma * clamp(g.lane_contact * (side - g.s_desired) / g.s_max,
                                         -0.8, 0.25))
    look = min(dist, g.lane_look)
    pick = None
    if _free(ring, sec, want, g.r, margin, look):
        pick = want
    else:
        step = math.radians(10.0)
        for j in range(1, 13):
            for a in (want - sigma * j * step, want + sigma * j * step):
                if _free(ring, sec, a, g.r, margin, look):
                    pick = a
                    break
            if pick is not None:
                break
    if pick is None:
        return Command(0.0, -sigma * g.fic_turn_rate), wp
    err = wrap(pick)
    if abs(err) > 0.8 * math.pi:
        # (nearly) behind: keep turning the way we already turn, else away from
        # the boundary; a P law would flip sign at +-pi every tick
        turn = omega if abs(omega) > 0.1 else -float(sigma)
        w = math.copysign(g.fic_turn_rate, turn)
    else:
        w = clamp(g.lane_turn_gain * err, -g.fic_turn_rate, g.fic_turn_rate)
    v = g.fic_speed * max(0.0, math.cos(err)) ** 2
    if wp == n - 1:
        v = min(v, max(0.3 * g.fic_speed, 2.0 * dist))  # brake into the lane's end
    return Command(v, w), wp


def slot_relative(d: float, b: float, heading: float, gamma: float, row: int,
                  offset: float) -> tuple[float, float]:
    """p_k^L - p_self in a map-oriented frame centred on the guider (eq. (8)).

    (d, b): range and bearing of the leader; heading: compass; gamma: the
    leader's target heading; row 1 is on the leader's right."""
    side = -0.5 * math.pi if row == 1 else 0.5 * math.pi
    return (d * math.cos(heading + b) + offset * math.cos(gamma + side),
            d * math.sin(heading + b) + offset * math.sin(gamma + side))


def line_up(sx: float, sy: float, heading: float, v: float, omega: float, phi: float,
            g: Gains, dt: float) -> Command:
    """Algorithm 2: follow +f of eq. (3) round (sx, sy) (rotation phi) with eqs. (4)-(7)."""
    dist = math.hypot(sx, sy)
    if dist < g.line_direct:
        want = math.atan2(sy, sx)
    else:
        lx, ly = vedf.to_local(0.0, 0.0, sx, sy, phi)
        want = vedf.from_local_angle(vedf.approach_heading(lx, ly, g.alpha), phi)
    e = math.remainder(want - heading, 2 * math.pi)
    ce = math.cos(e)
    v_des = g.line_speed * min(1.0, dist / g.line_slow_dist)
    v_des = max(v_des, 0.15 * g.line_speed)
    target = bangbang.Target(0.0, 0.0, want, v_des * max(0.0, ce) ** 2, 0.0)
    limits = bangbang.Limits(g.v_max, g.w_max, g.a_max, g.al_max)
    vc, wc = bangbang.track(0.0, 0.0, heading, v, omega, target, limits, dt, g.line_c)
    vc = max(0.0, min(vc, v_des * max(0.0, ce)))
    return Command(vc, wc)


def _take_order(s: GuiderState, p: Payload) -> GuiderState:
    """The state after an order for this guider (a newer one than it executed)."""
    if p["n"] <= s.order_n:
        return s
    o = radio.Order.decode(p)
    if o is None:
        return s
    if o.cmd == "fic":
        return replace(s, mode=FIC, style=o.style, target_row=o.row, gamma=o.gamma, phi=o.phi,
                       order_n=o.n, ticks=0, lost=-1 if o.lane else ALIGN, lane=o.lane, wp=0,
                       dx=0.0, dy=0.0, ref=o.ref, auto=o.auto, goal=o.goal, fix=None,
                       near=math.inf, stall=0)
    return replace(s, mode=LINE, target_row=o.row, gamma=o.gamma, phi=o.phi, order_n=o.n,
                   ticks=0, ref=o.ref, fix=None)


def _lane_end(s: GuiderState, percept: SensePacket, g: Gains) -> GuiderState:
    """A self-lining order's own E2G: at the lane's end, line up beside its
    ref, at the order's estimate of the point (or, without one, the point its
    reading of the ref gives now)."""
    ex, ey = s.lane[-1]
    if not (s.wp >= len(s.lane) - 1 and math.hypot(ex - s.dx, ey - s.dy) < g.lane_tol):
        return s
    fix = s.goal
    rnb = neighbour(percept.neighbours, s.ref)
    if rnb is not None:
        fx, fy = slot_relative(rnb.distance, rnb.bearing, percept.heading, s.gamma,
                               s.target_row, 2 * g.r + g.eps)
        at = (s.dx + fx, s.dy + fy)
        # the leader's estimate is checked clear on its map, the
        # reading is not: a pusher that moved on along an obstacle
        # would put the point into it. The reading only when the
        # order has no estimate.
        if fix is None:
            fix = at
    return replace(s, mode=LINE, ticks=0, fix=fix)


def _lining_up(s: GuiderState, percept: SensePacket, config: AgentConfig, g: Gains
               ) -> tuple[GuiderState, Command]:
    """Lining-up (VEDF towards the reference point) until E3G; following in
    contact while the ref is out of sight."""
    lead = neighbour(percept.neighbours, s.ref)
    if s.fix is not None:
        # a fixed point, tracked by odometry
        lead = Neighbour(s.ref, 0.0, 0.0)
    if lead is None:
        return s, follow_in_contact(percept.ranges, config.robot.sensor_angles, s.style, g,
                                    s.lost, config.dt, percept.neighbours)
    off = 2 * g.r + g.eps
    if s.fix is not None:
        sx, sy = s.fix[0] - s.dx, s.fix[1] - s.dy
    else:
        sx, sy = slot_relative(lead.distance, lead.bearing, percept.heading,
                               s.gamma, s.target_row, off)
    dist = math.hypot(sx, sy)
    behind = (sx * math.cos(percept.heading) + sy * math.sin(percept.heading)) < 0
    if dist < g.s_eps or (dist < 2 * g.s_eps and behind):
        # E3G: at the reference point; it is now the head of its row.
        return replace(s, mode=STOP_S, row=s.target_row, ticks=0), Command(0.0, 0.0)
    return s, line_up(sx, sy, percept.heading, percept.v, percept.omega, s.phi, g, config.dt)


def _on_lane(s: GuiderState, percept: SensePacket, config: AgentConfig, g: Gains
             ) -> tuple[GuiderState, Command]:
    """Following the order's lane, waypoint by waypoint; a follower that
    gets no nearer its waypoint for ``lane_stall_ticks`` squeezes on."""
    cmd, wp = follow_lane(percept.ranges, config.robot.sensor_angles, s.style, g, s.lane, s.wp,
                          s.dx, s.dy, percept.heading, percept.neighbours, percept.omega,
                          s.stall >= g.lane_stall_ticks)
    d = math.hypot(s.lane[wp][0] - s.dx, s.lane[wp][1] - s.dy)
    if wp != s.wp:
        s = replace(s, wp=wp, near=d, stall=0)
    elif s.stall >= g.lane_stall_ticks:
        pass  # squeezing, until the next waypoint
    elif d < s.near - 0.01:
        s = replace(s, near=d, stall=0)
    else:
        s = replace(s, stall=s.stall + 1)
    return s, cmd


class GuiderController:
    """The guider's controller (see the module docstring)."""

    def initial_state(self, config: AgentConfig) -> GuiderState:
        m = config.member(config.robot_id)
        return GuiderState(
            mode=STOP_S, row=m.row, style=1 if m.row == 1 else -1, target_row=m.row,
            gamma=0.0, phi=0.0, order_n=-1, relayed=(), gossip=(), ticks=0,
        )

    def state_name(self, state: GuiderState) -> str:
        return state.mode

    def step(self, state: GuiderState, percept: SensePacket, config: AgentConfig
             ) -> tuple[GuiderState, Command, Sequence[Payload]]:
        g = cached_gains(config)
        percept = detected(percept, g)
        me = config.robot_id
        mine, relay, relayed = radio.relay_orders(me, percept.inbox, state.relayed,
                                                  percept.tick, g.retry_ticks)
        s = state
        for o in mine:
            s = _take_order(s, o)
        angles = config.robot.sensor_angles
        cmd_out = Command(0.0, 0.0)
        if s.mode != STOP_S:
            # odometry: the lane is in offsets from where the order found us
            step_len = percept.v * config.dt
            s = replace(s, dx=s.dx + step_len * math.cos(percept.heading),
                        dy=s.dy + step_len * math.sin(percept.heading))
        aligning = s.mode == FIC and s.lost == ALIGN
        if aligning:
            err = math.remainder(s.gamma - percept.heading, 2 * math.pi)
            if abs(err) < ALIGN_TOL:
                s = replace(s, lost=-1)
                aligning = False
        if s.mode != STOP_S and not aligning:
            seen = min(percept.ranges) < g.s_max if percept.ranges else False
            s = replace(s, lost=0 if seen else (-1 if s.lost < 0 else s.lost + 1))
        if s.mode == FIC and s.auto and s.lane and not aligning:
            s = _lane_end(s, percept, g)
        if s.mode == LINE:
            s, cmd_out = _lining_up(s, percept, config, g)
        elif aligning:
            err = math.remainder(s.gamma - percept.heading, 2 * math.pi)
            cmd_out = Command(0.0, clamp(3.0 * err, -g.fic_turn_rate, g.fic_turn_rate))
        elif s.mode == FIC and s.lane:
            s, cmd_out = _on_lane(s, percept, config, g)
        elif s.mode == FIC:
            cmd_out = follow_in_contact(percept.ranges, angles, s.style, g, s.lost, config.dt,
                                           percept.neighbours)
        # the row field: its row, or while it travels the row it is bound for
        own = radio.Entry(me, radio.CODES[s.mode], s.row if s.mode == STOP_S else s.target_row,
                          s.order_n, 0)
        table = radio.merge_gossip(s.gossip, percept.inbox, own, g.dead_ticks)
        s = replace(s, relayed=relayed, gossip=table, ticks=s.ticks + 1)
        outbox: list[Payload] = [radio.gossip_payload(table, g.dead_ticks)]
        outbox.extend(relay)
        return s, cmd_out, outbox

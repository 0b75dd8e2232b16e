"""Side and pusher guards: is a side guarded, walled by an obstacle, without room for a guider;
how far the leader may get ahead of the pusher."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from robot_agent.controllers import planner
from robot_agent.controllers._common import sector
from robot_agent.controllers.formation import SIDES, Point, Rows, Side, row_sign
from robot_agent.interfaces import AgentConfig, SensePacket, StaticMap
from robot_agent.params import Gains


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
        a = gamma - theta + row_sign(k + 1) * 0.5 * math.pi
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


def no_guider_fits(smap: StaticMap, p: Point, g: Gains) -> bool:
    """The map leaves a guider standing at ``p`` less than ``lane_clear``
    (clearance below r + lane_clear): the leader's test for a slot that is
    the obstacle's, and for a pusher's side an obstacle walls."""
    return planner.clearance(smap, p[0], p[1]) < g.r + g.lane_clear


#: How far ahead (m) a wall order's run is looked for on the map.
WALL_LOOK = 4.0


def pusher_near(percept: SensePacket, g: Gains) -> bool:
    """The pusher (range and bearing) is within the object chain plus ``lead_wait``."""
    for n in percept.neighbours:
        if n.id == "P":
            return n.distance <= g.chain + g.lead_wait
    return False


def lead_reach(rows: Rows, g: Gains) -> float:
    """How far ahead of the pusher the leader may ever get: the object chain
    plus ``lead_wait`` plus one full row."""
    n_row = max(len(rows[0]), len(rows[1]), 1)
    return g.chain + g.lead_wait + n_row * (2 * g.r + g.eps)


def pusher_unflanked(rows: Rows, est: dict[str, Point],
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
    if math.hypot(x - push[0], y - push[1]) > lead_reach(rows, g):
        return False
    return model_free_side(rows, est, push, gamma, config, g) is not None


def walled_run(smap: StaticMap, push: Point, gamma: float, side: Side, config: AgentConfig,
               g: Gains) -> float:
    """How far along gamma from ``push`` an obstacle on the map walls the
    pusher's ``side``: the gap between the pusher's side and it
    is narrower than any object and than a guider, or the point a slot
    out (2r + eps, where a guider would stand) keeps less than r +
    ``lane_clear`` from it, as the leader's own slot test has it (no
    guider fits there: a box 0.35 m off the path, beyond the pusher's
    rays, left the pusher waiting beside it for ever); from where the
    pusher stands or from up to one slot ahead of it (the objects it
    pushes are beside the obstacle already: before a triangle's apex the
    pusher's side had 0.22 m, too narrow for a guider's lane and beyond
    its rays, and the wall began 0.1 m on); 0 if it is not walled there."""
    sk = side.sign
    gap = min([2 * g.r, *(2 * o for o in config.object_radii)])
    step = 0.5 * g.r
    ux, uy = math.cos(gamma), math.sin(gamma)
    nx, ny = sk * -uy, sk * ux
    slot = 2 * g.r + g.eps

    def walled(d: float) -> bool:
        px, py = push[0] + d * ux + g.r * nx, push[1] + d * uy + g.r * ny
        if planner.clearance(smap, px, py) < gap:
            return True
        return no_guider_fits(smap, (push[0] + d * ux + slot * nx,
                                      push[1] + d * uy + slot * ny), g)

    d = 0.0
    while not walled(d):
        d += step
        if d > 2 * g.r + g.eps + 1e-9:
            return 0.0
    while d < WALL_LOOK and walled(d):
        d += step
    return d


def model_free_side(rows: Rows, est: dict[str, Point],
                    push: Point, gamma: float, config: AgentConfig, g: Gains
                    ) -> Side | None:
    """The first side (row 1's first) on which, by the model, no guider of that
    row stands within ``push_flank`` of the pusher and the map has no
    obstacle; None if both are flanked."""
    off = 2 * g.r + g.eps
    for side in SIDES:
        sk = side.sign
        fx = push[0] + sk * off * -math.sin(gamma)
        fy = push[1] + sk * off * math.cos(gamma)
        if any(math.hypot(est[i][0] - fx, est[i][1] - fy) < g.push_flank - off
               for i in rows[side.index] if i in est):
            continue
        smap = config.static_map
        if smap is not None and planner.clearance(smap, fx, fy) < g.r + g.s_max:
            continue
        return side
    return None


def sole_flank(mine: Sequence[str], est: dict[str, Point], push: Point, x: float,
               y: float, gamma: float, row: int, smap: StaticMap | None, g: Gains
               ) -> str | None:
    """The guider of ``mine`` (row ``row``) without which the pusher, by the
    model, finds the row's side free somewhere on its way from ``push`` to
    where the objects pack against the leader (``Gains.chain`` behind it): no
    other guider of the row within ``push_flank`` of it, 20 deg or more
    off its heading (as the pusher counts one), and no obstacle within a
    guider's width (2r) of its side; None if it has no such one, or if
    two guiders each stand alone there somewhere on the way."""
    sk = row_sign(row)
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

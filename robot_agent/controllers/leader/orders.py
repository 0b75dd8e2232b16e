"""Algorithm 4's orders: the leader's mode changes (E1L, E2L), wall orders,
the cyclic shift, lining-up, and the outbox."""

from __future__ import annotations

import math
from dataclasses import replace

from robot_agent.controllers import radio
from robot_agent.controllers.formation import SIDES, Side, slot_map
from robot_agent.controllers.leader.guards import (
    lead_reach,
    pusher_near,
    pusher_unflanked,
    walled_run,
)
from robot_agent.controllers.leader.lanes import choose_phi
from robot_agent.controllers.leader.state import MOVE, STOP_S, LeaderState, Pick, Traveller
from robot_agent.controllers.leader.tactics.shift import scan_slot
from robot_agent.controllers.leader.tick import Tick
from robot_agent.interfaces import Payload


def e2l(t: Tick) -> str:
    """The mode after E2L and the leader's own stops. E2L (moving -> stop): a
    side is not guarded, or the path's end. Resynchronise the rows: if the
    other side's head is about to leave its slot too, creep on until it has,
    so both tails go together (as at 26 s in the paper's Fig. 5). Never run
    away from the objects it leads; never go on alone (:func:`radio_alone`)."""
    g, mode, guard = t.g, t.mode, t.guard
    if mode == MOVE and (t.done or not (guard[0] and guard[1])):
        k = 0 if guard[0] else 1  # the guarded side, if any
        if t.done or not (guard[0] or guard[1]) or not t.robot_in[k] \
                or t.rem[k] > g.resync * g.advance or t.obst[k]:
            mode = STOP_S
    push = t.push_last
    if mode == MOVE and push is not None and \
            math.hypot(t.x - push[0], t.y - push[1]) > lead_reach(t.rows, g):
        mode = STOP_S
    if mode == MOVE and t.alone:
        mode = STOP_S
    return mode


def e1l(t: Tick, pick: Pick | None, creep: int) -> bool:
    """E1L (stop -> moving): both sides guarded, nobody lining up, no tactic
    holding, and (our guard, not in Table I) the pusher within the object
    chain plus ``lead_wait``, or the model says it cannot push anyway."""
    return t.mode == STOP_S and not t.done and t.both_guarded and not t.alone \
        and not any(tr.phase == "line" for tr in t.travellers) and not t.rear_busy \
        and pick is None and not creep and not t.searching \
        and (pusher_near(t.percept, t.g)
             or pusher_unflanked(t.rows, t.est, t.push_last, t.x, t.y, t.gamma, t.config, t.g))


def wall_order(t: Tick, pick: Pick | None, n: int) -> tuple[radio.WallOrder | None, int]:
    """The wall order to send, and the next order number: the last one until
    the pusher acknowledges it; else a new one (number ``n``) for the sides
    the pusher finds free (it stands) that an obstacle on the map walls, just
    beyond its rays' reach."""
    wall, rep, pf, push, smap = t.s.wall, t.report, t.p_flank, t.push_last, t.smap
    if wall is not None and rep is not None and rep.wall_n >= wall.n:
        wall = None
    if wall is None and not (pick is not None and pick.kind == "gather") and pf is not None \
            and rep is not None and rep.stopped and push is not None and smap is not None:
        sides, run = 0, math.inf
        for side in SIDES:
            d = 0.0 if pf[side.index] else walled_run(smap, push, t.gamma, side, t.config, t.g)
            if d > 0.0:
                sides |= radio.FLANK_RIGHT if side is Side.RIGHT else radio.FLANK_LEFT
                run = min(run, d)
        if sides:
            wall = radio.WallOrder(n, sides, run)
            n += 1
    return wall, n


def shift_orders(t: Tick, phis: list[float], n: int) -> int:
    """The cyclic shift (Alg. 4): for each side that is not guarded, a guider
    to follow in contact to its slot (:func:`pick_slot`); returns the next
    order number. Two followers never share a lane, but one may chase a
    guider of the lane's own row that crosses the leader's front."""
    busy: set[str] = set(t.unheard)
    lanes: set[int] = set()
    chase: set[int] = set()
    for side in SIDES:
        k = side.index
        if t.guard[k]:
            continue
        pick = t.first_pick[k]  # what sense_sides found with nobody else sent
        if busy - t.unheard or lanes or chase:  # the other side sent one: ask again
            pick, _ = scan_slot(t.rows, t.est, side, t.x, t.y, t.gamma, t.smap, t.g, busy,
                                lanes, t.push_last, chase, t.keep(), t.budget)
        if pick is None:
            continue
        gid, style, lane = pick
        busy.add(gid)
        lanes.add(style)
        if style != side.style:
            lanes.add(0)
            if gid in t.rows[0 if style > 0 else 1]:
                chase.add(style)
        t.travellers.append(Traveller(gid, k + 1, style, "fic", n, phis[k], t.tick, lane))
        n += 1
    return n


def lineup_orders(t: Tick, phis: list[float], n: int) -> int:
    """E2G: a follower the leader sees within ``lineup_order`` of its slot is
    ordered to line up, with the VEDF rotation :func:`choose_phi` gives;
    returns the next order number. One it has seen standing still for
    ``dead_after`` (its lane ended short, the leader moved on) from twice
    that reach."""
    g, x, y, th = t.g, t.x, t.y, t.th
    off = 2 * g.r + g.eps
    nbrs = {nb.id: nb for nb in t.percept.neighbours}
    upd: list[Traveller] = []
    for tr in t.travellers:
        nb = nbrs.get(tr.id)
        if tr.phase == "fic" and nb is not None and not tr.rear:
            px = x + nb.distance * math.cos(th + nb.bearing)
            py = y + nb.distance * math.sin(th + nb.bearing)
            sx, sy = slot_map(x, y, t.gamma, tr.row, off)
            moved = tr.seen is None or math.hypot(px - tr.seen[0], py - tr.seen[1]) \
                > 0.05 * g.r
            tr = replace(tr, seen=(px, py), still=0 if moved else tr.still + 1)
            reach = g.lineup_order
            if tr.still > g.dead_ticks:
                reach = 2.0 * g.lineup_order
            if math.hypot(px - sx, py - sy) < reach:
                phi = choose_phi(t.smap, sx, sy, px, py, t.gamma, tr.row, g)
                phis[tr.row - 1] = phi
                tr = replace(tr, phase="line", n=n, phi=phi)
                n += 1
        upd.append(tr)
    t.health.travellers = upd
    return n


def pending(t: Tick) -> list[Payload]:
    """The orders not yet acknowledged by their guider's gossip, repeated every tick."""
    est = t.est
    out: list[Payload] = []
    for tr in t.travellers:
        e = radio.entry(t.table, tr.id)
        if e is not None and e.n >= tr.n:
            continue
        goal = None
        if tr.rear and tr.id in est:
            goal = (tr.target[0] - est[tr.id][0], tr.target[1] - est[tr.id][1])
        out.append(radio.Order(tr.id, tr.n, tr.phase, tr.row, tr.style, t.gamma, tr.phi,
                               tr.lane if tr.phase == "fic" else (),
                               "P" if tr.rear and not tr.ahead else "L", tr.rear,
                               goal).encode())
    return out


def beacon(s: LeaderState) -> Payload:
    """The leader's beacon (see :mod:`robot_agent.controllers.radio`)."""
    line = [tr for tr in s.travellers if tr.phase == "line"]
    phi = line[0].phi if line else s.phis[1]
    return {"kind": "leader", "gamma": float(s.gamma), "phi": float(phi),
            "phi1": float(s.phis[0]), "phi2": float(s.phis[1]), "mode": s.mode}

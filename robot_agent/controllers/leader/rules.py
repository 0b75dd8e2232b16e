"""The leader's hold tactics in one priority order (``TACTICS``), each a rule
``rule(tick) -> Pick | None``; ``docs/leader.md`` has one section per tactic.

In ``stop`` the leader tries them in order; the first that picks a guider
*holds* the leader (no E1L) and, once nobody travels and every guider stands,
its pick is ordered. When none picks (or its pick may not be ordered yet),
the cyclic shift of Alg. 4
(:func:`~robot_agent.controllers.leader.orders.shift_orders`) fills the
slots of the sides that are not guarded.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from robot_agent.controllers._common import wrap
from robot_agent.controllers.formation import SIDES, Point, Side
from robot_agent.controllers.leader.guards import pusher_near
from robot_agent.controllers.leader.state import STOP_S, Pick, RearPick
from robot_agent.controllers.leader.tactics.alternating import (
    pick_creep,
    pick_gather,
    scan_ahead,
)
from robot_agent.controllers.leader.tactics.rear import scan_rear, scan_rear_route
from robot_agent.controllers.leader.tactics.shift import CANDIDATES_COST, ROUTE_COST, Budget
from robot_agent.controllers.leader.tick import Tick
from robot_agent.interfaces import StaticMap

Tactic = Callable[[Tick], Pick | None]


def _stopped_on_the_way(t: Tick) -> bool:
    """In ``stop`` short of the path's end, both sides guarded, not alone,
    no rear fill under way, the pusher seen and a map: where the alternating
    boxes' tactics apply."""
    return t.mode == STOP_S and not t.done and t.both_guarded and not t.alone \
        and not t.rear_busy and t.push_last is not None and t.smap is not None


def rear_fill(t: Tick) -> Pick | None:
    """The pusher stands with a side free and that side's row ends ahead of
    it: the other row's tail goes to a point beside the pusher (or the row's
    own rearmost guider falls back). Ordered once both sides are guarded, or
    at the path's end. Its search takes the tick's budget and goes on over
    the next ticks where that runs out; the leader holds meanwhile (no E1L)."""
    if t.mode != STOP_S or t.want_rear is None or t.push_last is None or t.rear_busy:
        return None
    side = t.want_rear
    routed = t.nolane[side.index] and t.smap is not None
    prior, route = t.s.rear_scan, t.s.rear_route
    p: RearPick | None = None
    if not (routed and route is not None and route.side == int(side)):
        start = prior[1] if prior is not None and prior[0] == int(side) else 0
        p, resume = scan_rear(t.rows, t.est, side, t.push_last, t.x, t.y, t.gamma, t.smap,
                              t.g, t.keep(), t.budget, start, head=t.done)
        if resume is not None:
            t.rear_scan = (int(side), resume)
            routed = False
    if p is None and routed and t.smap is not None:  # a routed pass goes on to its end
        p = _routed_rear(t, side, t.push_last, t.smap)
    if p is None or p.guider in t.unheard:
        return None
    from_behind = p.style == side.style
    fall = p.guider in t.rows[side.index]
    return Pick("fall-back" if fall else "rear-fill", p.guider, side, p.style, p.lane,
                p.target, wrap(t.gamma if from_behind else t.gamma + math.pi),
                ready=t.done or t.both_guarded, drops=p.drops,
                why=f"pusher unflanked on side {int(side)}, its row ends ahead of it")


def _routed_rear(t: Tick, side: Side, push: Point, smap: StaticMap) -> RearPick | None:
    """Every fixed lane of a rear fill is closed and no lane reaches side
    k's slot either: a routed lane's search, one candidate a tick
    (:func:`~robot_agent.controllers.leader.tactics.rear.scan_rear_route`).
    It takes a routed lane's share of the tick's budget, or that share
    beyond it when the sides' searches have taken it (as a fill ahead does):
    else their searches, which go on while nobody reaches the side, would
    leave it none for ever."""
    if not t.budget.take(ROUTE_COST):
        t.budget = Budget(0)
    p, t.rear_route = scan_rear_route(t.rows, t.est, side, push, t.x, t.y, t.gamma, smap,
                                      t.g, t.keep(), t.model_radio()[0], t.s.rear_route)
    return p


def fill_ahead(t: Tick) -> Pick | None:
    """Past the first of two alternating boxes, at the last stop before the
    second closes the way round the front: fill side k's slots ahead. Its
    search (whether anybody has a lane to the next stop's slot) takes the
    tick's budget, at least a candidate list and one lane, and goes on over
    the next ticks where that runs out; the leader holds meanwhile."""
    push, smap = t.push_last, t.smap
    if not _stopped_on_the_way(t) or push is None or smap is None:
        return None
    least = CANDIDATES_COST + 1
    budget = t.budget if t.budget.left >= least else Budget(least)
    p, t.ahead_scan = scan_ahead(t.rows, t.est, t.s.path, t.seg, t.x, t.y, t.gamma, push, smap,
                                 t.g, t.keep, budget, t.s.ahead_scan)
    if p is None or p.guider in t.unheard:
        return None
    return Pick("fill-ahead", p.guider, p.side, p.style, p.lane, p.target, p.phi,
                ahead=True, why="the way round the front closes at the next stop")


def gather(t: Tick) -> Pick | None:
    """Guiders hang on the pusher alone: the furthest runs up the corridor
    and stands across from the nearest, a link that holds."""
    push, smap = t.push_last, t.smap
    if not _stopped_on_the_way(t) or push is None or smap is None:
        return None
    full, strict = t.model_radio()
    hang = full.reach() - strict.reach() - {"L", "P"}
    if not hang:
        return None
    p = pick_gather(t.rows, t.est, hang, push, t.x, t.y, t.gamma, smap, t.g,
                    t.config.robot.comm_range)
    if p is None or p.guider in t.unheard:
        return None
    return Pick("gather", p.guider, p.side, p.style, p.lane, p.target, t.gamma,
                why=f"{len(hang)} guider(s) joined to the leader only through the pusher")


def creep_applies(t: Tick) -> bool:
    """A row creep may be tried (and an ended one is cleared) this tick."""
    return t.mode == STOP_S and not t.done and t.push_last is not None \
        and t.smap is not None


def row_creep(t: Tick) -> Pick | None:
    """Held for good by ``alone`` with a side no lane reaches (nobody under
    way, the pusher standing packed): that side's row steps up a slot at a
    time; a creep under way goes on until the row stands closed up."""
    push, smap = t.push_last, t.smap
    if not creep_applies(t) or push is None or smap is None:
        return None
    g, rep = t.g, t.report
    held = t.alone and not t.travellers and t.all_stop \
        and rep is not None and rep.age <= g.dead_ticks \
        and rep.stopped and pusher_near(t.percept, g)
    creep = t.s.creep
    sides = [Side(creep)] if creep else [s for s in SIDES if held and t.nolane[s.index]]
    for side in sides:
        p = pick_creep(t.rows, t.est, side, t.x, t.y, t.gamma, push, smap, g,
                       t.unheard, g.radio_keep * t.config.robot.comm_range)
        if p is not None:
            return Pick("creep", p.guider, p.side, p.style, p.lane, p.target,
                        p.phi, ahead=True,
                        why="no lane reaches the side and the leader may not go on")
    return None


#: The tactics, highest priority first: the first that picks wins.
TACTICS: tuple[Tactic, ...] = (rear_fill, fill_ahead, gather, row_creep)


def choose(t: Tick) -> Pick | None:
    """The first pick of :data:`TACTICS`, or None. While a rear fill's or a
    fill ahead's search is under way (the budget cut it short this tick)
    the tactics after it wait: it may yet pick."""
    for rule in TACTICS:
        pick = rule(t)
        if pick is not None:
            return pick
        if t.searching:
            return None
    return None

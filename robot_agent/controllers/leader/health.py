"""Dead, unheard and re-adopted guiders (section V-B); arrivals become heads."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from robot_agent.controllers import radio
from robot_agent.controllers.formation import (
    Point,
    Rows,
    behind,
    frame,
    slot_map,
)
from robot_agent.controllers.leader.state import LeaderState, Traveller
from robot_agent.interfaces import Neighbour
from robot_agent.params import Gains


def witnessed(table: radio.Table, s: LeaderState, sent: set[str], reach: float,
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


@dataclass(slots=True)
class Health:
    """Who is alive, heard and where, after this tick's gossip: the model the
    rest of the tick works on (``rows``, ``est`` and ``travellers`` are this
    tick's, updated as guiders arrive)."""

    dead: tuple[str, ...]
    """Taken for dead (sorted)."""
    unheard: set[str]
    """Not heard for ``dead_after`` but not taken for dead (cut off with a
    group): ordered nowhere."""
    rows: Rows
    est: dict[str, Point]
    travellers: list[Traveller]


def assess(s: LeaderState, table: radio.Table, tick: int, x: float, y: float, reach: float,
           g: Gains) -> Health:
    """Faulty guiders (section V-B): the silent whose silence is witnessed are
    dead; a dead guider heard of again was only out of radio reach and is
    re-adopted, as the tail of the row its gossip names when it stands, else
    as a traveller bound for that row."""
    dead = list(s.dead)
    sent = {t.id for t in s.travellers}
    silent = [e[0] for e in table
              if e[4] > (g.dead_ticks_moving if e[0] in sent else g.dead_ticks)
              and e[0] not in dead and e[0] != radio.PUSHER]
    if silent:  # who still hears whom: only worked out when someone is silent
        seen_by = witnessed(table, s, sent, reach, g)
        dead.extend(i for i in silent if seen_by(i))
    if tick > radio.KEEP_AGES * g.dead_ticks:
        dead.extend(_forgotten(s, table))
    revived = [e for e in table if e[0] in dead and e[4] <= g.dead_ticks // 2]
    dead = [i for i in dead if all(e[0] != i for e in revived)]
    dead_t = tuple(sorted(dead))
    unheard = {e[0] for e in table if e[4] > g.dead_ticks and e[0] not in sent
               and e[0] not in dead_t and e[0] != radio.PUSHER}
    h = Health((), unheard, s.rows, {i: (px, py) for i, px, py in s.est}, list(s.travellers))
    drop(h, dead_t)
    for rv in revived:
        readopt(h, rv, s, tick, x, y, g)
    return h


def _forgotten(s: LeaderState, table: radio.Table) -> list[str]:
    """Guiders of the rows, not yet dead, that the gossip has forgotten: cut
    off with a group for so long (``KEEP_AGES`` times ``dead_after``) that
    every table dropped their entries. Nobody can order them, and an order
    to one would wait for ever: they are taken for dead, and re-adopted if
    heard of again."""
    known = {e[0] for e in table}
    return [i for row in s.rows for i in row if i not in known and i not in s.dead]


def drop(h: Health, ids: tuple[str, ...]) -> None:
    """Take ``ids`` for dead: out of the rows and the travellers."""
    if not ids:
        return
    h.dead = tuple(sorted({*h.dead, *ids}))
    h.rows = (tuple(i for i in h.rows[0] if i not in ids),
              tuple(i for i in h.rows[1] if i not in ids))
    h.travellers = [t for t in h.travellers if t.id not in ids]


def readopt(h: Health, rv: radio.Entry, s: LeaderState, tick: int, x: float, y: float,
            g: Gains) -> None:
    """Re-adopt a guider taken for dead whose gossip ``rv`` came back."""
    off = 2 * g.r + g.eps
    rows, est = h.rows, h.est
    k = 0 if rv[2] == 1 else 1
    if any(t.id == rv[0] for t in h.travellers) or rv[0] in rows[k] or rv[0] in rows[1 - k]:
        return
    if rv[1] == radio.CODES["stop"]:
        if rows[k] and rows[k][-1] in est:
            est[rv[0]] = behind(est, rows[k][-1], s.gamma, off)
        else:
            est[rv[0]] = slot_map(x, y, s.gamma, k + 1, off)
        mine = (*rows[k], rv[0])
        h.rows = (mine, rows[1]) if k == 0 else (rows[0], mine)
    else:
        phase = "line" if rv[1] == radio.CODES["lining-up"] else "fic"
        h.travellers.append(Traveller(rv[0], k + 1, 1 if k == 0 else -1, phase, rv[3],
                                      s.phis[k], tick))


def arrivals(h: Health, table: radio.Table, x: float, y: float, gamma: float, g: Gains,
             seen: tuple[float, Sequence[Neighbour]] | None = None) -> None:
    """Travellers whose gossip acknowledges their order and says ``stop`` are
    done: a lined-up head, a rear fill (its row's tail), a fill ahead (in the
    row by where it stands), or a re-adopted guider that stopped by itself
    (its end of the row unknown: the tail). ``gamma``: the last tick's.

    Each is modelled where it was sent (its slot, its target, behind its
    row's tail), unless the leader's range-and-bearing reading (``seen``:
    its heading and readings) puts it more than half a radius from there: it stopped short (a box's
    corner or a robot in its way), and a lane planned from the slot it never
    reached would run through what stopped it."""
    off = 2 * g.r + g.eps
    est = h.est
    still: list[Traveller] = []
    for t in h.travellers:
        e = radio.entry(table, t.id)
        if not (e is not None and e[3] >= t.n and e[1] == radio.CODES["stop"]):
            still.append(t)
            continue
        rows = h.rows
        k = t.row - 1
        others = tuple(i for i in rows[1 - k] if i != t.id)
        if t.ahead:
            # in the row by where it stands: ahead of the heads it passed
            est[t.id] = t.target
            along_g = frame(0.0, 0.0, gamma)[0]
            rest = [i for i in rows[k] if i != t.id]
            at = next((n for n, i in enumerate(rest)
                       if i in est and along_g(est[i]) < along_g(t.target)), len(rest))
            mine = (*rest[:at], t.id, *rest[at:])
        elif t.phase != "line":
            mine = tuple(i for i in rows[k] if i != t.id)
            if t.rear:
                est[t.id] = t.target
            elif mine and mine[-1] in est:
                est[t.id] = behind(est, mine[-1], gamma, off)
            mine = mine + (t.id,)
        else:
            mine = (t.id,) + tuple(i for i in rows[k] if i != t.id)
            est[t.id] = slot_map(x, y, gamma, t.row, off)
        h.rows = (mine, others) if k == 0 else (others, mine)
        _as_seen(est, t.id, x, y, seen, 0.5 * g.r)
    h.travellers = still


def _as_seen(est: dict[str, Point], gid: str, x: float, y: float,
             seen: tuple[float, Sequence[Neighbour]] | None, tol: float) -> None:
    """``gid`` where the leader at (x, y) sees it, if that is farther than
    ``tol`` from its model."""
    m = est.get(gid)
    if seen is None or m is None:
        return
    th, nbrs = seen
    for nb in nbrs:
        if nb.id == gid:
            p = (x + nb.distance * math.cos(th + nb.bearing),
                 y + nb.distance * math.sin(th + nb.bearing))
            if math.hypot(p[0] - m[0], p[1] - m[1]) > tol:
                est[gid] = p
            return

"""Neighbour radio helpers: order relay and state gossip (section V-A, V-B).

The radio reaches only robots within ``comm_range`` (about two robots along a
row by default), so nothing here broadcasts globally: every message is a local
broadcast, and information crosses the team hop by hop.

Payloads (msgpack-able dicts, finite numbers only, kept small):

``{"kind": "leader", "gamma": float, "phi": float, "phi1": float, "phi2": float, "mode": str}``
    The leader's beacon, every tick. ``gamma`` is its target heading and
    ``phi1``/``phi2`` the VEDF rotations of eq. (8) for rows 1 and 2, all
    map-frame rad (usable with a guider's compass); ``phi`` repeats the
    rotation of the row currently being lined up (row 2's when none).

``{"kind": "order", "to": id, "n": int, "cmd": "fic"|"line", "row": 1|2,
"style": +1|-1, "gamma": float, "phi": float, "hop": int, "lane": [[dx, dy], ...]}``
    An order of the leader (Alg. 4). ``n`` numbers orders uniquely and
    increasingly; ``row`` is the row (slot) the guider will join; ``style``
    the side it keeps its boundary on while following in contact (+1: left,
    turning counter-clockwise when it loses contact, the 1st-row rule of
    Alg. 1; -1: right, the 2nd-row rule). ``gamma``/``phi`` are map-frame
    angles: the receiver needs nothing but its compass and its
    range-and-bearing reading of ``L`` to build the reference point and the
    field. ``lane`` (optional, ``fic`` only): the route the leader planned on
    its model of the formation, as waypoints in map-frame offsets from where
    the receiver stands (it follows them by compass and odometry).
    ``"ref": "P"`` and ``"auto": true`` (optional) make it a *rear fill*: the
    reference point is beside the pusher, p^P + (2r + eps) sideways (eq. (8)
    with the pusher's range-and-bearing reading in place of the leader's),
    and the guider lines up by itself at the lane's end (the leader cannot
    see that far back to give E2G), at a point it then keeps by odometry:
    where its reading of the pusher puts it on arrival, or ``goal`` (the
    leader's estimate, an offset like the lane's) when it cannot see the
    pusher. The
    leader repeats an order every tick until the guider's gossip
    acknowledges it; every other guider relays each order it hears, once per
    ``retry`` ticks and up to :data:`MAX_HOPS` hops.

``{"kind": "order", "to": "P", "n": int, "cmd": "wall", "sides": bits, "run": float, "hop": int}``
    A wall order (:func:`wall_order`): the sides (flank bits) that an obstacle
    on the leader's map walls beside the pusher, for the next ``run`` metres
    of the pusher's travel; relayed like the guiders' orders.

``{"kind": "gs", "t": [[id, code, row, n, age], ...]}``
    State gossip: each guider's FSM state code (:data:`CODES`), current row
    (while it travels: the row it is bound for),
    the number of the last order it executed, and the entry's age in ticks
    (0 from the robot itself, +1 per hop and per tick). The leader learns the
    team's states (Alg. 4's "all guiders stop") and who is alive (a killed
    guider's entry only ages) from it. The pusher gossips an entry of its
    own, ``["P", code, flanks, n, 0]``: ``flanks`` has bit :data:`FLANK_RIGHT`
    set when its right side is flanked, :data:`FLANK_LEFT` its left; ``n`` is
    the number of the last wall order it executed (-1 before any). The
    guiders pass it on with theirs, so the leader learns hop by hop which
    side of the pusher a guider is missing from (E1P as the pusher sees it),
    instead of guessing from its model of the rows.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from robot_agent.interfaces import Message, Payload

#: FSM state codes carried by gossip.
CODES = {"stop": 0, "following-in-contact": 1, "lining-up": 2, "pushing": 3}

#: The pusher's gossip entry: ``(PUSHER, CODES[mode], flank bits, last wall order, 0)``.
PUSHER = "P"
#: Flank bits of the pusher's entry: its right side (row 1's) and its left (row 2's).
FLANK_RIGHT = 1
FLANK_LEFT = 2
NAMES = {v: k for k, v in CODES.items()}

#: :func:`merge_gossip` drops an entry older than this many ``max_age``.
KEEP_AGES = 4

#: Orders are not relayed beyond this many hops (a row of 7 at 2 robots a hop needs 4).
MAX_HOPS = 12

#: A gossip entry: (id, state code, row, last order number, age in ticks).
Entry = tuple[str, int, int, int, int]
Table = tuple[Entry, ...]


def merge_gossip(table: Table, inbox: Iterable[Message], own: Entry | None,
                 max_age: int) -> Table:
    """Age every entry by one tick, merge what neighbours gossiped, put ``own`` at age 0.

    The freshest (smallest age) entry per id wins; on a tie the one just heard.
    Entries older than ``max_age`` are kept but no longer spread further by
    :func:`gossip_payload` callers that filter on age. Result is sorted by id,
    so the outcome does not depend on message order.
    """
    best: dict[str, Entry] = {e[0]: (e[0], e[1], e[2], e[3], e[4] + 1) for e in table}
    get = best.get
    for m in inbox:
        p = m.payload
        if p.get("kind") != "gs":
            continue
        rows = p.get("t")
        if type(rows) is not list:
            continue
        for e in rows:
            # hot path (every guider, every neighbour, every tick): test the
            # age first and build the entry only when it wins
            if type(e) is not list or len(e) != 5:
                continue
            gid, code, row, n, age = e
            if type(gid) is not str:
                continue
            if type(age) is not int:
                try:
                    age = int(age)
                except (TypeError, ValueError):
                    continue
            age += 1
            cur = get(gid)
            if cur is not None and age > cur[4]:
                continue
            if type(code) is int and type(row) is int and type(n) is int:
                best[gid] = (gid, code, row, n, age)
                continue
            try:
                best[gid] = (gid, int(code), int(row), int(n), age)
            except (TypeError, ValueError):
                continue
    if own is not None:
        best[own[0]] = own
    keep = KEEP_AGES * max_age
    return tuple(e for _, e in sorted(best.items()) if e[4] <= keep)


def gossip_payload(table: Table, max_age: int) -> dict[str, Any]:
    """The gossip message: entries younger than ``max_age`` (older ones are left to die)."""
    return {"kind": "gs", "t": [list(e) for e in table if e[4] <= max_age]}


def entry(table: Table, robot_id: str) -> Entry | None:
    for e in table:
        if e[0] == robot_id:
            return e
    return None


def order(to: str, n: int, cmd: str, row: int, style: int, gamma: float,
          phi: float, lane: Sequence[tuple[float, float]] = (), ref: str = "L",
          auto: bool = False, goal: tuple[float, float] | None = None) -> dict[str, Any]:
    """An order payload as the leader sends it (hop 0). ``lane`` (E1G only):
    waypoints as map-frame offsets from the receiver's position, m. ``ref``
    ``P`` and ``auto``: a rear fill (see the module docstring)."""
    p: dict[str, Any] = {"kind": "order", "to": to, "n": n, "cmd": cmd, "row": row,
                         "style": style, "gamma": float(gamma), "phi": float(phi), "hop": 0}
    if ref != "L":
        p["ref"] = ref
    if auto:
        p["auto"] = True
    if goal is not None:
        p["goal"] = [round(float(goal[0]), 4), round(float(goal[1]), 4)]
    if lane:
        p["lane"] = [[round(float(a), 4), round(float(b), 4)] for a, b in lane]
    return p


def wall_order(n: int, sides: int, run: float) -> dict[str, Any]:
    """A wall order for the pusher (hop 0): ``sides`` (flank bits) are walled
    for the next ``run`` metres of its travel."""
    return {"kind": "order", "to": PUSHER, "n": n, "cmd": "wall", "sides": int(sides),
            "run": round(float(run), 4), "hop": 0}


def relay_orders(
    me: str,
    inbox: Sequence[Message],
    relayed: tuple[tuple[int, int], ...],
    tick: int,
    retry: int,
) -> tuple[list[Payload], list[Payload], tuple[tuple[int, int], ...]]:
    """Split incoming orders into those for ``me`` and those to pass on.

    ``relayed`` remembers (order number, tick relayed) for ``retry`` ticks: an
    order heard again within that time is not relayed again (the leader's
    per-tick repeats would otherwise flood the row); after it, it is, which
    retries an order a lost message dropped. Returns (mine, to_relay,
    new memory); ``to_relay`` payloads have ``hop`` incremented.
    """
    memory = {n: t for n, t in relayed if tick - t < retry}
    mine: list[Payload] = []
    out: list[Payload] = []
    for m in inbox:
        p = m.payload
        if p.get("kind") != "order":
            continue
        n = p.get("n")
        if not isinstance(n, int):
            continue
        if p.get("to") == me:
            mine.append(p)
            continue
        hop = p.get("hop", 0)
        if not isinstance(hop, int) or hop >= MAX_HOPS or n in memory:
            continue
        memory[n] = tick
        q = dict(p)
        q["hop"] = hop + 1
        out.append(q)
    return mine, out, tuple(sorted(memory.items()))


def leader_beacon(inbox: Iterable[Message]) -> Payload | None:
    """The leader's beacon if heard directly this tick."""
    for m in inbox:
        if m.sender == "L" and m.payload.get("kind") == "leader":
            return m.payload
    return None

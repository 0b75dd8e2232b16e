"""The formation's geometry: sides, slots (eq. (8)), rows, the object chain (eq. (1)).

Shared by the leader's model of the formation and by the scenario loader
(``world_server.scenario``), which places the prepared formation of the
paper's assumptions with the same functions. Pure functions of floats: no
robot or scenario types.

Frames: the map frame, angles counter-clockwise from +x; a formation frame at
the leader (x, y) heading gamma gives a point's distance *along* gamma and its
*lateral* offset, positive to the left.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from enum import IntEnum

Point = tuple[float, float]
Rows = tuple[tuple[str, ...], tuple[str, ...]]


class Side(IntEnum):
    """A side of the formation, and the row that stands on it (the value is
    the row number of section II-A). The one convention for left and right."""

    RIGHT = 1
    """Row 1, right of the leader (seen along gamma)."""
    LEFT = 2
    """Row 2, left of the leader."""

    @property
    def index(self) -> int:
        """0 for row 1, 1 for row 2: the index into ``rows`` and per-side pairs."""
        return self.value - 1

    @property
    def sign(self) -> float:
        """The lateral sign of the side: -1.0 right, +1.0 left."""
        return -1.0 if self is Side.RIGHT else 1.0

    @property
    def other(self) -> Side:
        return Side.LEFT if self is Side.RIGHT else Side.RIGHT

    @property
    def style(self) -> int:
        """The lane along this row's outside as an order's ``style`` (the wall
        a follower keeps on its left, +1, runs round row 1; on its right, -1,
        round row 2: Alg. 1's row rules)."""
        return 1 if self is Side.RIGHT else -1

    @staticmethod
    def of_index(k: int) -> Side:
        return Side.RIGHT if k == 0 else Side.LEFT

    @staticmethod
    def of_style(style: int) -> Side:
        """The row whose outside lane ``style`` runs along."""
        return Side.RIGHT if style > 0 else Side.LEFT


#: Both sides, row 1's first (the order every per-side loop takes).
SIDES = (Side.RIGHT, Side.LEFT)


def row_sign(row: int) -> float:
    """-1 for row 1 (right of the leader), +1 for row 2 (left): :attr:`Side.sign`."""
    return -1.0 if row == 1 else 1.0


def head_offset(r: float, eps: float) -> float:
    """Distance from the leader sideways to each row's head: 2 r + epsilon (eq. (8))."""
    return 2 * r + eps


def slot_map(x: float, y: float, gamma: float, row: int, offset: float) -> Point:
    """p_k^L of eq. (8) in the map frame: ``offset`` beside (x, y) on row ``row``'s side."""
    a = gamma + row_sign(row) * 0.5 * math.pi
    return (x + offset * math.cos(a), y + offset * math.sin(a))


def rank_back(head: Point, heading: float, rank: int, spacing: float) -> Point:
    """A row's guider of ``rank`` (0: the head) at t = 0: ``rank`` spacings
    behind its head along -heading."""
    return (head[0] - rank * spacing * math.cos(heading),
            head[1] - rank * spacing * math.sin(heading))


def row_spacing(r: float, eps: float, spacing: float | None = None) -> float:
    """Centre spacing along a row at t = 0, m: ``spacing`` if given, else 2 r + epsilon."""
    return head_offset(r, eps) if spacing is None else spacing


def corridor_width(r: float, eps: float) -> float:
    """Free width between the rows' inner surfaces, m: 2 (2 r + epsilon) - 2 r."""
    return 2 * head_offset(r, eps) - 2 * r


def pusher_offset(guiders: int, r: float, eps: float, spacing: float | None = None) -> float:
    """Distance from the leader back to the pusher at t = 0, m: (n/2 - 1) s."""
    return (guiders // 2 - 1) * row_spacing(r, eps, spacing)


def chain_offsets(radii: Sequence[float], r: float, eps: float) -> list[float]:
    """Distance behind the leader of each object's centre in the packed chain
    (eq. (1) with eps / 2 gaps), as the loader places the objects at t = 0."""
    out: list[float] = []
    for i, ri in enumerate(radii):
        prev = out[-1] + radii[i - 1] if out else r
        out.append(prev + ri + eps / 2)
    return out


def chain_stop_offset(radii: Sequence[float], r: float, eps: float) -> float:
    """The mean of the chain's centre offsets behind the leader: where the
    leader stops so that the chain is centred on the goal. (The same offsets
    as :func:`chain_offsets`, summed in the leader's own order, which may
    differ in the last bit; kept so that the leader's path stays the same.)"""
    offs = []
    acc = r
    for i, ro in enumerate(radii):
        acc += (eps / 2 if i == 0 else eps / 2) + ro
        offs.append(acc)
        acc += ro
    return sum(offs) / len(offs) if offs else 0.0


def frame(x: float, y: float, gamma: float
          ) -> tuple[Callable[[Point], float], Callable[[Point], float],
                     Callable[[float, float], Point]]:
    """The frame at (x, y) heading gamma: a point's distance along gamma, its
    lateral offset (positive to the left), and the point at (along, lateral)."""
    ux, uy = math.cos(gamma), math.sin(gamma)
    nx, ny = -uy, ux

    def along(p: Point) -> float:
        return (p[0] - x) * ux + (p[1] - y) * uy

    def lateral(p: Point) -> float:
        return (p[0] - x) * nx + (p[1] - y) * ny

    def pt(a: float, lat: float) -> Point:
        return (x + a * ux + lat * nx, y + a * uy + lat * ny)

    return along, lateral, pt


def behind(est: dict[str, Point], tail: str, gamma: float, off: float) -> Point:
    """One slot (``off``) behind ``tail``'s estimated position along gamma."""
    tx, ty = est[tail]
    return (tx - off * math.cos(gamma), ty - off * math.sin(gamma))


def corridor_entry(own: Sequence[str], est: dict[str, Point], gid: str, gamma: float,
                   row: int, off: float) -> Point:
    """Where ``gid``, standing in row ``row`` (its guiders ``own``), steps into
    the corridor: one slot inwards, square to the line to its nearest row-mate
    (the path may bend between the guider and the leader, so gamma is not
    the corridor's axis there)."""
    p0 = est[gid]
    mates = [i for i in own if i in est and i != gid]
    nxt = min(mates, key=lambda i: math.hypot(est[i][0] - p0[0], est[i][1] - p0[1]),
              default=None)
    h = gamma if nxt is None else math.atan2(est[nxt][1] - p0[1], est[nxt][0] - p0[0])
    if math.cos(h - gamma) < 0:
        h += math.pi
    si = -row_sign(row)  # from the guider's row towards the corridor
    return (p0[0] + off * math.cos(h + si * 0.5 * math.pi),
            p0[1] + off * math.sin(h + si * 0.5 * math.pi))


def outside_lane(rows: Rows, est: dict[str, Point], row: int, width: float,
                 start_from: str | None, gamma: float) -> list[Point]:
    """The lane a follower takes along the outside of ``row``, tail to head.

    Positions offset outwards by ``width`` from the estimated guider positions,
    rearmost first by where they stand along gamma (a rear fill joins its row
    as the tail in the list, but may stand ahead of guiders stranded behind an
    obstacle); from ``start_from`` on, only those not behind it."""
    ux, uy = math.cos(gamma), math.sin(gamma)
    ids = sorted((i for i in rows[row - 1] if i in est),
                 key=lambda i: est[i][0] * ux + est[i][1] * uy)
    if start_from is not None and start_from in ids:
        a0 = est[start_from][0] * ux + est[start_from][1] * uy
        ids = [start_from] + [i for i in ids if i != start_from
                              and est[i][0] * ux + est[i][1] * uy >= a0]
    pts: list[Point] = []
    sgn = row_sign(row)
    for j, gid in enumerate(ids):
        x, y = est[gid]
        if j + 1 < len(ids):
            nx, ny = est[ids[j + 1]]
            h = math.atan2(ny - y, nx - x) if math.hypot(nx - x, ny - y) > 1e-6 else gamma
        else:
            h = gamma
        a = h + sgn * 0.5 * math.pi
        pts.append((x + width * math.cos(a), y + width * math.sin(a)))
    return pts

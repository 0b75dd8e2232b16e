"""The leader's global path planner and map queries (section V-D).

The paper leaves the planner open (visibility graph, A*, Dijkstra). We use a
visibility graph over the obstacles grown by the corridor's half width: its
shortest paths run tangent to the grown obstacles, i.e. *next to* them at the
clearance the objects need, which is what lets an obstacle serve as one wall
of the corridor (Fig. 1(c)). Shortest paths on a visibility graph are found
with Dijkstra.

Clearances (from ``robot_agent.params``):

* from obstacles: ``max(r, largest object radius) + plan_clear``: the leader
  and the objects pass beside an obstacle that replaces a row;
* from an obstacle a leg is bent to run next to (:func:`hug`):
  ``max(r + eps, max(r, largest object radius) + plan_hug)`` (the leader's
  ``_plan``), so that its face stands about where the row's inner edge
  would (r + eps from the path) and the corridor keeps its width;
* from the arena walls: ``plan_wall`` when a path exists with it (room for a
  row and its followers between the path and the wall), else the obstacle
  clearance.

Pure functions of the static map: the leader calls :func:`plan` once, on its
first tick (it needs its own pose), never per tick. :func:`grid_route` is the
leader's lane router of last resort (A* on a grid, round the guiders its model
has standing as well as the map): called only when no fixed lane reaches a
slot, for one candidate a tick, its answers remembered while nothing moves.
"""

from __future__ import annotations

import functools
import heapq
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from robot_agent.interfaces import StaticMap

Point = tuple[float, float]
Poly = tuple[Point, ...]


def grow(poly: Sequence[Point], c: float, arc_points: int = 2) -> Poly:
    """A convex CCW polygon grown by ``c`` (Minkowski sum with a disc, circumscribed).

    Each edge is moved out by exactly ``c``; each corner's arc is replaced by
    the ``arc_points`` corners of its circumscribed polygon, at radius
    c / cos(step / 2), between the two edges' ends. So the result contains
    the true grown shape, and a path along an edge keeps ``c`` from it, not
    the corners' radius.
    """
    n = len(poly)
    out: list[Point] = []
    for i in range(n):
        px, py = poly[i - 1]
        vx, vy = poly[i]
        qx, qy = poly[(i + 1) % n]
        # outward normals of the edges (prev->v) and (v->next) of a CCW polygon
        a0 = math.atan2(-(vx - px), vy - py)
        a1 = math.atan2(-(qx - vx), qy - vy)
        d = math.remainder(a1 - a0, 2 * math.pi)
        if d < 0:
            d += 2 * math.pi
        m = max(1, arc_points)
        step = d / m
        out.append((vx + c * math.cos(a0), vy + c * math.sin(a0)))
        if step > 1e-9:
            rad = c / math.cos(step / 2) if step < math.pi * 0.9 else c * 2
            for j in range(m):
                a = a0 + (j + 0.5) * step
                out.append((vx + rad * math.cos(a), vy + rad * math.sin(a)))
            out.append((vx + c * math.cos(a1), vy + c * math.sin(a1)))
    return tuple(out)


def _seg_hits_poly(p: Point, q: Point, poly: Poly, tol: float = 1e-9) -> bool:
    """True if segment p-q passes through the interior of convex CCW ``poly`` (Cyrus-Beck)."""
    t0, t1 = 0.0, 1.0
    dx, dy = q[0] - p[0], q[1] - p[1]
    n = len(poly)
    for i in range(n):
        ax, ay = poly[i]
        bx, by = poly[(i + 1) % n]
        # inward normal of edge a->b (CCW): (-(by-ay), bx-ax) rotated... left normal is inward
        nx, ny = -(by - ay), bx - ax
        num = nx * (p[0] - ax) + ny * (p[1] - ay)  # > 0 inside
        den = nx * dx + ny * dy
        ln = math.hypot(nx, ny)
        num -= tol * ln
        if den == 0.0:
            if num <= 0.0:
                return False
            continue
        t = -num / den
        if den > 0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 >= t1:
            return False
    return t1 - t0 > 1e-9


@functools.lru_cache(maxsize=4096)
def _edges(poly: Poly) -> tuple[tuple[float, float, float, float, float], ...]:
    """Each edge of ``poly`` as (ax, ay, ex, ey, |e|^2): from vertex a along e
    (remembered for every obstacle of any map a run could hold, and the
    planner's grown copies of them)."""
    n = len(poly)
    out = []
    for i in range(n):
        ax, ay = poly[i]
        bx, by = poly[(i + 1) % n]
        ex, ey = bx - ax, by - ay
        out.append((ax, ay, ex, ey, ex * ex + ey * ey))
    return tuple(out)


def point_poly_distance(x: float, y: float, poly: Sequence[Point]) -> float:
    """Distance from (x, y) to a convex CCW polygon; negative inside (minus depth)."""
    inside = True
    best = math.inf
    for ax, ay, ex, ey, L2 in _edges(tuple(poly)):
        if L2 == 0:
            t = 0.0
        else:
            t = ((x - ax) * ex + (y - ay) * ey) / L2
            t = 0.0 if t <= 0.0 else 1.0 if t >= 1.0 else t
        d = math.hypot(x - ax - t * ex, y - ay - t * ey)
        if d < best:
            best = d
        if ex * (y - ay) - ey * (x - ax) < 0:
            inside = False
    return -best if inside else best


def clearance(smap: StaticMap, x: float, y: float, walls: bool = True) -> float:
    """Distance from (x, y) to the nearest obstacle (and arena wall if ``walls``), m."""
    w, h = smap.size
    best = min(x, y, w - x, h - y) if walls else math.inf
    for poly in smap.obstacles:
        best = min(best, point_poly_distance(x, y, poly))
    return best


def _samples(p: Point, q: Point, step: float) -> tuple[list[Point], float]:
    """The points of p-q every ``step`` m (ends included) and half its length."""
    L = math.hypot(q[0] - p[0], q[1] - p[1])
    n = max(1, int(math.ceil(L / step)))
    pts = []
    for i in range(n + 1):
        t = i / n
        pts.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return pts, 0.5 * L


def segment_clearance(smap: StaticMap, p: Point, q: Point, step: float) -> float:
    """Smallest :func:`clearance` along p-q, sampled every ``step`` m.

    A signed distance moves no faster than the point, so an obstacle at least
    the best so far plus half the segment from its middle cannot lower the
    minimum: it is skipped, and the result is the same to the bit."""
    pts, half = _samples(p, q, step)
    w, h = smap.size
    best = math.inf
    for x, y in pts:
        best = min(best, x, y, w - x, h - y)
    mx, my = 0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])
    for poly in smap.obstacles:
        if point_poly_distance(mx, my, poly) - half >= best:
            continue
        for x, y in pts:
            best = min(best, point_poly_distance(x, y, poly))
    return best


def segment_clear(smap: StaticMap, p: Point, q: Point, step: float, need: float) -> bool:
    """``segment_clearance(smap, p, q, step) >= need``, stopping at the first
    sample that is nearer; the same answer to the bit, computing fewer samples."""
    px, py = p
    dx, dy = q[0] - px, q[1] - py
    L = math.hypot(dx, dy)
    n = max(1, int(math.ceil(L / step)))
    w, h = smap.size
    # A sample's x and y are rounded monotone functions of i / n, so the
    # walls' nearest samples are the two ends.
    for x, y in ((px, py), (px + 1.0 * dx, py + 1.0 * dy)):
        if min(x, y, w - x, h - y) < need:
            return False
    mx, my = 0.5 * (px + q[0]), 0.5 * (py + q[1])
    half = 0.5 * L
    # Samples are L / n apart and a signed distance moves no faster than the
    # point: one at d >= need vouches for the next (d - need) / (L / n)
    # samples, which are skipped (less a margin far beyond the rounding of a
    # distance).
    gap = L / n
    for poly in smap.obstacles:
        if point_poly_distance(mx, my, poly) - half >= need:
            continue
        i = 0
        while i <= n:
            t = i / n
            d = point_poly_distance(px + t * dx, py + t * dy, poly)
            if d < need:
                return False
            i += 1 + (int((d - need - 1e-9) / gap) if gap > 0 and d - need > 1e-9 else 0)
    return True


def _inside(pt: Point, lo: Point, hi: Point, polys: Sequence[Poly]) -> bool:
    if not (lo[0] <= pt[0] <= hi[0] and lo[1] <= pt[1] <= hi[1]):
        return False
    return all(point_poly_distance(pt[0], pt[1], g) >= -1e-9 for g in polys)


def _visibility(start: Point, goal: Point, polys: Sequence[Poly], lo: Point, hi: Point
                ) -> list[Point] | None:
    nodes: list[Point] = [start, goal]
    for g in polys:
        for v in g:
            if _inside(v, lo, hi, polys):
                nodes.append(v)

    def visible(a: Point, b: Point) -> bool:
        return not any(_seg_hits_poly(a, b, g) for g in polys)

    dist = [math.inf] * len(nodes)
    prev = [-1] * len(nodes)
    dist[0] = 0.0
    heap = [(0.0, 0)]
    done = [False] * len(nodes)
    while heap:
        d, i = heapq.heappop(heap)
        if done[i]:
            continue
        done[i] = True
        if i == 1:
            break
        for j in range(len(nodes)):
            if done[j] or j == i:
                continue
            nd = d + math.hypot(nodes[j][0] - nodes[i][0], nodes[j][1] - nodes[i][1])
            if nd < dist[j] and visible(nodes[i], nodes[j]):
                dist[j] = nd
                prev[j] = i
                heapq.heappush(heap, (nd, j))
    if not done[1]:
        return None
    path = [nodes[1]]
    i = 1
    while prev[i] >= 0:
        i = prev[i]
        path.append(nodes[i])
    path.reverse()
    return path


def _beside(alongs: Sequence[float], lats: Sequence[float], L: float, side: float) -> float:
    """How near a polygon wholly on the ``side`` of a leg (vertices at
    ``alongs``, ``lats`` in the leg's frame) comes to the leg's line where it
    lies alongside the leg (along 0..``L``): its nearest vertex there, or
    where an edge crosses the leg's start or end. A corner behind the start
    (the path turning away from the obstacle) is not beside the leg."""
    best = math.inf
    n = len(alongs)
    for k in range(n):
        a0, l0 = alongs[k], side * lats[k]
        a1, l1 = alongs[(k + 1) % n], side * lats[(k + 1) % n]
        if 0.0 <= a0 <= L:
            best = min(best, l0)
        for cut in (0.0, L):
            if (a0 - cut) * (a1 - cut) < 0.0:
                best = min(best, l0 + (l1 - l0) * (cut - a0) / (a1 - a0))
    return best


def hug(smap: StaticMap, path: Sequence[Point], band: tuple[float, float], target: float,
        lead: float, obstacle_clear: float, wall_clear: float,
        tail: float | None = None, min_beside: float = 0.0) -> list[Point]:
    """``path`` pulled sideways towards obstacles that lie nearly beside it.

    An obstacle wholly on one side of a leg, overlapping it along the leg,
    whose nearest point is between ``band[0]`` and ``band[1]`` from the leg's
    line (in the row's lane, but beyond what the pusher's side rays reach
    from the path) gets the leg bent to run ``target`` from it along its
    length, with ramps ``lead`` long before and after (after: ``tail``
    long when that is longer, but ending no later than where the next
    bend's ramp would start, nor before ``lead``): the obstacle then
    walls the corridor where the leader and the pusher can sense it (the
    paper's preference for running next to obstacles). A bend that would
    come nearer than ``obstacle_clear`` to an obstacle, or ``wall_clear`` to
    a wall, or that meets another on the other side, is not made; nor one
    for an obstacle beside the leg for less than ``min_beside`` (it cannot
    stand in for a guider there, and at a leg's start its bend was a step
    sideways)."""
    out: list[Point] = [path[0]]
    for i in range(len(path) - 1):
        ax, ay = path[i]
        bx, by = path[i + 1]
        L = math.hypot(bx - ax, by - ay)
        if L < 1e-9:
            out.append((bx, by))
            continue
        ux, uy = (bx - ax) / L, (by - ay) / L
        nx, ny = -uy, ux
        bends: list[tuple[float, float, float]] = []  # (s0, s1, lateral shift)
        for poly in smap.obstacles:
            lats = [(vx - ax) * nx + (vy - ay) * ny for vx, vy in poly]
            alongs = [(vx - ax) * ux + (vy - ay) * uy for vx, vy in poly]
            if min(lats) > 0:
                side = 1.0
            elif max(lats) < 0:
                side = -1.0
            else:
                continue
            s0, s1 = max(0.0, min(alongs)), min(L, max(alongs))
            if s1 - s0 <= min_beside:
                continue
            d = _beside(alongs, lats, L, side)
            if not band[0] < d <= band[1]:
                continue
            bends.append((s0, s1, side * (d - target)))
        bends.sort()
        pts: list[tuple[float, float]] = []  # (along, lateral)
        last = 0.0
        ok = True
        for j, (s0, s1, sh) in enumerate(bends):
            if j and (s0 - lead < last or (bends[j - 1][2] > 0) != (sh > 0)):
                if s0 - lead < last and (bends[j - 1][2] > 0) != (sh > 0):
                    ok = False
                    break
            r0 = max(last, s0 - lead)
            r1 = s1 + lead
            if tail is not None and tail > lead:
                # the longer ramp back, cut short of the next bend's lead-in
                nxt = bends[j + 1][0] - lead if j + 1 < len(bends) else math.inf
                r1 = min(s1 + tail, max(r1, nxt))
            r1 = min(L, r1)
            pts += [(r0, 0.0), (s0, sh), (s1, sh), (r1, 0.0)]
            last = r1
        if ok and bends:
            cand = [(ax + a * ux + lat * nx, ay + a * uy + lat * ny) for a, lat in pts]
            seq = [out[-1], *cand, (bx, by)]
            step = 0.5 * min(target, 0.05) if target > 0 else 0.02
            good = all(segment_clearance(smap, seq[k], seq[k + 1], step) >= 0.99 * min(
                obstacle_clear, wall_clear) for k in range(len(seq) - 1))
            if good:
                out.extend(p for p in cand if math.hypot(p[0] - out[-1][0], p[1] - out[-1][1])
                           > 1e-6)
        out.append((bx, by))
    return out


def plan(smap: StaticMap, start: Point, obstacle_clear: float, wall_clear: float,
         min_wall_clear: float, final_offset: float,
         hug_band: tuple[float, float] | None = None, hug_lead: float = 0.5,
         hug_clear: float | None = None, hug_tail: float | None = None,
         hug_min: float = 0.0) -> tuple[Point, ...]:
    """Waypoints from ``start`` to the goal, then ``final_offset`` m beyond it.

    ``hug_band``: see :func:`hug` (the path then runs ``hug_clear``, by
    default ``obstacle_clear``, from an obstacle whose nearest point lies
    within the band from it, and a bent leg keeps ``hug_clear`` from every
    other obstacle too; ``hug_lead`` and ``hug_tail`` are its ramps, and
    ``hug_min`` its ``min_beside``).

    The final extension puts the leader where the chain of objects behind it
    is centred on the goal. Wall clearance ``wall_clear`` is tried first, then
    ``min_wall_clear``; obstacle clearance is fixed. If no path exists at all,
    the straight segment to the goal is returned (the leader still tries).
    """
    polys = [grow(p, obstacle_clear) for p in smap.obstacles]
    w, h = smap.size
    goal = (float(smap.goal[0]), float(smap.goal[1]))
    path: list[Point] | None = None
    for wc in (wall_clear, min_wall_clear):
        lo = (min(wc, start[0], goal[0]), min(wc, start[1], goal[1]))
        hi = (max(w - wc, start[0], goal[0]), max(h - wc, start[1], goal[1]))
        path = _visibility(start, goal, polys, lo, hi)
        if path is not None:
            break
    if path is None:
        path = [start, goal]
    elif hug_band is not None:
        near = obstacle_clear if hug_clear is None else hug_clear
        path = hug(smap, path, hug_band, near, hug_lead, near, min_wall_clear, hug_tail,
                   hug_min)
    # A bend that ends at the goal repeats it: drop repeated points, or the
    # last leg has no direction and the extension below is lost.
    pts = [path[0]]
    for p in path[1:]:
        if math.hypot(p[0] - pts[-1][0], p[1] - pts[-1][1]) > 1e-9:
            pts.append(p)
    if len(pts) >= 2:
        path = pts
    # Extend beyond the goal along the last leg, as far as clearance allows.
    ax, ay = path[-2]
    bx, by = path[-1]
    L = math.hypot(bx - ax, by - ay)
    if L > 1e-9 and final_offset > 0:
        ux, uy = (bx - ax) / L, (by - ay) / L
        d = final_offset
        while d > 0:
            fx, fy = bx + d * ux, by + d * uy
            if clearance(smap, fx, fy, walls=True) >= min(obstacle_clear, min_wall_clear) * 0.99:
                break
            d -= 0.01
        if d > 0:
            path.append((bx + d * ux, by + d * uy))
    # Drop the start node itself if it is (almost) where we stand.
    return tuple((float(x), float(y)) for x, y in path)


def project(path: Sequence[Point], x: float, y: float, seg_hint: int = 0
            ) -> tuple[int, float, float, float]:
    """Closest point of ``path`` to (x, y), searching from segment ``seg_hint`` on.

    Returns (segment index, parameter t in [0, 1], distance along the path from
    its start to that point, distance remaining to the path's end).
    """
    best = (seg_hint, 0.0, math.inf)
    for i in range(max(0, seg_hint), len(path) - 1):
        ax, ay = path[i]
        bx, by = path[i + 1]
        ex, ey = bx - ax, by - ay
        L2 = ex * ex + ey * ey
        t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((x - ax) * ex + (y - ay) * ey) / L2))
        d = math.hypot(x - ax - t * ex, y - ay - t * ey)
        if d < best[2] - 1e-12:
            best = (i, t, d)
    i, t, _ = best
    lengths = [math.hypot(path[k + 1][0] - path[k][0], path[k + 1][1] - path[k][1])
               for k in range(len(path) - 1)]
    along = sum(lengths[:i]) + t * (lengths[i] if lengths else 0.0)
    return i, t, along, sum(lengths) - along


def point_at(path: Sequence[Point], s: float) -> tuple[float, float, float]:
    """Point at arc length ``s`` along ``path`` (clamped) and the heading of its segment."""
    acc = 0.0
    for k in range(len(path) - 1):
        ax, ay = path[k]
        bx, by = path[k + 1]
        L = math.hypot(bx - ax, by - ay)
        if acc + L >= s or k == len(path) - 2:
            t = 0.0 if L == 0 else max(0.0, min(1.0, (s - acc) / L))
            return ax + t * (bx - ax), ay + t * (by - ay), math.atan2(by - ay, bx - ax)
        acc += L
    x, y = path[-1]
    return x, y, 0.0


# ------------------------------------------------------------- grid routes
@functools.lru_cache(maxsize=8)
def _map_field(smap: StaticMap, cell: float) -> npt.NDArray[np.float64]:
    """:func:`clearance` (walls included) at each cell centre, indexed [i, j]
    for x = (i + 0.5) cell, y = (j + 0.5) cell."""
    w, h = smap.size
    nx, ny = max(1, int(w / cell)), max(1, int(h / cell))
    xs = (np.arange(nx) + 0.5) * cell
    ys = (np.arange(ny) + 0.5) * cell
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    best = np.minimum(np.minimum(X, Y), np.minimum(w - X, h - Y))
    for poly in smap.obstacles:
        inside = np.ones_like(X, dtype=bool)
        dist = np.full_like(X, np.inf)
        for k in range(len(poly)):
            ax, ay = poly[k]
            bx, by = poly[(k + 1) % len(poly)]
            ex, ey = bx - ax, by - ay
            ll = ex * ex + ey * ey
            t = np.clip(((X - ax) * ex + (Y - ay) * ey) / ll, 0.0, 1.0) if ll > 0 else 0.0
            dist = np.minimum(dist, np.hypot(X - ax - t * ex, Y - ay - t * ey))
            inside &= ex * (Y - ay) - ey * (X - ax) >= 0
        best = np.minimum(best, np.where(inside, -dist, dist))
    best.setflags(write=False)
    return best


def clearance_grid(smap: StaticMap, cell: float) -> npt.NDArray[np.float64]:
    """:func:`clearance` at each cell centre of :func:`grid_route`'s grid
    (computed once per map and cell, then remembered)."""
    return _map_field(smap, cell)


@functools.lru_cache(maxsize=4)
def _hypot_table(n: int) -> npt.NDArray[np.float64]:
    """math.hypot(a, b) for a, b in range(n), as [a, b]: the square root of
    the exact integer a^2 + b^2, which IEEE 754 rounds correctly, as the C
    library's hypot does (equal for every a, b < 600 here; np.hypot is not)."""
    k = np.arange(n, dtype=np.float64)
    table = np.sqrt((k * k)[:, None] + (k * k)[None, :])
    table.setflags(write=False)
    return table


def _reaches(ok: npt.NDArray[np.bool_], s: tuple[int, int], t: tuple[int, int]) -> bool:
    """Whether cell ``t`` can be reached from ``s`` by steps to any of the
    eight neighbours through cells ``ok`` is True at (``s`` itself need not
    be ok): one labelling of ``ok``'s 8-connected components."""
    if not ok[t]:
        return False
    cells = ok.copy()
    cells[s] = True
    labels, _ = ndimage.label(cells, structure=_EIGHT)
    return bool(labels[s] == labels[t])


_EIGHT = np.ones((3, 3), dtype=bool)


Discs = tuple[tuple[float, float, float], ...]


@functools.lru_cache(maxsize=16)
def _fixed_room(smap: StaticMap, fixed: Discs, need: float, prefer: float,
                cell: float) -> npt.NDArray[np.float64]:
    """:func:`_grid_room` of the map and discs ``fixed`` alone (remembered:
    they are the same for every candidate of a search)."""
    room = _lower(_map_field(smap, cell) - need, fixed, prefer, cell)
    room.setflags(write=False)
    return room


def _grid_room(smap: StaticMap, discs: Discs, need: float, prefer: float, cell: float,
               fixed: Discs = ()) -> np.ndarray:
    """Each grid cell's room for :func:`grid_route`: its clearance from the
    map beyond ``need``, and from each disc (x, y, radius) of ``discs`` and
    ``fixed``."""
    return _lower(_fixed_room(smap, fixed, need, prefer, cell).copy(), discs, prefer, cell)


def _lower(room: npt.NDArray[np.float64], discs: Discs, prefer: float,
           cell: float) -> npt.NDArray[np.float64]:
    """``room`` lowered, in place, to each cell's clearance from each disc,
    within the window of cells round it that the disc can matter to."""
    if not discs:
        return room
    nx, ny = room.shape
    d = np.array(discs)
    cx, cy, rad = d[:, 0], d[:, 1], d[:, 2]
    # Each disc's window [i0, i1) x [j0, j1), as int() truncates.
    i0 = np.maximum(0, ((cx - rad - prefer) / cell).astype(int))
    i1 = np.minimum(nx, ((cx + rad + prefer) / cell).astype(int) + 2)
    j0 = np.maximum(0, ((cy - rad - prefer) / cell).astype(int))
    j1 = np.minimum(ny, ((cy + rad + prefer) / cell).astype(int) + 2)
    wi, wj = max(1, int((i1 - i0).max())), max(1, int((j1 - j0).max()))
    ii = i0[:, None] + np.arange(wi)  # (disc, wi)
    jj = j0[:, None] + np.arange(wj)
    xs = (ii + 0.5) * cell
    ys = (jj + 0.5) * cell
    near = np.hypot(xs[:, :, None] - cx[:, None, None],
                    ys[:, None, :] - cy[:, None, None]) - rad[:, None, None]
    for k, (a0, a1, b0, b1) in enumerate(zip(i0.tolist(), i1.tolist(), j0.tolist(),
                                             j1.tolist(), strict=True)):
        if a1 > a0 and b1 > b0:
            win = room[a0:a1, b0:b1]
            np.minimum(win, near[k, :a1 - a0, :b1 - b0], out=win)
    return room


def grid_route(smap: StaticMap, start: Point, goal: Point, discs: Discs, need: float,
               prefer: float, escape: float, cell: float, fixed: Discs = ()
               ) -> tuple[Point, ...] | None:
    """A route from ``start`` to ``goal`` that keeps ``need`` from the map's
    obstacles and walls and keeps out of each disc (x, y, radius) of
    ``discs`` and ``fixed`` (those the same call after call: their part of
    the grid is remembered), or None.

    A* on a grid of ``cell`` m squares; a cell's room c is its clearance
    beyond those, at its centre (so along the route to within half a cell's
    diagonal), and a step costs its length times 1 + (prefer - c) / prefer
    where c < prefer, so the route runs down the middle of a narrow passage
    rather than along one side of it. Cells within ``escape`` of the start are
    passable whatever their room (the start itself may stand close to a
    neighbour). The grid path is then pulled straight wherever a straight leg
    has as much room (up to ``prefer``) as the cells it replaces. Returns the
    waypoints after ``start``, ending at ``goal``. :class:`GridRoute` is the
    same search spread over calls."""
    search = GridRoute(smap, start, goal, discs, need, prefer, escape, cell, fixed)
    search.advance(math.inf)
    return search.result


#: :class:`GridRoute`'s work, in A* cells expanded (about 4 us each here):
#: what its setup costs (the room grid, the passable cells, one labelling),
#: and one straight-leg check of the path's pulling (about 20-30 us). The
#: setup takes 0.3-0.5 ms, less than its count says; the count stays, so
#: that the leader's searches end on the ticks they did.
ROUTE_SETUP_WORK = 400
ROUTE_STRAIGHT_WORK = 8


class GridRoute:
    """:func:`grid_route` as a search that can stop and go on: each
    :meth:`advance` does about as much work as it is given (in A* cells
    expanded, see :data:`ROUTE_SETUP_WORK`) and says whether the search has
    ended; :attr:`result` is then the route or None. The steps and their
    order are :func:`grid_route`'s, so the route is the same however the work
    is cut."""

    def __init__(self, smap: StaticMap, start: Point, goal: Point, discs: Discs, need: float,
                 prefer: float, escape: float, cell: float, fixed: Discs = ()) -> None:
        self._args = (smap, discs, need, prefer, escape, cell, fixed)
        self.start, self.goal = start, goal
        self.done = False
        self.result: tuple[Point, ...] | None = None
        self._astar: _GridAstar | None = None
        self._pull: _Pull | None = None

    def advance(self, work: float) -> bool:
        """Spend about ``work`` on the search (setup, A*, pulling straight, in
        that order; the setup is never cut); whether it has ended."""
        while not self.done and work > 0:
            if self._pull is not None:
                work = self._pull.advance(work)
                if self._pull.out is not None:
                    self.result, self.done = self._pull.out, True
            elif self._astar is not None:
                work = self._astar.advance(work)
                if self._astar.cells is not None:
                    self._pull = self._astar_pull(self._astar.cells, self._astar.room)
            else:
                work -= ROUTE_SETUP_WORK
                self._astar = self._setup()
                if self._astar is None:
                    self.done = True
        if self.done:  # an ended search keeps its result only (the leader remembers many)
            self._astar = self._pull = None
        return self.done

    def _setup(self) -> _GridAstar | None:
        smap, discs, need, prefer, escape, cell, fixed = self._args
        room = _grid_room(smap, discs, need, prefer, cell, fixed)
        nx, ny = room.shape

        def index(p: Point) -> tuple[int, int]:
            return (min(nx - 1, max(0, int(p[0] / cell))), min(ny - 1, max(0, int(p[1] / cell))))

        s, t = index(self.start), index(self.goal)
        if room[t] <= 0.0:
            return None
        esc = escape / cell
        # Passable cells, on a grid with a border of impassable ones so that a
        # neighbour never needs a bounds check; cell (i, j) is i * my + j of the
        # flat lists, which orders cells as (i, j) pairs do.
        ok = np.zeros((nx + 2, ny + 2), dtype=bool)
        ok[1:-1, 1:-1] = room > 0.0
        e = int(esc)
        for i in range(max(0, s[0] - e), min(nx, s[0] + e + 1)):
            for j in range(max(0, s[1] - e), min(ny, s[1] + e + 1)):
                if math.hypot(i - s[0], j - s[1]) <= esc:
                    ok[i + 1, j + 1] = True
        if not _reaches(ok, (s[0] + 1, s[1] + 1), (t[0] + 1, t[1] + 1)):
            return None
        return _GridAstar(ok, room, s, t, prefer, cell)

    def _astar_pull(self, cells: list[tuple[int, int]], room: npt.NDArray[np.float64]
                    ) -> _Pull:
        cell, prefer = self._args[5], self._args[3]
        pts = [self.start, *(((i + 0.5) * cell, (j + 0.5) * cell) for i, j in cells[1:-1]),
               self.goal]
        return _Pull(pts, [float(room[i, j]) for i, j in cells], room, prefer, cell)


class _GridAstar:
    """:func:`grid_route`'s A* from cell ``s`` to ``t`` over the passable
    cells ``ok`` (bordered), in slices (:meth:`advance`); :attr:`cells` is
    then the path's cells, ``s`` first, and :attr:`room` the room grid the
    path is pulled straight on. ``t`` must be reachable."""

    def __init__(self, ok: np.ndarray, room: np.ndarray, s: tuple[int, int],
                 t: tuple[int, int], prefer: float, cell: float) -> None:
        nx, ny = room.shape
        my = self._my = ny + 2
        self.room = room
        # The grids as flat buffers read one cell at a time: no Python object
        # per cell (a search reads a few hundred of its 10,000-odd cells).
        self._passable = ok.tobytes()
        # A step's cost factor and the cell's distance to the goal, as the
        # scalar expressions 1 + max(0, prefer - c) / prefer and
        # math.hypot(i - ti, j - tj) * cell would give them.
        pad = np.zeros((nx + 2, my))
        pad[1:-1, 1:-1] = 1.0 + np.maximum(0.0, prefer - room) / prefer
        self._weight = pad.reshape(-1).data
        table = _hypot_table(max(nx, ny))
        pad = np.zeros((nx + 2, my))
        pad[1:-1, 1:-1] = (table[np.abs(np.arange(nx) - t[0])][:, np.abs(np.arange(ny) - t[1])]
                           * cell)
        self._guess = pad.reshape(-1).data
        self._steps = [(di * my + dj, math.hypot(di, dj) * cell) for di in (-1, 0, 1)
                       for dj in (-1, 0, 1) if di or dj]
        self._sk, self._tk = (s[0] + 1) * my + s[1] + 1, (t[0] + 1) * my + t[1] + 1
        self._dist = [math.inf] * ((nx + 2) * my)
        self._dist[self._sk] = 0.0
        self._prev = [-1] * ((nx + 2) * my)
        self._heap = [(0.0, 0.0, self._sk)]
        self.cells: list[tuple[int, int]] | None = None

    def advance(self, work: float) -> float:
        """Expand up to ``work`` cells; the work left over."""
        heap, dist, prev = self._heap, self._dist, self._prev
        passable, weight, guess, steps, tk = (self._passable, self._weight, self._guess,
                                              self._steps, self._tk)
        pop, push = heapq.heappop, heapq.heappush
        while heap and work > 0:
            work -= 1
            _, d, c = pop(heap)
            if c == tk:
                heap.clear()
                break
            if d > dist[c]:
                continue
            for off, ln in steps:
                k = c + off
                if not passable[k]:
                    continue
                nd = d + ln * weight[k]
                if nd < dist[k]:
                    dist[k] = nd
                    prev[k] = c
                    push(heap, (nd + guess[k], nd, k))
        if not heap:
            flat = [tk]
            while flat[-1] != self._sk:
                flat.append(prev[flat[-1]])
            my = self._my
            self.cells = [(k // my - 1, k % my - 1) for k in reversed(flat)]
        return work


class _Pull:
    """The grid path ``pts`` (cell rooms ``rooms``; ``room`` the room grid)
    pulled straight wherever a straight leg has as much room, up to
    ``prefer``, as the cells it replaces, in slices (:meth:`advance`);
    :attr:`out` is then the waypoints after the first."""

    def __init__(self, pts: list[Point], rooms: list[float], room: npt.NDArray[np.float64],
                 prefer: float, cell: float) -> None:
        self._pts, self._rooms = pts, rooms
        self._nx, self._ny = room.shape
        self._rl = room.reshape(-1).data  # room[i, j] is rl[i * ny + j]
        self._prefer, self._cell = prefer, cell
        self._legs: list[Point] = []
        self._a = 0
        self._b = 1
        self.out: tuple[Point, ...] | None = None

    def _straight(self, a: int, b: int) -> bool:
        rl, pts, cell = self._rl, self._pts, self._cell
        nx, ny = self._nx, self._ny
        low = min(min(self._rooms[a:b + 1]), self._prefer) - 1e-9
        (ax, ay), (bx, by) = pts[a], pts[b]
        ex, ey = bx - ax, by - ay
        n = max(1, int(math.ceil(math.hypot(ex, ey) / (0.5 * cell))))
        for k in range(n + 1):  # index() inlined: this is the router's inner loop
            i = int((ax + ex * k / n) / cell)
            j = int((ay + ey * k / n) / cell)
            i = 0 if i < 0 else nx - 1 if i >= nx else i
            j = 0 if j < 0 else ny - 1 if j >= ny else j
            if rl[i * ny + j] < low:
                return False
        return True

    def advance(self, work: float) -> float:
        """Check up to ``work`` / :data:`ROUTE_STRAIGHT_WORK` legs; the work left over."""
        pts = self._pts
        a, b = self._a, self._b
        while a < len(pts) - 1:
            if b + 1 < len(pts):
                if work <= 0:
                    self._a, self._b = a, b
                    return work
                work -= ROUTE_STRAIGHT_WORK
                if self._straight(a, b + 1):
                    b += 1
                    continue
            self._legs.append(pts[b])
            a, b = b, b + 1
        self.out = tuple((float(px), float(py)) for px, py in self._legs)
        return work

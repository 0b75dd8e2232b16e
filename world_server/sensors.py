"""The simulated sensors: range ring and range-and-bearing, for all robots at once.

Everything here is plain numpy over arrays of poses, with no pymunk, so the
geometry can be tested against hand calculations. :class:`~world_server.world.World`
feeds it the physics state once per tick.

Conventions (those of ``robot_agent.interfaces``): map frame in m, angles in
rad counter-clockwise; a robot's frame has x forward. Robots are circles of
one radius ``r``; a range reading is measured from the robot's *surface*,
i.e. the distance along the ray from the robot's centre to the first surface
hit, minus ``r``, clipped to ``[0, s_max]``. A robot never sees itself.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

_TAU = 2.0 * np.pi
#: Tolerance on the segment parameter u (dimensionless), see RangeRing.read.
_U_SLACK = 1e-12


def cos_sin(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``cos`` and ``sin`` of each element, by the C library's (``math``).

    Not ``np.cos`` and ``np.sin``: on a CPU with AVX-512, numpy computes sin,
    cos, arctan2 (and exp, log, power) with Intel's SVML, whose last bit
    differs from the C library's (numpy issue 23523), so the same seed would
    give another trajectory on another machine. The world's arrays are a few
    dozen long, so the element loop costs next to nothing.
    """
    vals = a.ravel().tolist()
    c = np.fromiter(map(math.cos, vals), np.float64, a.size).reshape(a.shape)
    s = np.fromiter(map(math.sin, vals), np.float64, a.size).reshape(a.shape)
    return c, s


def arctan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``atan2`` of each pair by ``math.atan2``; see :func:`cos_sin` for why not
    ``np.arctan2``."""
    return np.fromiter(map(math.atan2, y.ravel().tolist(), x.ravel().tolist()), np.float64,
                       y.size).reshape(y.shape)


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles (rad) to (-pi, pi]; ``-pi`` maps to ``+pi`` as the contract says.

    Angles already in range come back bit for bit (the modulo would round them).
    """
    inside = (a > -np.pi) & (a <= np.pi)
    out: np.ndarray = np.where(inside, a, np.pi - np.mod(np.pi - a, _TAU))
    return out


def static_segments(
    size: tuple[float, float],
    obstacles: Sequence[Sequence[tuple[float, float]]],
) -> tuple[np.ndarray, np.ndarray]:
    """The line segments a ray can hit that never move, in the map frame.

    Returns ``(start, edge)``, each (S, 2) float64 in m: segment ``s`` runs
    from ``start[s]`` to ``start[s] + edge[s]``. The four arena walls come
    first (bottom, right, top, left), then every edge of every obstacle
    polygon in scenario order.
    """
    w, h = size
    corners = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]
    polys: list[Sequence[tuple[float, float]]] = [corners, *obstacles]
    a: list[tuple[float, float]] = []
    b: list[tuple[float, float]] = []
    for poly in polys:
        n = len(poly)
        for i in range(n):
            a.append(poly[i])
            b.append(poly[(i + 1) % n])
    start = np.array(a, dtype=np.float64).reshape(-1, 2)
    end = np.array(b, dtype=np.float64).reshape(-1, 2)
    return start, end - start


class RangeRing:
    """The range ring of every robot, computed in one vectorised pass.

    Built once per world with what does not move (the static segments, the
    number of robots, the objects' radii); :meth:`read` is called once per
    tick. Rays go from each robot's centre along its heading plus each sensor
    angle; targets are the static segments, the other robots and the objects
    (circles).

    Only nearby targets are intersected: a target whose closest point is
    farther than ``r + s_max`` from a robot's centre cannot change any of its
    readings, so a broad phase over (robot, target) pairs keeps a handful of
    pairs and the rays are intersected with those alone.
    """

    def __init__(
        self,
        radius: float,
        sensing_range: float,
        sensor_angles: Sequence[float],
        seg_start: np.ndarray,
        seg_edge: np.ndarray,
        n_robots: int,
        object_radii: Sequence[float] | np.ndarray,
    ) -> None:
        """``radius``: r of every robot, m. ``sensing_range``: s_max from the surface, m.
        ``sensor_angles``: ray directions in the robot frame, rad.
        ``seg_start``/``seg_edge``: (S, 2) static segments, as from :func:`static_segments`.
        ``n_robots``: N. ``object_radii``: (M,) m, in the order :meth:`read` gets them."""
        self.radius = float(radius)
        self.sensing_range = float(sensing_range)
        self.angles = np.asarray(sensor_angles, dtype=np.float64)
        self.n_robots = int(n_robots)
        reach = self.radius + self.sensing_range  # nothing farther changes a reading
        self._reach = reach

        # Segments, plus one dummy segment that every robot's broad phase keeps
        # (its box is the whole plane) and that is too far away to matter (a
        # unit segment a million metres off): every robot then has at least one
        # pair, which lets one reduceat fold the pairs into readings.
        start = np.asarray(seg_start, dtype=np.float64).reshape(-1, 2)
        edge = np.asarray(seg_edge, dtype=np.float64).reshape(-1, 2)
        start = np.vstack((start, [[1e6, 1e6]]))
        edge = np.vstack((edge, [[1.0, 1.0]]))
        self._sx, self._sy = start[:, 0].copy(), start[:, 1].copy()
        self._ex, self._ey = edge[:, 0].copy(), edge[:, 1].copy()
        # Broad phase: the segment's bounding box grown by the reach.
        self._bcx = start[:, 0] + edge[:, 0] / 2
        self._bcy = start[:, 1] + edge[:, 1] / 2
        self._bhx = np.abs(edge[:, 0]) / 2 + reach
        self._bhy = np.abs(edge[:, 1]) / 2 + reach
        self._bhx[-1] = self._bhy[-1] = np.inf

        # Circles: robots, then objects. Broad phase on centre distance; a robot
        # keeps its own circle there too (so it always has a pair) and drops it
        # in the narrow phase.
        self._radii = np.concatenate((np.full(self.n_robots, self.radius),
                                      np.asarray(object_radii, dtype=np.float64)))
        self._radii2 = self._radii**2
        self._reach2 = (reach + self._radii) ** 2
        self._first = np.arange(self.n_robots)

        # Ray directions in world frame come from the heading by rotation.
        self._ca, self._sa = cos_sin(self.angles)

    def _starts(self, rows: np.ndarray) -> np.ndarray:
        """Index of each robot's first pair in ``rows`` (ascending, every robot present)."""
        starts: np.ndarray = np.searchsorted(rows, self._first)
        return starts

    def read(self, centres: np.ndarray, robot_theta: np.ndarray) -> np.ndarray:
        """Noise-free readings, (N, K) float64 in m, in ``[0, s_max]``.

        ``centres`` (N + M, 2) are the circles' centres, map frame, m: the N
        robots' first, then the M objects'. ``robot_theta`` (N,) are the
        robots' headings, rad.
        """
        n = self.n_robots
        cx = centres[:, 0]
        cy = centres[:, 1]
        x = cx[:n]
        y = cy[:n]
        ch, sh = cos_sin(robot_theta)
        ch, sh = ch[:, None], sh[:, None]
        # (N, K) unit ray directions, map frame: rotate the sensor angles by the heading.
        dx = ch * self._ca - sh * self._sa
        dy = sh * self._ca + ch * self._sa
        # inf and nan below stand for "no hit" and are expected.
        with np.errstate(divide="ignore", invalid="ignore"):
            # Segments. Solve c + t d = p + u e with 2-D cross products:
            # t = (p x e) / (d x e), u = (p x d) / (d x e), p from the centre c.
            rows, seg = np.nonzero(
                (np.abs(x[:, None] - self._bcx) <= self._bhx)
                & (np.abs(y[:, None] - self._bcy) <= self._bhy)
            )
            px = (self._sx[seg] - x[rows])[:, None]
            py = (self._sy[seg] - y[rows])[:, None]
            ex = self._ex[seg][:, None]
            ey = self._ey[seg][:, None]
            rdx = dx[rows]
            rdy = dy[rows]
            inv = 1.0 / (rdx * ey - rdy * ex)  # (P, K)
            t = (px * ey - py * ex) * inv
            u = (px * rdy - py * rdx) * inv
            # A ray parallel to a segment (d x e = 0) gets inf/nan and fails these
            # tests; it meets the segment's neighbours at the shared end point
            # instead. The slack on u keeps a ray through a vertex from slipping
            # between the two edges by rounding.
            miss = ~((t >= 0.0) & (u >= -_U_SLACK) & (u <= 1.0 + _U_SLACK))
            t[miss] = np.inf
            best = np.minimum.reduceat(t, self._starts(rows), axis=0)

            # Circles: |t d - w|^2 = R^2, w the circle's centre from the robot's:
            # t^2 - 2 b t + c0 = 0 with b = d.w, c0 = |w|^2 - R^2; near root
            # t = b - sqrt(b^2 - c0). With the origin outside the circle (c0 > 0)
            # the ray hits it iff b^2 >= c0 and b >= 0 (else it misses or the
            # circle is behind).
            wx = cx[None, :] - x[:, None]  # (N, C)
            wy = cy[None, :] - y[:, None]
            d2 = wx * wx + wy * wy
            rows, circ = np.nonzero(d2 < self._reach2)
            c0 = d2[rows, circ] - self._radii2[circ]
            c0[circ == rows] = np.inf  # oneself: never seen
            b = dx[rows] * wx[rows, circ][:, None] + dy[rows] * wy[rows, circ][:, None]
            disc = b * b - c0[:, None]
            hit = (disc >= 0.0) & (b >= 0.0)
            t = np.full_like(b, np.inf)
            np.subtract(b, np.sqrt(np.maximum(disc, 0.0)), out=t, where=hit)
            np.minimum(best, np.minimum.reduceat(t, self._starts(rows), axis=0), out=best)
            # A robot whose centre is inside a circle (c0 <= 0; deep overlap, which
            # contacts prevent) is blind: every ray starts inside a surface.
            best[rows[c0 <= 0.0]] = 0.0

        best -= self.radius
        np.maximum(best, 0.0, out=best)
        np.minimum(best, self.sensing_range, out=best)
        return best


def range_and_bearing(
    robot_xy: np.ndarray,
    robot_theta: np.ndarray,
    max_range: float,
    order: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every (observer, other robot) pair within ``max_range``, centre to centre.

    ``robot_xy`` (N, 2) m and ``robot_theta`` (N,) rad are the poses; ``order``
    (N,) int is the order in which to list each observer's neighbours (a
    permutation of robot indices). Returns four (P,) arrays: ``observer``
    (ascending), ``other`` (robot index; within one observer in ``order``),
    ``distance`` (m) and ``bearing`` (rad, the other's centre in the
    observer's frame, wrapped to (-pi, pi]). Nobody is its own neighbour.
    """
    ox = robot_xy[order, 0]
    oy = robot_xy[order, 1]
    dx = ox[None, :] - robot_xy[:, 0, None]  # [i, k]: to robot order[k] from robot i
    dy = oy[None, :] - robot_xy[:, 1, None]
    dist = np.hypot(dx, dy)
    near = dist <= max_range
    near[order, np.arange(order.size)] = False
    observer, k = np.nonzero(near)
    bearing = arctan2(dy[observer, k], dx[observer, k]) - robot_theta[observer]
    # The difference is within (-2 pi, 2 pi); the plain modulo wraps it (it may
    # round an in-range value by an ulp, which a bearing can afford).
    bearing = np.pi - np.mod(np.pi - bearing, _TAU)
    return observer, order[k], dist[observer, k], bearing

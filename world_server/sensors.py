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

from collections.abc import Sequence

import numpy as np

_TAU = 2.0 * np.pi
#: Tolerance on the segment parameter u (dimensionless), see RangeRing.read.
_U_SLACK = 1e-12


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

    Built once per world with the static geometry; :meth:`read` is called
    once per tick. Rays go from each robot's centre along its heading plus
    each sensor angle; targets are the static segments, the other robots and
    the objects (circles).
    """

    def __init__(
        self,
        radius: float,
        sensing_range: float,
        sensor_angles: Sequence[float],
        seg_start: np.ndarray,
        seg_edge: np.ndarray,
    ) -> None:
        """``radius``: r of every robot, m. ``sensing_range``: s_max from the surface, m.
        ``sensor_angles``: ray directions in the robot frame, rad.
        ``seg_start``/``seg_edge``: (S, 2) static segments, as from :func:`static_segments`."""
        self.radius = float(radius)
        self.sensing_range = float(sensing_range)
        self.angles = np.asarray(sensor_angles, dtype=np.float64)
        self.seg_start = np.ascontiguousarray(seg_start, dtype=np.float64)
        self.seg_edge = np.ascontiguousarray(seg_edge, dtype=np.float64)
        # Nothing beyond r + s_max along a ray can change a reading.
        self._reach = self.radius + self.sensing_range

    def read(
        self,
        robot_xy: np.ndarray,
        robot_theta: np.ndarray,
        object_xy: np.ndarray,
        object_r: np.ndarray,
    ) -> np.ndarray:
        """Noise-free readings, (N, K) float64 in m, in ``[0, s_max]``.

        ``robot_xy`` (N, 2) and ``robot_theta`` (N,) are the robots' poses
        (map frame, m and rad); ``object_xy`` (M, 2) and ``object_r`` (M,)
        the objects' centres and radii, m.
        """
        n = robot_xy.shape[0]
        phi = robot_theta[:, None] + self.angles[None, :]  # (N, K)
        dx = np.cos(phi)
        dy = np.sin(phi)
        best = np.full(phi.shape, self._reach)

        # Segments: solve c + t d = p + u e for (t, u); hit if t >= 0, 0 <= u <= 1.
        if self.seg_start.shape[0]:
            px = self.seg_start[None, :, 0] - robot_xy[:, 0, None]  # (N, S)
            py = self.seg_start[None, :, 1] - robot_xy[:, 1, None]
            ex = self.seg_edge[:, 0]
            ey = self.seg_edge[:, 1]
            denom = dx[:, :, None] * ey - dy[:, :, None] * ex  # (N, K, S)
            t_num = (px * ey - py * ex)[:, None, :]
            u_num = px[:, None, :] * dy[:, :, None] - py[:, None, :] * dx[:, :, None]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = t_num / denom
                u = u_num / denom
            # A ray parallel to a segment (denom 0) gives inf/nan and fails these tests;
            # it meets the segment's neighbours at the shared end point instead. The
            # slack on u keeps a ray through a vertex from slipping between the two
            # edges by rounding.
            hit = (t >= 0.0) & (u >= -_U_SLACK) & (u <= 1.0 + _U_SLACK)
            best = np.minimum(best, np.where(hit, t, np.inf).min(axis=2))

        # Circles: other robots and objects. |c + t d - q|^2 = R^2 with w = q - c:
        # t^2 - 2 (d.w) t + |w|^2 - R^2 = 0.
        cx = np.concatenate((robot_xy[:, 0], object_xy[:, 0]))
        cy = np.concatenate((robot_xy[:, 1], object_xy[:, 1]))
        cr = np.concatenate((np.full(n, self.radius), object_r))
        wx = cx[None, :] - robot_xy[:, 0, None]  # (N, C)
        wy = cy[None, :] - robot_xy[:, 1, None]
        c0 = wx * wx + wy * wy - cr * cr
        c0[np.arange(n), np.arange(n)] = np.inf  # never oneself
        b = dx[:, :, None] * wx[:, None, :] + dy[:, :, None] * wy[:, None, :]  # (N, K, C)
        disc = b * b - c0[:, None, :]
        sq = np.sqrt(np.maximum(disc, 0.0))
        # The near root; a circle overlapping the ray's origin (far root >= 0 > near
        # root) reads 0. Circles wholly behind the origin are missed.
        t = np.where((disc >= 0.0) & (b + sq >= 0.0), np.maximum(b - sq, 0.0), np.inf)
        best = np.minimum(best, t.min(axis=2))

        out: np.ndarray = np.clip(best - self.radius, 0.0, self.sensing_range)
        return out


def range_and_bearing(
    robot_xy: np.ndarray, robot_theta: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Centre-to-centre distance (m) and bearing (rad, in the observer's frame,
    wrapped to (-pi, pi]) of every robot ``j`` seen from every robot ``i``.

    Returns two (N, N) float64 arrays indexed ``[i, j]``; the diagonal is
    meaningless (distance 0).
    """
    dx = robot_xy[None, :, 0] - robot_xy[:, 0, None]
    dy = robot_xy[None, :, 1] - robot_xy[:, 1, None]
    dist = np.hypot(dx, dy)
    bearing = wrap_angle(np.arctan2(dy, dx) - robot_theta[:, None])
    return dist, bearing

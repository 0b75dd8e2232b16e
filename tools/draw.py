"""Drawing a run record with matplotlib: what plot, frames and animate share.

Nothing here touches pyplot or matplotlib's global state: every figure is a
:class:`~matplotlib.figure.Figure` on its own Agg canvas, so the tools run
headless and side by side. Colours come from ``world_server.recorder`` so the
pictures match the Foxglove scene.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon, Rectangle
from matplotlib.text import Text
from swarm_tools.record import Record

from world_server.recorder import (
    GOAL_COLOUR,
    OBSTACLE_COLOUR,
    ROLE_COLOURS,
    STATE_COLOURS,
    robot_colour,
    state_colour,
)

DPI = 150
#: Pad round the team in a zoomed view, m.
TEAM_PAD = 0.35
VEDF_COLOUR = (0.75, 0.0, 0.55)
#: p1/p2 labels sit this many robot radii beyond the point, away from the leader:
#: clear of the head guider standing on the point (1 r) and of the label's own size.
VEDF_LABEL_OFFSET = 1.9
ARENA_FILL = (0.97, 0.97, 0.95)


@dataclass(frozen=True, slots=True)
class Box:
    """An axis-aligned view window in the map frame, m."""

    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        return self.y1 - self.y0


def new_figure(width_in: float, height_in: float, dpi: int = DPI) -> Figure:
    fig = Figure(figsize=(width_in, height_in), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def colours(record: Record) -> list[tuple[float, float, float]]:
    """Each robot's role colour (row 2 guiders in their own shade)."""
    rows = record.geometry.rows
    return [
        robot_colour(role, rows.get(rid, 0))
        for rid, role in zip(record.robot_ids, record.roles, strict=False)
    ]


#: How far towards white a row's tail guider's trail is blended (its head: not at all).
TRAIL_FADE = 0.6


def trail_colours(record: Record) -> list[tuple[float, float, float]]:
    """Trail colours: the role's, with each row's guiders running from the row's
    colour at the head to a light tint at the tail, so that 14 trails of two
    colours can be told apart (and their order along the row read off)."""
    base = colours(record)
    rows = record.geometry.rows
    members: dict[int, list[int]] = {}
    for k, rid in enumerate(record.robot_ids):
        if rid in rows:
            members.setdefault(rows[rid], []).append(k)
    out = list(base)
    for ks in members.values():
        for rank, k in enumerate(ks):
            f = TRAIL_FADE * rank / max(len(ks) - 1, 1)
            c = base[k]
            out[k] = (c[0] + (1 - c[0]) * f, c[1] + (1 - c[1]) * f, c[2] + (1 - c[2]) * f)
    return out


def arena_box(record: Record) -> Box:
    """The arena, or where everything went if the scenario does not give its size."""
    size = record.geometry.size
    if size is not None:
        return Box(0.0, 0.0, size[0], size[1])
    pts = [record.robot_poses[..., :2].reshape(-1, 2), record.object_poses[..., :2].reshape(-1, 2)]
    xy = np.concatenate(pts) if any(p.size for p in pts) else np.zeros((1, 2))
    pad = 0.5
    return Box(
        float(xy[:, 0].min()) - pad,
        float(xy[:, 1].min()) - pad,
        float(xy[:, 0].max()) + pad,
        float(xy[:, 1].max()) + pad,
    )


def team_extent(record: Record, i: int) -> Box:
    """Bounding box of the living robots and the objects at tick ``i``."""
    r = record.geometry.robot_radius
    alive = [k for k, s in enumerate(record.states[i]) if s != "dead"] or list(
        range(len(record.robot_ids))
    )
    xy = record.robot_poses[i, alive, :2]
    if record.object_ids:
        xy = np.concatenate([xy, record.object_poses[i, :, :2]])
    return Box(
        float(xy[:, 0].min()) - r,
        float(xy[:, 1].min()) - r,
        float(xy[:, 0].max()) + r,
        float(xy[:, 1].max()) + r,
    )


def team_windows(record: Record, indices: Sequence[int]) -> list[Box]:
    """One window per tick, all the same size, each centred on the team and
    kept inside the arena where it fits."""
    ext = [team_extent(record, i) for i in indices]
    w = max(e.width for e in ext) + 2 * TEAM_PAD
    h = max(e.height for e in ext) + 2 * TEAM_PAD
    arena = arena_box(record)
    out = []
    for e in ext:
        cx, cy = (e.x0 + e.x1) / 2, (e.y0 + e.y1) / 2
        x0, y0 = cx - w / 2, cy - h / 2
        if w <= arena.width:
            x0 = min(max(x0, arena.x0), arena.x1 - w)
        if h <= arena.height:
            y0 = min(max(y0, arena.y0), arena.y1 - h)
        out.append(Box(x0, y0, x0 + w, y0 + h))
    return out


def style_axes(ax: Axes, view: Box, *, labels: bool = True) -> None:
    ax.set_xlim(view.x0, view.x1)
    ax.set_ylim(view.y0, view.y1)
    ax.set_aspect("equal", adjustable="box")
    ax.tick_params(labelsize=7)
    ax.grid(True, color=(0.88, 0.88, 0.88), linewidth=0.5, zorder=0)
    ax.set_axisbelow(True)
    if labels:
        ax.set_xlabel("x [m]", fontsize=8)
        ax.set_ylabel("y [m]", fontsize=8)


def draw_static(ax: Axes, record: Record) -> None:
    """Arena floor and walls, obstacles, goal circle."""
    g = record.geometry
    if g.size is not None:
        ax.add_patch(
            Rectangle(
                (0, 0),
                g.size[0],
                g.size[1],
                facecolor=ARENA_FILL,
                edgecolor=(0.15, 0.15, 0.15),
                linewidth=1.5,
                zorder=0.5,
            )
        )
    for poly in g.obstacles:
        ax.add_patch(
            Polygon(
                poly,
                closed=True,
                facecolor=OBSTACLE_COLOUR,
                edgecolor=(0.2, 0.2, 0.2),
                linewidth=0.8,
                zorder=1,
                hatch="//",
            )
        )
    if g.goal is not None and g.goal_radius > 0:
        ax.add_patch(
            Circle(
                g.goal,
                g.goal_radius,
                facecolor=(*GOAL_COLOUR, 0.15),
                edgecolor=GOAL_COLOUR,
                linewidth=1.2,
                linestyle="--",
                zorder=1,
            )
        )
        ax.text(
            g.goal[0],
            g.goal[1] + g.goal_radius + 0.03,
            "goal",
            ha="center",
            va="bottom",
            fontsize=7,
            color=(0.1, 0.45, 0.15),
            zorder=1,
            clip_on=True,
        )


def points_per_metre(fig: Figure, ax: Axes, view: Box) -> float:
    """Size of a metre on the drawn axes, in points (aspect is equal)."""
    pos = ax.get_position()
    w_pt = pos.width * fig.get_figwidth() * 72
    h_pt = pos.height * fig.get_figheight() * 72
    return min(w_pt / view.width, h_pt / view.height)


def leader_gammas(record: Record) -> np.ndarray:
    """Per tick, the leader's target heading gamma: its latest radio payload's
    ``gamma``, else its own heading (eq. (8) needs gamma)."""
    try:
        li = record.roles.index("leader")
    except ValueError:
        return np.full(record.n_ticks, np.nan)
    lid = record.robot_ids[li]
    out = record.robot_poses[:, li, 2].copy()
    last = math.nan
    for k, msgs in enumerate(record.radio):
        for sender, payload in msgs:
            if sender == lid and isinstance(payload, dict):
                g = payload.get("gamma")
                if isinstance(g, (int, float)) and not isinstance(g, bool) and math.isfinite(g):
                    last = float(g)
        if not math.isnan(last):
            out[k] = last
    return out


def vedf_points(
    record: Record, i: int, gamma: float
) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """p1 (right) and p2 (left) of eq. (8):
    p^L + (2 r + eps) (cos(gamma -+ pi/2), sin(gamma -+ pi/2))."""
    try:
        li = record.roles.index("leader")
    except ValueError:
        return None
    x, y = record.robot_poses[i, li, 0], record.robot_poses[i, li, 1]
    d = 2 * record.geometry.robot_radius + record.geometry.margin
    p1 = (
        float(x + d * math.cos(gamma - math.pi / 2)),
        float(y + d * math.sin(gamma - math.pi / 2)),
    )
    p2 = (
        float(x + d * math.cos(gamma + math.pi / 2)),
        float(y + d * math.sin(gamma + math.pi / 2)),
    )
    return p1, p2


def states_in(record: Record) -> list[str]:
    """Every FSM state the record shows, the paper's first, in a stable order."""
    seen = {s for tick in record.states for s in tick}
    known = [s for s in STATE_COLOURS if s in seen]
    return known + sorted(seen - set(known))


def _text_colour(rgb: Sequence[float]) -> str:
    lum = 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2]
    return "black" if lum > 0.55 else "white"


class TeamArtists:
    """The robots, objects and VEDF points of one tick, drawn once and updated in place.

    Robots are circles of their true radius filled with their FSM state's
    colour and edged with their role's, with a heading tick and an id label.
    ``trail`` seconds of trajectory are drawn behind each robot (0: none).
    """

    def __init__(
        self,
        ax: Axes,
        record: Record,
        font_size: float,
        *,
        vedf: bool = True,
        trail: float = 0.0,
        animated: bool = False,
    ) -> None:
        self.record = record
        self.gammas = leader_gammas(record) if vedf else None
        self.leader = record.roles.index("leader") if "leader" in record.roles else None
        self.trail_ticks = 0
        if trail > 0 and record.n_ticks > 1:
            dt = float(np.median(np.diff(record.times)))
            self.trail_ticks = max(1, int(round(trail / dt)))
        role_c = colours(record)
        # Drawn in this order: artists of equal zorder stack in the order they were added.
        self.trails = self._add_trails(ax, role_c, animated)
        self.objects, self.object_labels = self._add_objects(ax, font_size, animated)
        self.bodies, self.headings, self.labels = self._add_robots(
            ax, role_c, font_size, animated
        )
        self.vedf: Line2D | None = None
        self.vedf_labels: list[Text] = []
        if vedf:
            self.vedf, self.vedf_labels = self._add_vedf(ax, font_size, animated)

    def _add_trails(self, ax: Axes, role_c: Sequence[Any], animated: bool) -> list[Line2D]:
        """A trail line a robot in its role's colour, if trails are drawn."""
        trails: list[Line2D] = []
        if self.trail_ticks:
            for rc in role_c:
                (ln,) = ax.plot(
                    [], [], color=rc, linewidth=0.8, alpha=0.55, zorder=2, animated=animated
                )
                trails.append(ln)
        return trails

    def _add_objects(
        self, ax: Axes, font_size: float, animated: bool
    ) -> tuple[list[Circle], list[Text]]:
        """A disc of its radius and an id label an object."""
        g = self.record.geometry
        objects: list[Circle] = []
        labels: list[Text] = []
        for j, oid in enumerate(self.record.object_ids):
            ro = g.object_radii[j] if j < len(g.object_radii) else g.robot_radius
            oc = Circle(
                (0, 0),
                ro,
                facecolor=ROLE_COLOURS["object"],
                edgecolor=(0.40, 0.25, 0.10),
                linewidth=1.0,
                zorder=3,
                animated=animated,
            )
            ax.add_patch(oc)
            objects.append(oc)
            labels.append(
                ax.text(
                    0,
                    0,
                    oid,
                    ha="center",
                    va="center",
                    fontsize=font_size,
                    zorder=6,
                    color="black",
                    animated=animated,
                    clip_on=True,
                )
            )
        return objects, labels

    def _add_robots(
        self, ax: Axes, role_c: Sequence[Any], font_size: float, animated: bool
    ) -> tuple[list[Circle], list[Line2D], list[Text]]:
        """A body edged in its role's colour, a heading tick and an id label a robot."""
        r = self.record.geometry.robot_radius
        bodies: list[Circle] = []
        headings: list[Line2D] = []
        labels: list[Text] = []
        for k, rid in enumerate(self.record.robot_ids):
            body = Circle(
                (0, 0),
                r,
                facecolor="white",
                edgecolor=role_c[k],
                linewidth=1.8,
                zorder=4,
                animated=animated,
            )
            ax.add_patch(body)
            bodies.append(body)
            (ln,) = ax.plot(
                [],
                [],
                color="black",
                linewidth=1.0,
                zorder=5,
                animated=animated,
                solid_capstyle="round",
            )
            headings.append(ln)
            labels.append(
                ax.text(
                    0,
                    0,
                    rid,
                    ha="center",
                    va="center",
                    fontsize=font_size,
                    zorder=6,
                    fontweight="bold",
                    animated=animated,
                    clip_on=True,
                )
            )
        return bodies, headings, labels

    @staticmethod
    def _add_vedf(ax: Axes, font_size: float, animated: bool) -> tuple[Line2D, list[Text]]:
        """The markers of the VEDF points p1, p2 and their labels."""
        (points,) = ax.plot(
            [],
            [],
            linestyle="none",
            marker="x",
            markersize=5,
            markeredgewidth=1.4,
            color=VEDF_COLOUR,
            zorder=7,
            animated=animated,
        )
        labels: list[Text] = []
        for name in ("p1", "p2"):
            labels.append(
                ax.text(
                    0,
                    0,
                    name,
                    fontsize=max(font_size - 1, 4),
                    color=VEDF_COLOUR,
                    zorder=7,
                    ha="center",
                    va="center",
                    animated=animated,
                    clip_on=True,
                )
            )
        return points, labels

    def artists(self) -> list[Artist]:
        out: list[Artist] = [*self.trails, *self.objects, *self.bodies, *self.headings]
        out += [*self.labels, *self.object_labels]
        if self.vedf is not None:
            out += [self.vedf, *self.vedf_labels]
        return out

    def update(self, i: int) -> list[Artist]:
        rec = self.record
        r = rec.geometry.robot_radius
        poses = rec.robot_poses[i]
        for k, body in enumerate(self.bodies):
            x, y, th = poses[k]
            state = rec.states[i][k] if k < len(rec.states[i]) else "?"
            face = state_colour(state)
            body.set_center((x, y))
            body.set_facecolor(face)
            self.headings[k].set_data(
                [x + 0.45 * r * math.cos(th), x + r * math.cos(th)],
                [y + 0.45 * r * math.sin(th), y + r * math.sin(th)],
            )
            self.headings[k].set_color(_text_colour(face))
            self.labels[k].set_position((x, y))
            self.labels[k].set_color(_text_colour(face))
        for j, c in enumerate(self.objects):
            x, y = rec.object_poses[i, j, :2]
            c.set_center((x, y))
            self.object_labels[j].set_position((x, y))
        if self.trail_ticks:
            a = max(0, i - self.trail_ticks)
            for k, ln in enumerate(self.trails):
                ln.set_data(rec.robot_poses[a : i + 1, k, 0], rec.robot_poses[a : i + 1, k, 1])
        if self.vedf is not None and self.gammas is not None:
            pts = vedf_points(rec, i, float(self.gammas[i]))
            if pts is not None:
                self.vedf.set_data([pts[0][0], pts[1][0]], [pts[0][1], pts[1][1]])
                # A head guider stands on p1 or p2: put the label beyond it, on the side
                # away from the leader, so that it covers no robot.
                lx, ly = (poses[self.leader, :2] if self.leader is not None
                          else (0.5 * (pts[0][0] + pts[1][0]), 0.5 * (pts[0][1] + pts[1][1])))
                for lab, p in zip(self.vedf_labels, pts, strict=True):
                    ux, uy = p[0] - lx, p[1] - ly
                    norm = math.hypot(ux, uy) or 1.0
                    lab.set_position((p[0] + VEDF_LABEL_OFFSET * r * ux / norm,
                                      p[1] + VEDF_LABEL_OFFSET * r * uy / norm))
        return self.artists()


def state_handles(states: Sequence[str]) -> list[Any]:
    return [Patch(facecolor=state_colour(s), edgecolor=(0.3, 0.3, 0.3), label=s) for s in states]


def role_handles(record: Record, *, lines: bool = False) -> list[Any]:
    """One handle per role present (and per guider row), plus objects.

    A guider's row is the one the scenario starts it in: guiders change rows
    as they cycle round (a stranded row's guiders join the other row), so
    late in a run one physical row holds both colours."""
    rows = record.geometry.rows
    seen: dict[str, tuple[float, float, float]] = {}
    for rid, role in zip(record.robot_ids, record.roles, strict=False):
        name = role
        if role == "guider" and rows:
            name = f"guider, row {rows.get(rid, 1)} at start"
        seen.setdefault(name, robot_colour(role, rows.get(rid, 0)))
    order = ("leader", "pusher", "guider", "guider, row 1 at start", "guider, row 2 at start")
    items = sorted(
        seen.items(), key=lambda kv: (order.index(kv[0]) if kv[0] in order else 9, kv[0])
    )
    out: list[Any] = []
    for name, c in items:
        if lines:
            out.append(Line2D([], [], color=c, linewidth=2, label=name))
        else:
            out.append(Patch(facecolor="white", edgecolor=c, linewidth=2, label=f"{name} (edge)"))
    if record.object_ids:
        oc = ROLE_COLOURS["object"]
        out.append(
            Line2D([], [], color=oc, linewidth=3, label="objects")
            if lines
            else Patch(facecolor=oc, edgecolor=(0.40, 0.25, 0.10), label="objects")
        )
    return out


def scene_handles(record: Record) -> list[Any]:
    g = record.geometry
    out: list[Any] = []
    if g.obstacles:
        out.append(
            Patch(
                facecolor=OBSTACLE_COLOUR, edgecolor=(0.2, 0.2, 0.2), hatch="//", label="obstacle"
            )
        )
    if g.goal is not None:
        out.append(
            Patch(
                facecolor=(*GOAL_COLOUR, 0.15), edgecolor=GOAL_COLOUR, linestyle="--", label="goal"
            )
        )
    return out


def vedf_handle() -> Any:
    return Line2D(
        [],
        [],
        linestyle="none",
        marker="x",
        markersize=6,
        markeredgewidth=1.4,
        color=VEDF_COLOUR,
        label="p1, p2 (eq. 8)",
    )


def outcome(record: Record) -> str:
    s = record.summary
    if s is None:
        return "no summary (cut short)"
    if s.get("success") is True:
        return "success"
    if s.get("success") is False:
        reason = s.get("reason")
        return f"failed ({reason})" if reason else "failed"
    return "finished"


"""``swarm plot RECORD [-o FILE]``: every trajectory of a run on the arena (the paper's Fig. 9)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from swarm_tools import draw, figures
from swarm_tools.record import Record, load

from world_server.recorder import ROLE_COLOURS

WIDTH_IN = 12.0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "plot",
        help="picture of every robot's and object's trajectory (PNG, PDF or SVG)",
        description="Draw the arena, obstacles, goal and every robot's and object's "
        "trajectory, coloured by role, with start (hollow) and end (filled) markers.",
    )
    p.add_argument("record", help="run record (.mcap)")
    p.add_argument(
        "-o",
        "--output",
        help="file to write; .png, .pdf or .svg chooses the format "
        "(default: <record>-trajectories.png beside the record)",
    )
    p.set_defaults(func=run)


def render(record: Record, out: Path) -> Path:
    box = draw.arena_box(record)
    ax_w = WIDTH_IN - 1.0
    ax_h = ax_w * box.height / box.width
    legend_in, title_in = 0.4, 0.45
    fig = draw.new_figure(WIDTH_IN, ax_h + legend_in + title_in + 0.4)
    H = fig.get_figheight()
    ax = fig.add_axes((0.7 / WIDTH_IN, (legend_in + 0.4) / H, ax_w / WIDTH_IN, ax_h / H))
    draw.style_axes(ax, box)
    draw.draw_static(ax, record)
    ppm = draw.points_per_metre(fig, ax, box)
    font = max(4.0, min(7.0, 0.8 * record.geometry.robot_radius * ppm))
    if record.n_ticks:
        _robot_trajectories(ax, record, font)
        _object_trajectories(ax, record, font)
    handles = _legend_handles(record)
    fig.legend(
        handles=handles,
        loc="lower center",
        ncol=min(len(handles), 9),
        fontsize=8,
        frameon=False,
        bbox_to_anchor=(0.5, 0.02),
    )
    ax.set_title(
        f"{record.scenario_name}: trajectories over {record.duration:.1f} s "
        f"({record.n_ticks} ticks), {draw.outcome(record)}",
        fontsize=10,
    )
    figures.save_figure(fig, out)
    return out


def _robot_trajectories(ax: Axes, record: Record, font: float) -> None:
    """Every robot's trail, its start (hollow) and end (filled, with its id) disc."""
    cols = draw.colours(record)
    trail_cols = draw.trail_colours(record)
    r = record.geometry.robot_radius
    for k, rid in enumerate(record.robot_ids):
        xy = record.robot_poses[:, k, :2]
        guider = record.roles[k] == "guider"
        ax.plot(xy[:, 0], xy[:, 1], color=trail_cols[k], linewidth=0.7 if guider else 1.3,
                alpha=0.9, zorder=2.2 if guider else 2)
        ax.add_patch(
            Circle(xy[0], r, facecolor="none", edgecolor=cols[k], linewidth=1.0, zorder=3)
        )
        ax.add_patch(
            Circle(xy[-1], r, facecolor=cols[k], edgecolor="black", linewidth=0.6, zorder=4)
        )
        dead = record.states[-1][k] == "dead" if record.states[-1] else False
        x, y = xy[-1]
        ax.text(
            x,
            y,
            rid + ("\u2020" if dead else ""),
            ha="center",
            va="center",
            fontsize=font,
            color="white",
            fontweight="bold",
            zorder=5,
            clip_on=True,
        )


def _object_trajectories(ax: Axes, record: Record, font: float) -> None:
    """Every object's track, its start (dashed) and end (filled, with its id) disc."""
    g = record.geometry
    oc = ROLE_COLOURS["object"]
    for j, oid in enumerate(record.object_ids):
        ro = g.object_radii[j] if j < len(g.object_radii) else g.robot_radius
        xy = record.object_poses[:, j, :2]
        ax.plot(xy[:, 0], xy[:, 1], color=oc, linewidth=4.0, alpha=0.45, zorder=1.8)
        ax.add_patch(
            Circle(
                xy[0],
                ro,
                facecolor="none",
                edgecolor=oc,
                linewidth=1.2,
                linestyle="--",
                zorder=3,
            )
        )
        ax.add_patch(
            Circle(
                xy[-1],
                ro,
                facecolor=oc,
                edgecolor=(0.40, 0.25, 0.10),
                linewidth=0.8,
                zorder=4,
                alpha=0.9,
            )
        )
        x, y = xy[-1]
        ax.text(x, y, oid, ha="center", va="center", fontsize=font, zorder=5, clip_on=True)


def _legend_handles(record: Record) -> list[Any]:
    """The roles, start and end markers, the scene and (with guiders) the trail shading."""
    handles = draw.role_handles(record, lines=True)
    handles += [
        Line2D(
            [],
            [],
            linestyle="none",
            marker="o",
            markersize=7,
            markerfacecolor="none",
            markeredgecolor="black",
            label="start",
        ),
        Line2D(
            [],
            [],
            linestyle="none",
            marker="o",
            markersize=7,
            markerfacecolor="black",
            markeredgecolor="black",
            label="end",
        ),
        *draw.scene_handles(record),
    ]
    if "guider" in record.roles:
        head = draw.trail_colours(record)[record.roles.index("guider")]
        label = "guider trails: dark at a row's head, light at its tail"
        handles.append(Line2D([], [], color=head, linewidth=0.7, label=label))
    return handles


def run(args: argparse.Namespace) -> int:
    record, err = load(args.record)
    if record is None:
        print(f"swarm plot: {err}", file=sys.stderr)
        return 2
    if record.damage:
        print(
            f"swarm plot: warning: {record.damage}; plotting the {record.n_ticks} readable ticks",
            file=sys.stderr,
        )
    out = Path(args.output) if args.output else figures.default_name(args.record, "trajectories")
    try:
        figures.figure_format(out)
    except figures.FigureFormatError as exc:
        print(f"swarm plot: {exc}", file=sys.stderr)
        return 2
    try:
        render(record, out)
    except OSError as exc:
        print(f"swarm plot: cannot write {out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(out)
    return 0

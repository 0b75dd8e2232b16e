"""``swarm frames RECORD [--at T1 T2 ...] [-o FILE]``: snapshots of a run, a panel per time.

Each panel shows the robots as circles of their true radius, filled with
their FSM state's colour and edged with their role's, labelled with their
ids; the objects, obstacles and goal; and the VEDF reference points p1, p2 of
eq. (8) beside the leader, where the guiders of rows 1 and 2 line up.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from swarm_tools import draw, figures
from swarm_tools.record import Record, load

#: Panels when no ``--at`` is given, spread evenly over the run.
DEFAULT_PANELS = 6
PANEL_WIDTH_IN = 5.2


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "frames",
        help="picture of snapshots at chosen times (PNG, PDF or SVG)",
        description="One picture with a panel per time: robots coloured by FSM state, objects, "
        "obstacles, goal and the VEDF reference points p1, p2 of eq. (8).",
    )
    p.add_argument("record", help="run record (.mcap)")
    p.add_argument(
        "--at",
        nargs="+",
        type=float,
        metavar="T",
        help=f"simulated times, s (default: {DEFAULT_PANELS} spread over the run)",
    )
    p.add_argument(
        "--view",
        choices=("team", "arena"),
        default="team",
        help="zoom each panel on the team (default) or show the whole arena",
    )
    p.add_argument(
        "-o",
        "--output",
        help="file to write; .png, .pdf or .svg chooses the format "
        "(default: <record>-frames.png beside the record)",
    )
    p.set_defaults(func=run)


def default_times(record: Record, n: int = DEFAULT_PANELS) -> list[float]:
    if record.n_ticks == 0:
        return []
    t0, t1 = float(record.times[0]), float(record.times[-1])
    return [float(t) for t in np.linspace(t0, t1, n)]


def _grid(n: int, panel_aspect: float) -> tuple[int, int]:
    """Columns and rows that make the whole figure closest to 16:10."""
    best = (n, 1)
    best_err = math.inf
    for cols in range(1, n + 1):
        rows = math.ceil(n / cols)
        err = abs(math.log((cols * panel_aspect) / (rows * 1.1) / 1.6))
        if err < best_err:
            best, best_err = (cols, rows), err
    return best


def render(record: Record, times: Sequence[float], out: Path, view: str = "team") -> Path:
    if record.n_ticks == 0:
        raise ValueError("the record holds no ticks to draw")
    idx = [record.index_at(t) for t in times]
    if view == "team":
        windows = draw.team_windows(record, idx)
    else:
        windows = [draw.arena_box(record)] * len(idx)
    aspect = windows[0].width / windows[0].height
    cols, rows = _grid(len(idx), aspect)
    pw = PANEL_WIDTH_IN if cols > 1 else 10.0
    ph = pw / aspect
    title_in, legend_in, gap_in, left_in = 0.3, 0.75, 0.45, 0.5
    fig_w = cols * pw + (cols - 1) * gap_in + left_in + 0.2
    fig_h = rows * (ph + title_in) + (rows - 1) * gap_in + legend_in + 0.45
    fig = draw.new_figure(fig_w, fig_h)
    axes = []
    for n, (i, win) in enumerate(zip(idx, windows, strict=True)):
        c, rw = n % cols, n // cols
        x = left_in + c * (pw + gap_in)
        y = fig_h - 0.1 - (rw + 1) * (ph + title_in) - rw * gap_in
        ax = fig.add_axes((x / fig_w, y / fig_h, pw / fig_w, ph / fig_h))
        axes.append(ax)
        draw.style_axes(ax, win, labels=(c == 0 or rw == rows - 1))
        if c != 0:
            ax.set_ylabel("")
        if rw != rows - 1:
            ax.set_xlabel("")
        draw.draw_static(ax, record)
        ppm = draw.points_per_metre(fig, ax, win)
        font = max(4.0, min(8.0, 0.75 * record.geometry.robot_radius * ppm))
        team = draw.TeamArtists(ax, record, font)
        team.update(i)
        li = record.roles.index("leader") if "leader" in record.roles else None
        lead = f", L: {record.states[i][li]}" if li is not None and record.states[i] else ""
        ax.set_title(
            # A frame holds the poses after tick k's physics step, at (k + 1) dt.
            f"t = {record.times[i]:.2f} s (end of tick {int(record.ticks[i])}){lead}",
            fontsize=9,
            loc="left",
        )
    handles = draw.state_handles(draw.states_in(record)) + draw.role_handles(record)
    handles += [draw.vedf_handle(), *draw.scene_handles(record)]
    fig.legend(
        handles=handles,
        loc="lower center",
        ncol=min(len(handles), 7),
        fontsize=7.5,
        frameon=False,
        bbox_to_anchor=(0.5, 0.0),
        title="fill: FSM state; edge: role",
        title_fontsize=8,
    )
    figures.save_figure(fig, out)
    return out


def run(args: argparse.Namespace) -> int:
    record, err = load(args.record)
    if record is None:
        print(f"swarm frames: {err}", file=sys.stderr)
        return 2
    if record.n_ticks == 0:
        print(f"swarm frames: {args.record}: no readable ticks ({record.damage})", file=sys.stderr)
        return 1
    if record.damage:
        print(
            f"swarm frames: warning: {record.damage}; {record.n_ticks} ticks readable",
            file=sys.stderr,
        )
    times = args.at if args.at else default_times(record)
    late = [t for t in times if t > record.duration + 1e-9 or t < 0]
    if late:
        print(
            f"swarm frames: warning: {', '.join(f'{t:g}' for t in late)} s outside the "
            f"record (0 to {record.duration:.2f} s); drawing the nearest tick",
            file=sys.stderr,
        )
    out = Path(args.output) if args.output else figures.default_name(args.record, "frames")
    try:
        figures.figure_format(out)
    except figures.FigureFormatError as exc:
        print(f"swarm frames: {exc}", file=sys.stderr)
        return 2
    try:
        render(record, times, out, args.view)
    except OSError as exc:
        print(f"swarm frames: cannot write {out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(out)
    return 0

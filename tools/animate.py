"""``swarm animate RECORD [-o out.gif|.mp4] [--fps N] [--speed X]``: a run as a moving picture.

Frames are sampled from the record at ``fps`` frames per wall second and
``speed`` simulated seconds per wall second, drawn with matplotlib blitting
(the arena once, the robots per frame) and written as a GIF with pillow, or
as an MP4 through ffmpeg when it is on PATH and the output ends in ``.mp4``.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from PIL import Image
from swarm_tools import draw, figures
from swarm_tools.record import Record, load

#: Longest animation the default speed aims for, wall seconds.
TARGET_LENGTH = 30.0
WIDTH_IN = 9.0
DPI = 100


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "animate",
        help="GIF (or MP4) of a run",
        description="Animate a run record: robots coloured by FSM state with short trails, "
        "objects, obstacles, goal and the VEDF reference points.",
    )
    p.add_argument("record", help="run record (.mcap)")
    p.add_argument(
        "-o",
        "--output",
        help="out.gif or out.mp4 (default: <record>-animation.gif beside the record)",
    )
    p.add_argument("--fps", type=float, default=10.0, help="frames per second (default 10)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.add_argument(
        "--speed",
        type=float,
        default=None,
        help="simulated seconds per second of animation "
        f"(default: at least 1, fast enough to last at most {TARGET_LENGTH:.0f} s)",
    )
    p.add_argument(
        "--trail",
        type=float,
        default=4.0,
        help="seconds of trajectory drawn behind each robot (default 4)",
    )
    p.set_defaults(func=run)


def default_speed(record: Record) -> float:
    return max(1.0, record.duration / TARGET_LENGTH)


def frame_indices(record: Record, fps: float, speed: float) -> list[int]:
    """Tick indices to show: one every ``speed / fps`` simulated seconds, and the last tick."""
    if record.n_ticks == 0:
        return []
    t0, t1 = float(record.times[0]), float(record.times[-1])
    ts = np.arange(t0, t1, speed / fps)
    idx = [record.index_at(float(t)) for t in ts]
    if not idx or idx[-1] != record.n_ticks - 1:
        idx.append(record.n_ticks - 1)
    return idx


def frames(record: Record, indices: list[int], trail: float = 4.0) -> Iterator[np.ndarray]:
    """RGB images (H, W, 3) of the given ticks, all the same size."""
    box = draw.arena_box(record)
    ax_w = WIDTH_IN - 0.8
    ax_h = ax_w * box.height / box.width
    legend_in, title_in = 0.45, 0.35
    fig = draw.new_figure(WIDTH_IN, ax_h + legend_in + title_in + 0.45, dpi=DPI)
    H = fig.get_figheight()
    ax = fig.add_axes((0.55 / WIDTH_IN, (legend_in + 0.4) / H, ax_w / WIDTH_IN, ax_h / H))
    draw.style_axes(ax, box)
    draw.draw_static(ax, record)
    ppm = draw.points_per_metre(fig, ax, box)
    font = max(4.0, min(8.0, 0.75 * record.geometry.robot_radius * ppm))
    team = draw.TeamArtists(ax, record, font, trail=trail, animated=True)
    clock = ax.text(
        0.0, 1.02, "", transform=ax.transAxes, fontsize=9, ha="left", va="bottom", animated=True
    )
    ax.set_title(f"{record.scenario_name} ({draw.outcome(record)})", fontsize=9, loc="right")
    handles = draw.state_handles(draw.states_in(record)) + draw.role_handles(record)
    handles += [draw.vedf_handle()]
    fig.legend(
        handles=handles,
        loc="lower center",
        ncol=min(len(handles), 6),
        fontsize=7,
        frameon=False,
        bbox_to_anchor=(0.5, 0.0),
    )
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)  # type: ignore[attr-defined]
    for i in indices:
        canvas.restore_region(background)  # type: ignore[attr-defined]
        for a in team.update(i):
            ax.draw_artist(a)
        clock.set_text(f"t = {record.times[i]:6.2f} s")
        ax.draw_artist(clock)
        buf = np.asarray(canvas.buffer_rgba())  # type: ignore[attr-defined]
        yield buf[..., :3].copy()


def shared_palette(samples: Iterator[np.ndarray]) -> Image.Image:
    """One GIF palette from a few frames stacked: quicker than one per frame, and no flicker."""
    stack = np.concatenate(list(samples), axis=0)
    return Image.fromarray(stack).quantize(colors=255, method=Image.Quantize.MEDIANCUT)


def write_gif(images: Iterator[np.ndarray], out: Path, fps: float, palette: Image.Image) -> int:
    pics = []
    for rgb in images:
        pics.append(Image.fromarray(rgb).quantize(palette=palette, dither=Image.Dither.NONE))
    if not pics:
        raise ValueError("no frames to write")
    pics[0].save(
        out,
        save_all=True,
        append_images=pics[1:],
        duration=int(round(1000 / fps)),
        loop=0,
        optimize=False,
        disposal=1,
    )
    return len(pics)


def write_mp4(images: Iterator[np.ndarray], out: Path, fps: float, ffmpeg: str) -> int:
    first = next(images)
    h, w = first.shape[:2]
    cmd = [
        ffmpeg,
        "-loglevel",
        "error",
        "-y",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "rgb24",
        "-s",
        f"{w}x{h}",
        "-r",
        f"{fps:g}",
        "-i",
        "-",
        "-vf",
        "pad=ceil(iw/2)*2:ceil(ih/2)*2",
        "-pix_fmt",
        "yuv420p",
        str(out),
    ]
    n = 0
    with subprocess.Popen(cmd, stdin=subprocess.PIPE) as proc:
        assert proc.stdin is not None
        for rgb in (first, *images):
            proc.stdin.write(np.ascontiguousarray(rgb).tobytes())
            n += 1
        proc.stdin.close()
        if proc.wait() != 0:
            raise OSError(f"ffmpeg exited with status {proc.returncode}")
    return n


def _counted(images: Iterator[np.ndarray], n: int, quiet: bool) -> Iterator[np.ndarray]:
    from swarm_tools.progress import CountProgress

    with CountProgress(n, "animate: frames", quiet=quiet) as progress:
        for img in images:
            yield img
            progress.advance()


def render(
    record: Record,
    out: Path,
    fps: float = 10.0,
    speed: float | None = None,
    trail: float = 4.0,
    quiet: bool = True,
) -> int:
    """Write the animation; returns the number of frames."""
    if record.n_ticks == 0:
        raise ValueError("the record holds no ticks to draw")
    idx = frame_indices(record, fps, speed or default_speed(record))
    images = _counted(frames(record, idx, trail), len(idx), quiet)
    if out.suffix.lower() == ".mp4":
        ffmpeg = shutil.which("ffmpeg")
        if ffmpeg is None:
            raise FileNotFoundError("an .mp4 needs ffmpeg on PATH; write a .gif instead")
        return write_mp4(images, out, fps, ffmpeg)
    sample = idx[:: max(1, len(idx) // 6)]
    return write_gif(images, out, fps, shared_palette(frames(record, sample, trail)))


def run(args: argparse.Namespace) -> int:
    if args.fps <= 0 or (args.speed is not None and args.speed <= 0):
        print("swarm animate: --fps and --speed must be positive", file=sys.stderr)
        return 2
    record, err = load(args.record)
    if record is None:
        print(f"swarm animate: {err}", file=sys.stderr)
        return 2
    if record.n_ticks == 0:
        print(f"swarm animate: {args.record}: no readable ticks ({record.damage})", file=sys.stderr)
        return 1
    if record.damage:
        print(
            f"swarm animate: warning: {record.damage}; {record.n_ticks} ticks readable",
            file=sys.stderr,
        )
    out = (
        Path(args.output)
        if args.output
        else figures.default_name(args.record, "animation", ".gif")
    )
    if out.suffix.lower() not in (".gif", ".mp4"):
        print(f"swarm animate: {out}: the output must end in .gif or .mp4", file=sys.stderr)
        return 2
    try:
        n = render(record, out, args.fps, args.speed, args.trail, quiet=args.quiet)
    except FileNotFoundError as exc:
        print(f"swarm animate: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"swarm animate: cannot write {out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(f"{out} ({n} frames)")
    return 0

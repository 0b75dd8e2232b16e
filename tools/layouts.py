"""``swarm layouts``: random obstacle layouts, as scenario files, to try the
transport on layouts nobody tuned it for.

Seeded: the same ``--seed``, ``--count``, ``--kinds`` and ``--mirror`` write
the same files, byte for byte. The kinds come in turn, one of each per round:

* ``one``: a box on either side of the path, its inner edge 0.25-0.45 m from it;
* ``alt``: boxes on alternating sides, 0.6-1.2 m apart;
* ``poly``: a slanted convex quadrilateral on either side;
* ``turn``: a goal off the formation's axis, with a box half the time;
* ``three``: three objects past one box;
* ``bend``: a goal 30-90 degrees off the formation's heading, in a 7 x 5 m
  arena, with a box beside the formation's first metre, where the turn
  starts, on the inside or the outside of the turn;
* ``gap``: a gap between two boxes that admits one row only: one box's face
  is in a row's lane (it replaces that row), the other leaves room for one row;
* ``epuck``: the paper's e-puck team (6 guiders, r = 3.5 cm, 10 cm spacing, a
  cup and a ball) with its box on either side, in the 1.6 x 0.6 m pen.

The first five have the built-ins' 7 x 2 m arena, 14 guiders and the
formation of ``paper-one-obstacle``; ``--kinds one,alt,poly,turn,three``
draws exactly the files of the earlier, five-kind generator. ``--mirror``
also writes each layout's mirror image (``<name>-mirror.toml``: every
position reflected about the arena's horizontal centre line, headings
negated), since the method has no preferred side: a layout and its mirror
should both succeed. Each layout is checked by the scenario loader, and
drawn again if it refuses it (a polygon drawn concave, 2 in 6000), before
anything is written.

Example: ``swarm layouts /tmp/try --count 16 --seed 7 --mirror``, then
``swarm run /tmp/try/random7-00-one.toml`` for each.
"""

from __future__ import annotations

import argparse
import math
import random
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, cast

from world_server.scenario import ScenarioError, load_scenario_text

KINDS = ("one", "alt", "poly", "turn", "three", "bend", "gap", "epuck")
#: Draws of one layout before giving up (the scenario loader refuses a draw).
_DRAWS = 50

#: The e-puck team of ``paper-epuck-experiment`` (see that file for each value).
_EPUCK_ROBOT = """
[robot]
radius = 0.035
max_speed = 0.12
max_turn_rate = 3.0
max_accel = 0.25
max_turn_accel = 6.0
sensing_range = 0.05
sensor_angles_deg = [-10, -40, -90, -160, 160, 90, 40, 10]
neighbour_range = 0.5
comm_range = 0.25
margin = 0.01
"""


Box = tuple[float, float, float, float]
"""A rectangle as (cx, cy, w, h), m."""
Poly = tuple[tuple[float, float], ...]
"""A convex polygon's vertices, counter-clockwise, m."""


@dataclass(frozen=True)
class Layout:
    """One drawn layout, before it is written as TOML."""

    name: str
    kind: str
    comment: str
    maxt: float
    goal: tuple[float, float]
    radius: float
    objects: tuple[float, ...]
    obstacles: tuple[Box | Poly, ...]
    size: tuple[float, float] = (7.0, 2.0)
    leader: tuple[float, float] = (2.3, 1.0)
    heading: float = 0.0
    guiders: int = 14
    extra: str = ""
    """Formation and robot lines beyond the five-kind files' (spacing, [robot])."""


def _box_of(ob: Box | Poly) -> Box | None:
    return None if isinstance(ob[0], tuple) else cast(Box, ob)


def render(lay: Layout) -> str:
    """The layout as a scenario file (format 1)."""
    w, h = lay.size
    lx, ly = lay.leader
    gx, gy = lay.goal
    text = (f"# {lay.comment}.\nformat = 1\nname = \"{lay.name}\"\n"
            f"description = \"random layout: {lay.kind}\"\nmax_time = {lay.maxt}\n\n"
            f"[world]\nsize = [{w}, {h}]\n\n"
            f"[goal]\nposition = [{gx:.2f}, {gy:.2f}]\nradius = {lay.radius}\n\n"
            f"[formation]\nleader = [{lx}, {ly}]\nheading = {lay.heading:.4f}\n"
            f"guiders = {lay.guiders}\n")
    if lay.heading == 0.0:  # the five-kind generator's exact text
        text = text.replace("heading = 0.0000", "heading = 0.0")
    text += lay.extra
    for r in lay.objects:
        text += f"\n[[objects]]\nradius = {r}\n"
    for ob in lay.obstacles:
        box = _box_of(ob)
        if box is not None:
            cx, cy, bw, bh = box
            text += (f"\n[[obstacles]]\nbox = {{ center = [{cx:.2f}, {cy:.2f}], "
                     f"size = [{bw:.2f}, {bh:.2f}] }}\n")
        else:
            text += ("\n[[obstacles]]\nvertices = ["
                     + ", ".join(f"[{a:.2f}, {b:.2f}]" for a, b in cast(Poly, ob)) + "]\n")
    return text


def mirror(lay: Layout) -> Layout:
    """The layout reflected about the arena's horizontal centre line y = h / 2.

    The team is the same (row 1 still on the leader's right), so what was on
    row 1's side is now on row 2's. Polygons are listed in reverse so that
    they stay counter-clockwise.
    """
    h = lay.size[1]

    def ref(p: tuple[float, float]) -> tuple[float, float]:
        return (p[0], round(h - p[1], 6))

    obstacles: list[Box | Poly] = []
    for ob in lay.obstacles:
        box = _box_of(ob)
        if box is not None:
            cx, cy, bw, bh = box
            obstacles.append((cx, round(h - cy, 6), bw, bh))
        else:
            obstacles.append(tuple(ref(v) for v in reversed(cast(Poly, ob))))
    return replace(lay, name=f"{lay.name}-mirror", comment=lay.comment + ", mirrored",
                   goal=ref(lay.goal), leader=ref(lay.leader),
                   heading=-lay.heading if lay.heading else 0.0, obstacles=tuple(obstacles))


def _side_box(rnd: random.Random, x: float, side: int, axis: float = 1.0, top: float = 2.0,
              inner: tuple[float, float] = (0.25, 0.45)) -> tuple[Box, float]:
    """A box from x on, below (side -1) or above (+1) the path y = axis; its far end."""
    w = rnd.uniform(0.5, 1.1)
    h = rnd.uniform(0.4, 0.7)
    off = rnd.uniform(*inner)  # its inner edge from the path: the rows' lanes
    cy = axis - off - h / 2 if side < 0 else axis + off + h / 2
    cy = min(max(cy, h / 2 + 0.02), top - h / 2 - 0.02)
    return (round(x + w / 2, 2), round(cy, 2), round(w, 2), round(h, 2)), x + w


def _poly(rnd: random.Random, x: float, side: int) -> Poly:
    """A slanted convex quadrilateral from x on, below or above the path."""
    inner = rnd.uniform(0.25, 0.45)
    length = rnd.uniform(0.7, 1.2)
    depth = rnd.uniform(0.3, 0.5)
    slant = rnd.uniform(-0.15, 0.15)
    if side < 0:
        yi = 1.0 - inner
        v = [(x, yi - depth), (x + length, yi - depth - 0.1), (x + length - 0.2, yi + slant),
             (x + 0.2, yi - slant)]
        v = [(a, max(b, 0.05)) for a, b in v]
    else:
        yi = 1.0 + inner
        v = [(x + 0.2, yi + slant), (x + length - 0.2, yi - slant),
             (x + length, yi + depth + 0.1), (x, yi + depth)]
        v = [(a, min(b, 1.95)) for a, b in v]
    return tuple((round(a, 2), round(b, 2)) for a, b in v)


def _bend(rnd: random.Random, side: int) -> dict[str, Any]:
    """A goal 30-90 deg to the left of the heading; a box beside the first metre of path."""
    angle = math.radians(rnd.uniform(30.0, 90.0))
    dist = rnd.uniform(2.8, 3.8)
    gx = min(max(2.3 + dist * math.cos(angle), 0.8), 6.4)
    gy = min(max(1.0 + dist * math.sin(angle), 1.0), 4.4)
    box, _ = _side_box(rnd, rnd.uniform(2.5, 3.2), side, top=5.0)
    return {"goal": (gx, gy), "obstacles": (box,), "size": (7.0, 5.0), "maxt": 900.0,
            "radius": 0.4}


def _gap(rnd: random.Random, side: int) -> dict[str, Any]:
    """Two boxes side by side along the path, a gap between them for one row."""
    x = rnd.uniform(2.8, 4.0)
    length = rnd.uniform(0.6, 1.2)
    near = rnd.uniform(0.17, 0.25)   # this face is in the row's lane: it replaces the row
    far = rnd.uniform(0.38, 0.48)    # room for one row (centre 2r + eps out, r wide)
    boxes: list[Box] = []
    for face, s in ((near, side), (far, -side)):
        h = min(rnd.uniform(0.35, 0.6), 1.0 - face - 0.04)
        cy = 1.0 + s * (face + h / 2)
        boxes.append((round(x + length / 2, 2), round(cy, 2), round(length, 2), round(h, 2)))
    return {"obstacles": tuple(boxes)}


def _epuck(rnd: random.Random, side: int) -> dict[str, Any]:
    """The e-puck team, its box on either side just ahead of the formation."""
    w = rnd.uniform(0.10, 0.25)
    h = rnd.uniform(0.05, 0.10)
    off = rnd.uniform(0.06, 0.12)   # the built-in's is 0.07: at the row's inner edge
    x = rnd.uniform(0.45, 0.75)
    cy = 0.3 + side * (off + h / 2)
    gy = 0.3 + rnd.uniform(-0.08, 0.08)
    return {"size": (1.6, 0.6), "leader": (0.4, 0.3), "guiders": 6, "goal": (1.35, gy),
            "radius": 0.1, "objects": (0.035, 0.02), "maxt": 900.0,
            "extra": "spacing = 0.1\n" + _EPUCK_ROBOT,
            "obstacles": ((round(x + w / 2, 3), round(cy, 3), round(w, 3), round(h, 3)),)}


def layout(rnd: random.Random, seed: int, i: int, kinds: tuple[str, ...] = KINDS) -> Layout:
    """The i-th layout, drawn from ``rnd``."""
    kind = kinds[i % len(kinds)]
    spec: dict[str, Any] = {"goal": (6.3, 1.0), "radius": 0.4, "maxt": 700.0,
                            "objects": (0.14, 0.12), "obstacles": ()}
    side = rnd.choice([-1, 1])
    if kind == "one":
        spec["obstacles"] = (_side_box(rnd, rnd.uniform(2.7, 4.6), side)[0],)
    elif kind == "alt":
        first, end = _side_box(rnd, rnd.uniform(2.7, 3.2), side)
        spec["obstacles"] = (first, _side_box(rnd, end + rnd.uniform(0.6, 1.2), -side)[0])
    elif kind == "poly":
        spec["obstacles"] = (_poly(rnd, rnd.uniform(2.7, 4.4), side),)
    elif kind == "turn":
        gy = rnd.choice([rnd.uniform(0.5, 0.7), rnd.uniform(1.3, 1.5)])
        spec["goal"] = (rnd.uniform(5.6, 6.3), gy)
        if rnd.random() < 0.5:
            spec["obstacles"] = (_side_box(rnd, rnd.uniform(2.8, 3.6), side)[0],)
    elif kind == "three":
        spec.update(objects=(0.14, 0.12, 0.10), radius=0.45, maxt=900.0)
        spec["obstacles"] = (_side_box(rnd, rnd.uniform(2.8, 4.2), side)[0],)
    elif kind == "bend":
        spec.update(_bend(rnd, side))
    elif kind == "gap":
        spec.update(_gap(rnd, side))
    else:
        spec.update(_epuck(rnd, side))
    name = f"random{seed}-{i:02d}-{kind}"
    return Layout(name=name, kind=kind, comment=f"Drawn by `swarm layouts --seed {seed}` "
                  f"({kind}, number {i})", **spec)


def register(sub: Any) -> None:
    p = sub.add_parser("layouts", help="write random obstacle layouts (scenario files)",
                       description=__doc__.split("\n\n")[0] if __doc__ else None)
    p.add_argument("out", help="directory to write the files to (made if missing)")
    p.add_argument("--count", type=int, default=10, help="how many layouts (default 10)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--kinds", default=",".join(KINDS),
                   help=f"comma-separated kinds, drawn in turn (default all: {','.join(KINDS)})")
    p.add_argument("--mirror", action="store_true",
                   help="also write each layout's mirror image (NAME-mirror.toml)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=cmd_layouts)


def _draw(rnd: random.Random, seed: int, i: int, kinds: tuple[str, ...]) -> Layout | None:
    """A layout the loader accepts, or None after ``_DRAWS`` refused draws."""
    for _ in range(_DRAWS):
        lay = layout(rnd, seed, i, kinds)
        try:
            load_scenario_text(render(lay), lay.name)
            load_scenario_text(render(mirror(lay)), lay.name + "-mirror")
            return lay
        except ScenarioError:
            continue  # e.g. a polygon drawn concave (2 in 6000): draw it again
    return None


class LayoutError(Exception):
    """No layout the loader accepts (a generator bug) or an unknown kind: one line."""


def parse_kinds(text: str | Sequence[str]) -> tuple[str, ...]:
    """Kinds from ``"one,alt"`` or a list; LayoutError names an unknown one."""
    items = text.split(",") if isinstance(text, str) else list(text)
    kinds = tuple(str(k).strip() for k in items if str(k).strip())
    unknown = [k for k in kinds if k not in KINDS]
    if unknown or not kinds:
        raise LayoutError(f"unknown kind {unknown[0] if unknown else '(none)'!r}; "
                          f"choose from {', '.join(KINDS)}")
    return kinds


def generate(seed: int, count: int, kinds: tuple[str, ...] = KINDS, mirrored: bool = False,
             on_drawn: Callable[[], None] | None = None) -> list[Layout]:
    """``count`` seeded layouts (each followed by its mirror image with
    ``mirrored``), every one accepted by the loader; what ``swarm layouts`` writes."""
    rnd = random.Random(seed)
    out: list[Layout] = []
    for i in range(count):
        lay = _draw(rnd, seed, i, kinds)
        if lay is None:
            raise LayoutError(f"no valid layout number {i} in {_DRAWS} draws")
        out.extend((lay, mirror(lay)) if mirrored else (lay,))
        if on_drawn is not None:
            on_drawn()
    return out


def cmd_layouts(args: argparse.Namespace) -> int:
    try:
        kinds = parse_kinds(args.kinds)
    except LayoutError as exc:
        print(f"swarm layouts: --kinds: {exc}", file=sys.stderr)
        return 2
    if args.count < 1:
        print("swarm layouts: --count must be at least 1", file=sys.stderr)
        return 2
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        print(f"swarm layouts: {out} exists and is not a directory", file=sys.stderr)
        return 2
    from swarm_tools.progress import CountProgress

    with CountProgress(args.count, "layouts: drawn and validated", quiet=args.quiet) as progress:
        try:
            drawn = generate(args.seed, args.count, kinds, args.mirror, progress.advance)
        except LayoutError as exc:  # a generator bug: say so, write nothing
            print(f"swarm layouts: {exc}; nothing written", file=sys.stderr)
            return 2
    files = [(out / f"{lay.name}.toml", render(lay)) for lay in drawn]
    for path, _ in files:
        if path.exists():
            print(f"swarm layouts: {path} exists; nothing written (choose another "
                  "directory or seed)", file=sys.stderr)
            return 2
    out.mkdir(parents=True, exist_ok=True)
    for path, text in files:
        path.write_text(text)
    print("\n".join(str(p) for p, _ in files))
    return 0

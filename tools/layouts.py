"""``swarm layouts``: random obstacle layouts, as scenario files, to try the
transport on layouts nobody tuned it for.

Seeded: the same ``--seed`` and ``--count`` write the same files, byte for
byte. The kinds come in turn, one of each every five files, as the issue
lists them: ``one`` (a box on either side of the path, its inner edge
0.25-0.45 m from it), ``alt`` (boxes on alternating sides, 0.6-1.2 m apart),
``poly`` (a slanted convex quadrilateral on either side), ``turn`` (a goal
off the formation's axis, with a box half the time) and ``three`` (three
objects past one box). Every layout has the built-ins' 7 x 2 m arena, 14
guiders and the formation of ``paper-one-obstacle``; each layout is
checked by the scenario loader, and drawn again if it refuses it (a
polygon drawn concave, 2 in 6000), before anything is written.

Example: ``swarm layouts /tmp/try --count 20 --seed 7``, then
``swarm run /tmp/try/random7-00-one.toml`` for each.
"""

from __future__ import annotations

import argparse
import random
import sys
from pathlib import Path
from typing import Any

from world_server.scenario import ScenarioError, load_scenario_text

KINDS = ("one", "alt", "poly", "turn", "three")
#: Draws of one layout before giving up (the scenario loader refuses a draw).
_DRAWS = 50

_HEAD = """# Drawn by `swarm layouts --seed {seed}` ({kind}, number {i}).
format = 1
name = "{name}"
description = "random layout: {kind}"
max_time = {maxt}

[world]
size = [7.0, 2.0]

[goal]
position = [{gx:.2f}, {gy:.2f}]
radius = {gr}

[formation]
leader = [2.3, 1.0]
heading = 0.0
guiders = 14
"""


def _box(cx: float, cy: float, w: float, h: float) -> str:
    return (f"\n[[obstacles]]\nbox = {{ center = [{cx:.2f}, {cy:.2f}], "
            f"size = [{w:.2f}, {h:.2f}] }}\n")


def _side_box(rnd: random.Random, x: float, side: int) -> tuple[str, float]:
    """A box from x on, below (side -1) or above (+1) the path y = 1; its far end."""
    w = rnd.uniform(0.5, 1.1)
    h = rnd.uniform(0.4, 0.7)
    inner = rnd.uniform(0.25, 0.45)  # its inner edge from the path: the rows' lanes
    cy = 1.0 - inner - h / 2 if side < 0 else 1.0 + inner + h / 2
    cy = min(max(cy, h / 2 + 0.02), 2.0 - h / 2 - 0.02)
    return _box(x + w / 2, cy, w, h), x + w


def _poly(rnd: random.Random, x: float, side: int) -> str:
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
    return "\n[[obstacles]]\nvertices = [" + ", ".join(f"[{a:.2f}, {b:.2f}]" for a, b in v) + "]\n"


def layout(rnd: random.Random, seed: int, i: int) -> tuple[str, str]:
    """The i-th layout's (name, TOML text), drawn from ``rnd``."""
    kind = KINDS[i % len(KINDS)]
    gx, gy, gr, maxt = 6.3, 1.0, 0.4, 700.0
    objects = [0.14, 0.12]
    obstacles = ""
    side = rnd.choice([-1, 1])
    if kind == "one":
        obstacles += _side_box(rnd, rnd.uniform(2.7, 4.6), side)[0]
    elif kind == "alt":
        text, end = _side_box(rnd, rnd.uniform(2.7, 3.2), side)
        obstacles += text + _side_box(rnd, end + rnd.uniform(0.6, 1.2), -side)[0]
    elif kind == "poly":
        obstacles += _poly(rnd, rnd.uniform(2.7, 4.4), side)
    elif kind == "turn":
        gy = rnd.choice([rnd.uniform(0.5, 0.7), rnd.uniform(1.3, 1.5)])
        gx = rnd.uniform(5.6, 6.3)
        if rnd.random() < 0.5:
            obstacles += _side_box(rnd, rnd.uniform(2.8, 3.6), side)[0]
    else:
        objects, gr, maxt = [0.14, 0.12, 0.10], 0.45, 900.0
        obstacles += _side_box(rnd, rnd.uniform(2.8, 4.2), side)[0]
    name = f"random{seed}-{i:02d}-{kind}"
    text = _HEAD.format(seed=seed, kind=kind, i=i, name=name, maxt=maxt, gx=gx, gy=gy, gr=gr)
    for r in objects:
        text += f"\n[[objects]]\nradius = {r}\n"
    return name, text + obstacles


def register(sub: Any) -> None:
    p = sub.add_parser("layouts", help="write random obstacle layouts (scenario files)",
                       description=__doc__.split("\n\n")[0] if __doc__ else None)
    p.add_argument("out", help="directory to write the files to (made if missing)")
    p.add_argument("--count", type=int, default=10, help="how many layouts (default 10)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=cmd_layouts)


def cmd_layouts(args: argparse.Namespace) -> int:
    if args.count < 1:
        print("swarm layouts: --count must be at least 1", file=sys.stderr)
        return 2
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        print(f"swarm layouts: {out} exists and is not a directory", file=sys.stderr)
        return 2
    from swarm_tools.progress import CountProgress

    rnd = random.Random(args.seed)
    files = []
    with CountProgress(args.count, "layouts: drawn and validated", quiet=args.quiet) as progress:
        for i in range(args.count):
            path_text = _draw_valid(rnd, args.seed, i, out)
            if path_text is None:
                return 2
            files.append(path_text)
            progress.advance()
    out.mkdir(parents=True, exist_ok=True)
    for path, text in files:
        path.write_text(text)
    print("\n".join(str(p) for p, _ in files))
    return 0


def _draw_valid(rnd: random.Random, seed: int, i: int, out: Path) -> tuple[Path, str] | None:
    """Layout number ``i``, drawn until it loads; None (and a message) if it never does
    or its file exists already."""
    for _ in range(_DRAWS):
        name, text = layout(rnd, seed, i)
        try:
            load_scenario_text(text, name)
            break
        except ScenarioError:
            continue  # e.g. a polygon drawn concave (2 in 6000): draw it again
    else:  # a generator bug: say so, write nothing
        print(f"swarm layouts: no valid layout number {i} in {_DRAWS} draws; nothing "
              "written", file=sys.stderr)
        return None
    path = out / f"{name}.toml"
    if path.exists():
        print(f"swarm layouts: {path} exists; nothing written (choose another directory "
              "or seed)", file=sys.stderr)
        return None
    return path, text

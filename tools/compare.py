"""``swarm compare SCENARIO... --methods M,... [--seeds K]``: the methods side by side.

    swarm compare paper-caging-comparison --methods eoh2022,caging
    swarm compare paper-one-obstacle paper-no-obstacle --methods eoh2022,cyclic-shift,occlusion
    swarm compare paper-no-obstacle --methods eoh2022,occlusion --seeds 5 -o cmp.png

Every method runs on the same scenarios and seeds (``--seeds K``: seeds
0..K-1; without it, each file's own seed), inproc, no record, in a pool of
spawned worker processes. The table gives, per run: success, the transport
time (simulated s to eq. (2)), the path efficiency, robot-obstacle contacts,
and for caging the largest ring gap round any object (``world_server.cage``)
and when an object first left the robots' formation; then per scenario and
method the success count and the medians. The plot (``-o``, default
``runs/compare-<time>.png``) has a panel per measure, and the ring gap over
time of the caging runs.

*Path efficiency* of a successful run: for each object, the shortest path for
its disc from where it started to the goal (round the obstacles, the
leader's visibility planner with the object's radius as clearance), less the
goal radius, over the length of the path it travelled; the mean over the
objects. 1 is a straight push along the shortest way.

:func:`run_one` is one run's work, a plain function of a picklable task, so
that another engine can map it instead of the pool.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import multiprocessing
import os
import statistics
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

from robot_agent.interfaces import METHODS
from world_server.scenario import Scenario, ScenarioError


class Task(NamedTuple):
    """One run of a comparison."""

    scenario: str
    """A built-in name or a path."""
    method: str
    seed: int | None
    """None: the file's own seed."""
    overrides: dict[str, object]
    """Fixed ``--set`` overrides, applied to every run."""


def register(sub: Any) -> None:
    p = sub.add_parser("compare", help="run several methods on the same scenarios and seeds",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO",
                   help="built-in scenario names or paths")
    p.add_argument("--methods", default="eoh2022,caging,occlusion,cyclic-shift",
                   help=f"comma-separated methods (default all: {', '.join(METHODS)})")
    p.add_argument("--seeds", type=int, default=None, metavar="K",
                   help="run seeds 0..K-1 (default: each scenario's own seed)")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="a fixed override for every run, e.g. --set max_time=120")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes")
    p.add_argument("-o", "--output", metavar="PNG",
                   help="plot file (default runs/compare-<time>.png)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON, last line")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=cmd_compare)


def shortest_path(scenario: Scenario, start: tuple[float, float], radius: float) -> float:
    """Length of the shortest path for a disc of ``radius`` from ``start`` to
    within the goal radius, round the obstacles, m."""
    from robot_agent.controllers.planner import plan
    from world_server.agentconfig import static_map

    path = plan(static_map(scenario), start, radius, radius, radius, 0.0)
    length = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(path, path[1:],
                                                                      strict=False))
    return max(0.0, length - scenario.goal_radius)


def efficiency(scenario: Scenario, summary: dict[str, Any]) -> float | None:
    """Path efficiency of a successful run (see the module docstring); None otherwise."""
    if not summary["success"]:
        return None
    ratios = []
    for spec, obj in zip(scenario.objects, summary["object_measures"], strict=True):
        travelled = obj.get("path_length_m")
        if not travelled:
            return None
        ratios.append(shortest_path(scenario, (spec.x, spec.y), spec.radius) / travelled)
    return round(statistics.fmean(ratios), 3)


def run_one(task: Task) -> dict[str, Any]:
    """One run of a comparison in a worker: its row of the table. A run that
    cannot load or that raises is a row that says so, never a lost run."""
    from world_server.loop import run_inproc
    from world_server.scenario import load_scenario

    row: dict[str, Any] = {"scenario": task.scenario, "method": task.method, "seed": task.seed}
    ov = {**task.overrides, "method": task.method}
    if task.seed is not None:
        ov["seed"] = task.seed
    try:
        scenario = load_scenario(task.scenario, overrides=ov)
        s = run_inproc(scenario)
    except ScenarioError as exc:
        return {**row, "error": str(exc)}
    except Exception as exc:  # a crashed run is recorded as failed, not lost
        return {**row, "error": f"{type(exc).__name__}: {exc}"}
    gaps = s.get("ring_gap") or {}
    return {
        **row,
        "success": s["success"],
        "reason": s["reason"],
        "time_s": s["sim_time_s"] if s["success"] else None,
        "sim_time_s": s["sim_time_s"],
        "efficiency": efficiency(scenario, s),
        "contacts": s["robot_obstacle_contacts"],
        "distances": [o["distance_to_goal"] for o in s["objects"]],
        "escapes": {o["id"]: o["escape_time_s"] for o in s["object_measures"]
                    if o["escape_time_s"] is not None},
        "ring_gap_deg": max((g["max_deg"] for g in gaps.values()), default=None),
        "left_formation": {k: g["left_formation_s"] for k, g in gaps.items()
                           if g["left_formation_s"] is not None},
        "ring_gap_series": {k: g["series_deg"] for k, g in gaps.items()},
        "dt": scenario.dt,
    }


def tasks_from_args(args: argparse.Namespace) -> list[Task]:
    """The runs asked for; a bad method, scenario or override is refused here,
    before anything runs."""
    from swarm_tools.run import parse_overrides

    from world_server.scenario import load_scenario

    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    for m in methods:
        if m not in METHODS:
            raise ScenarioError("--methods", m, f"unknown method (allowed: {', '.join(METHODS)})")
    if not methods:
        raise ScenarioError("--methods", args.methods, "no method given")
    if args.seeds is not None and args.seeds < 1:
        raise ScenarioError("--seeds", str(args.seeds), "must be >= 1")
    fixed = parse_overrides(args.set)
    for name in args.scenarios:
        load_scenario(name, overrides=fixed or None)
    seeds: Sequence[int | None] = range(args.seeds) if args.seeds else [None]
    return [Task(name, m, seed, fixed) for name in args.scenarios for seed in seeds
            for m in methods]


def _fmt(x: float | None, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def print_table(rows: Sequence[dict[str, Any]]) -> None:
    print(f"{'scenario':<26} {'method':<13} {'seed':>4} {'ok':>3} {'time s':>7} "
          f"{'effic.':>6} {'contacts':>8} {'ring gap':>8}  outcome")
    for r in rows:
        seed = "-" if r["seed"] is None else str(r["seed"])
        if "error" in r:
            print(f"{r['scenario']:<26} {r['method']:<13} {seed:>4} {'-':>3} "
                  f"{'-':>7} {'-':>6} {'-':>8} {'-':>8}  error: {r['error']}")
            continue
        ok = "yes" if r["success"] else "no"
        gap = _fmt(r["ring_gap_deg"], ".0f") + ("°" if r["ring_gap_deg"] is not None else "")
        notes = [r["reason"]]
        notes += [f"{k} escaped at {t:.1f} s" for k, t in sorted(r["escapes"].items())]
        notes += [f"{k} left the formation at {t:.1f} s"
                  for k, t in sorted(r["left_formation"].items())]
        if not r["success"]:
            notes.append("to goal: " + ", ".join(_fmt(d, ".2f") for d in r["distances"]) + " m")
        print(f"{r['scenario']:<26} {r['method']:<13} {seed:>4} {ok:>3} "
              f"{_fmt(r['time_s'], '.1f'):>7} {_fmt(r['efficiency'], '.2f'):>6} "
              f"{r['contacts']:>8} {gap:>8}  {'; '.join(notes)}")


def aggregate(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per scenario and method: runs, successes, median time (successes),
    median efficiency, median contacts, largest ring gap."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["scenario"], r["method"]), []).append(r)
    out = []
    for (name, method), rs in groups.items():
        ran = [r for r in rs if "error" not in r]
        times = [r["time_s"] for r in ran if r["success"]]
        effs = [r["efficiency"] for r in ran if r["efficiency"] is not None]
        gaps = [r["ring_gap_deg"] for r in ran if r["ring_gap_deg"] is not None]
        out.append({
            "scenario": name, "method": method, "runs": len(rs), "errors": len(rs) - len(ran),
            "successes": sum(1 for r in ran if r["success"]),
            "median_time_s": statistics.median(times) if times else None,
            "median_efficiency": statistics.median(effs) if effs else None,
            "median_contacts": statistics.median([r["contacts"] for r in ran]) if ran else None,
            "ring_gap_deg": max(gaps) if gaps else None,
        })
    return out


def print_aggregate(groups: Sequence[dict[str, Any]]) -> None:
    print(f"\n{'scenario':<26} {'method':<13} {'success':>8} {'median s':>8} "
          f"{'effic.':>6} {'contacts':>8} {'ring gap':>8}")
    for g in groups:
        gap = "-" if g["ring_gap_deg"] is None else f"{g['ring_gap_deg']:.0f}°"
        print(f"{g['scenario']:<26} {g['method']:<13} {g['successes']:>3}/{g['runs']:<4} "
              f"{_fmt(g['median_time_s'], '.1f'):>8} {_fmt(g['median_efficiency'], '.2f'):>6} "
              f"{_fmt(g['median_contacts'], 'g'):>8} {gap:>8}")


def plot(rows: Sequence[dict[str, Any]], groups: Sequence[dict[str, Any]], png: Path) -> None:
    """A panel per measure (success rate, median time, efficiency, contacts)
    by scenario and method, and the caging runs' ring gap over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(g["scenario"] for g in groups))
    methods = list(dict.fromkeys(g["method"] for g in groups))
    cell = {(g["scenario"], g["method"]): g for g in groups}
    caging = [r for r in rows if r.get("ring_gap_series")]
    fig, axes = plt.subplots(1, 5 if caging else 4, figsize=(22 if caging else 18, 4.5))
    measures = [("success rate", lambda g: g["successes"] / g["runs"]),
                ("median time to goal, s", lambda g: g["median_time_s"]),
                ("median path efficiency", lambda g: g["median_efficiency"]),
                ("median robot-obstacle contacts", lambda g: g["median_contacts"])]
    width = 0.8 / max(1, len(methods))
    for ax, (title, value) in zip(axes, measures, strict=False):
        for k, m in enumerate(methods):
            xs, ys = [], []
            for i, n in enumerate(names):
                g = cell.get((n, m))
                v = None if g is None else value(g)
                xs.append(i + (k - (len(methods) - 1) / 2) * width)
                ys.append(0.0 if v is None else v)
            ax.bar(xs, ys, width, label=m)
        ax.set_xticks(range(len(names)), names, rotation=20, ha="right", fontsize=8)
        ax.set_title(title, fontsize=10)
    axes[0].legend(fontsize=8)
    if caging:
        ax = axes[-1]
        for r in caging:
            for oid, series in r["ring_gap_series"].items():
                seed = "" if r["seed"] is None else f" seed {r['seed']}"
                ax.plot(range(len(series)), series, label=f"{r['scenario']}{seed} {oid}")
        ax.axhline(180.0, color="k", lw=0.8, ls="--")
        ax.set_title("caging: largest ring gap (180°: outside the formation)", fontsize=10)
        ax.set_xlabel("t, s")
        ax.set_ylabel("deg")
        ax.legend(fontsize=6, loc="lower right")
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)


def cmd_compare(args: argparse.Namespace) -> int:
    try:
        tasks = tasks_from_args(args)
    except ScenarioError as exc:
        print(f"swarm compare: {exc}", file=sys.stderr)
        return 2
    from swarm_tools.progress import CountProgress

    ctx = multiprocessing.get_context("spawn")  # a worker inherits nothing of this process
    rows = []
    with (ctx.Pool(max(1, min(args.jobs, len(tasks)))) as pool,
          CountProgress(len(tasks), "compare: runs", quiet=args.quiet) as progress):
        for row in pool.imap(run_one, tasks, chunksize=1):
            rows.append(row)
            progress.advance()
    print_table(rows)
    groups = aggregate(rows)
    print_aggregate(groups)
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    png = Path(args.output) if args.output else Path("runs") / f"compare-{stamp}.png"
    try:
        plot(rows, groups, png)
        print(f"plot: {png}")
    except Exception as exc:  # a picture must never cost the user the table
        print(f"swarm compare: could not draw {png}: {exc}", file=sys.stderr)
    if args.json:
        print(json.dumps({"rows": rows, "groups": groups}))
    return 0

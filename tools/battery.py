"""``swarm battery FILE...``: many scenario files, inproc, on all cores, one table.

    swarm layouts held-out --seed 4242 --count 80 --mirror
    swarm battery held-out/*.toml --json > held-out.json

Each file runs once, inproc, with no record. The table gives per file the
outcome, the transport time, escapes, robot-obstacle contacts and the worst
controller step in CPU time (which the machine's other load leaves alone);
the totals give the success rate (success with no escape and no contact),
the worst step over the battery, and, for files
written with ``swarm layouts --mirror``, how many layout/mirror pairs differ in
outcome. A file that does not load is a row of its own, not a crash.
Exit status 0 when every file ran, 2 when none could be loaded.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser("battery", help="run many scenario files and tabulate the outcomes",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("files", nargs="+", help="scenario files (or built-in names)")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="an override applied to every run")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes")
    p.add_argument("--json", action="store_true", help="print the rows as JSON, last line")
    p.add_argument("--rows", metavar="FILE",
                   help="append each run's row to FILE (JSON lines) as it ends: an "
                        "interrupted battery keeps what it ran")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=cmd_battery)


def run_one(job: tuple[str, dict[str, object]]) -> dict[str, Any]:
    """One file in a worker: load, run inproc, keep the outcome and the step timing."""
    from world_server.loop import run_inproc
    from world_server.scenario import ScenarioError, load_scenario

    name, overrides = job
    row: dict[str, Any] = {"file": name, "name": Path(name).stem}
    try:
        scenario = load_scenario(name, overrides=overrides)
    except (ScenarioError, OSError) as exc:
        return {**row, "invalid": str(exc)}
    s = run_inproc(scenario)
    return {
        **row,
        "success": s["success"],
        "clean": bool(s["success"] and not s["escaped"] and s["robot_obstacle_contacts"] == 0),
        "reason": s["reason"],
        "time_s": s["sim_time_s"],
        "escaped": s["escaped"],
        "contacts": s["robot_obstacle_contacts"],
        "distances": [o["distance_to_goal"] for o in s["objects"]],
        "worst_step_ms": s.get("worst_step_ms", {}),
        "worst_step_cpu_ms": s.get("worst_step_cpu_ms", {}),
        "wall_s": s["wall_time_s"],
    }


def mirror_pairs(rows: list[dict[str, Any]]) -> list[tuple[str, bool, bool]]:
    """(name, clean, mirror clean) for every NAME with a NAME-mirror beside it."""
    by_name = {r["name"]: r for r in rows if "invalid" not in r}
    return [(name, bool(r["clean"]), bool(by_name[name + "-mirror"]["clean"]))
            for name, r in sorted(by_name.items()) if name + "-mirror" in by_name]


def _worst(rows: list[dict[str, Any]], key: str) -> tuple[float, str]:
    best = (0.0, "-")
    for r in rows:
        for role, ms in (r.get(key) or {}).items():
            if ms is not None and ms > best[0]:
                best = (float(ms), f"{role} in {r['name']}")
    return best


def print_table(rows: list[dict[str, Any]]) -> None:
    width = max(12, *(len(r["name"]) for r in rows))
    print(f"{'scenario':<{width}}  {'ok':>3}  {'time s':>8}  {'esc':>3}  {'cont':>4}  "
          f"{'cpu ms':>7}  outcome")
    for r in rows:
        if "invalid" in r:
            print(f"{r['name']:<{width}}  {'-':>3}  {'-':>8}  {'-':>3}  {'-':>4}  {'-':>7}  "
                  f"invalid: {r['invalid']}")
            continue
        ok = "yes" if r["clean"] else "no"
        t = f"{r['time_s']:.1f}" if r["success"] else "-"
        steps = [v for v in (r["worst_step_cpu_ms"] or {}).values() if v is not None]
        step = f"{max(steps):.2f}" if steps else "-"
        dist = ", ".join(f"{d:.2f}" for d in r["distances"])
        print(f"{r['name']:<{width}}  {ok:>3}  {t:>8}  {str(r['escaped'])[0]:>3}  "
              f"{r['contacts']:>4}  {step:>7}  {r['reason']} (to goal: {dist} m)")


def print_totals(rows: list[dict[str, Any]]) -> None:
    ran = [r for r in rows if "invalid" not in r]
    clean = [r for r in ran if r["clean"]]
    print(f"\nclean successes: {len(clean)} of {len(ran)}"
          + (f" ({100.0 * len(clean) / len(ran):.1f} %)" if ran else ""))
    failed = [r["name"] for r in ran if not r["clean"]]
    if failed:
        print("not clean: " + ", ".join(failed))
    pairs = mirror_pairs(rows)
    if pairs:
        differ = [name for name, a, b in pairs if a != b]
        print(f"mirror pairs differing in outcome: {len(differ)} of {len(pairs)}"
              + (": " + ", ".join(differ) if differ else ""))
    ms, where = _worst(ran, "worst_step_cpu_ms")
    wall, wall_where = _worst(ran, "worst_step_ms")
    print(f"worst controller step: {ms:.2f} ms of CPU ({where}); "
          f"{wall:.2f} ms of wall time ({wall_where})")


def cmd_battery(args: argparse.Namespace) -> int:
    from swarm_tools.progress import CountProgress
    from swarm_tools.run import parse_overrides

    from world_server.scenario import ScenarioError

    try:
        fixed = parse_overrides(args.set)
    except ScenarioError as exc:
        print(f"swarm battery: {exc}", file=sys.stderr)
        return 2
    jobs = [(f, fixed) for f in args.files]
    ctx = multiprocessing.get_context("spawn")  # a worker must not inherit this process
    rows: list[dict[str, Any]] = []
    try:
        sink = open(args.rows, "a", encoding="utf-8") if args.rows else None  # noqa: SIM115
    except OSError as exc:
        print(f"swarm battery: --rows {args.rows}: {exc.strerror}", file=sys.stderr)
        return 2
    try:
        with (ctx.Pool(max(1, min(args.jobs, len(jobs)))) as pool,
              CountProgress(len(jobs), "battery: runs", quiet=args.quiet) as progress):
            for row in pool.imap_unordered(run_one, jobs, chunksize=1):
                rows.append(row)
                if sink is not None:
                    sink.write(json.dumps(row) + "\n")
                    sink.flush()
                progress.advance()
    finally:
        if sink is not None:
            sink.close()
    order = {f: i for i, f in enumerate(args.files)}
    rows.sort(key=lambda r: order[r["file"]])
    if all("invalid" in r for r in rows):
        for r in rows:
            print(f"swarm battery: {r['invalid']}", file=sys.stderr)
        return 2
    print_table(rows)
    print_totals(rows)
    if args.json:
        print(json.dumps(rows))
    return 0

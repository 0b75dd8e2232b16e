"""``swarm sweep SCENARIO FIELD VALUES...``: one parameter over a range, inproc, on all cores.

    swarm sweep paper-one-obstacle formation.guiders 6 8 10 12 14
    swarm sweep paper-one-obstacle seed --range 0 10
    swarm sweep paper-one-obstacle 'obstacles[0].box.center' '[2.95, 0.475]' '[3.5, 0.475]'

Each value (a TOML value: a number, a list, a quoted string) replaces the
field before validation; a value that makes the scenario invalid is a row of
its own, not a crash. Runs go to a pool of spawned worker processes (one per
core by default), each in inproc mode with no record, and the table lists
success, transport time (simulated seconds to eq. (2)), escapes and
robot-obstacle contacts per value.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import tomllib
from typing import Any

from world_server.scenario import ScenarioError


def register(sub: Any) -> None:
    p = sub.add_parser("sweep", help="run a scenario over a range of one parameter",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", help="a built-in scenario name or a path")
    p.add_argument("field", help="dotted field, e.g. formation.guiders, seed, "
                                 "obstacles[0].box.center")
    p.add_argument("values", nargs="*", help="values to try (TOML syntax)")
    p.add_argument("--range", nargs="+", type=float, metavar="N",
                   help="START STOP [STEP]: values START, START+STEP, ... below STOP")
    p.add_argument("--seeds", type=int, default=1, metavar="K",
                   help="run each value with seeds 0..K-1 (default 1: the scenario's seed)")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="a fixed override applied to every run")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes")
    p.add_argument("--json", action="store_true", help="print the rows as JSON, last line")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=cmd_sweep)


def parse_value(raw: str) -> object:
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw


def values_from_args(args: argparse.Namespace) -> list[object]:
    values = [parse_value(v) for v in args.values]
    if args.range:
        if len(args.range) not in (2, 3):
            raise ScenarioError("--range", args.field, "expected START STOP [STEP]")
        start, stop = args.range[0], args.range[1]
        step = args.range[2] if len(args.range) == 3 else 1.0
        if step <= 0 or stop <= start:
            raise ScenarioError("--range", args.field, "needs START < STOP and STEP > 0")
        x = start
        while x < stop - 1e-9:
            values.append(int(x) if float(x).is_integer() else round(x, 9))
            x += step
    if not values:
        raise ScenarioError("swarm sweep", args.field, "no values given (VALUES or --range)")
    return values


def run_one(job: tuple[str, dict[str, object]]) -> dict[str, Any]:
    """One sweep point in a worker: load with overrides, run inproc, keep the outcome."""
    from world_server.loop import run_inproc
    from world_server.scenario import load_scenario

    name, overrides = job
    try:
        scenario = load_scenario(name, overrides=overrides)
    except ScenarioError as exc:
        return {"overrides": overrides, "invalid": str(exc)}
    s = run_inproc(scenario)
    return {
        "overrides": overrides,
        "success": s["success"],
        "reason": s["reason"],
        "time_s": s["sim_time_s"],
        "escaped": s["escaped"],
        "contacts": s["robot_obstacle_contacts"],
        "distances": [o["distance_to_goal"] for o in s["objects"]],
        "wall_s": s["wall_time_s"],
    }


def cmd_sweep(args: argparse.Namespace) -> int:
    from swarm_tools.run import parse_overrides

    try:
        fixed = parse_overrides(args.set)
        values = values_from_args(args)
        if args.field == "seed" and args.seeds > 1:
            raise ScenarioError("--seeds", "seed", "the swept field is the seed already; "
                                "give the seeds as VALUES or --range")
    except ScenarioError as exc:
        print(f"swarm sweep: {exc}", file=sys.stderr)
        return 2
    jobs = []
    for v in values:
        for seed in range(args.seeds) if args.seeds > 1 else [None]:
            ov = {**fixed, args.field: v}
            if seed is not None:
                ov["seed"] = seed
            jobs.append((args.scenario, ov))
    # Spawned, not forked: a worker must not inherit this process's state.
    ctx = multiprocessing.get_context("spawn")
    from swarm_tools.progress import CountProgress

    rows = []
    with (ctx.Pool(max(1, min(args.jobs, len(jobs)))) as pool,
          CountProgress(len(jobs), f"sweep {args.field}: runs", quiet=args.quiet) as progress):
        for row in pool.imap(run_one, jobs, chunksize=1):
            rows.append(row)
            progress.advance()
    invalid_all = all("invalid" in r for r in rows)
    if invalid_all:
        print(f"swarm sweep: {rows[0]['invalid']}", file=sys.stderr)
        return 2
    # the seed column, unless the seed is the swept field itself
    seed_col = args.field != "seed"
    head = f"{'seed':>4}  " if seed_col else ""
    print(f"{args.field:>24}  {head}{'ok':>3}  {'time s':>8}  {'escaped':>7}  "
          f"{'contacts':>8}  outcome")
    for r in rows:
        ov = r["overrides"]
        v = json.dumps(ov[args.field])
        seed_txt = f"{str(ov.get('seed', '-')):>4}  " if seed_col else ""
        if "invalid" in r:
            print(f"{v:>24}  {seed_txt}{'-':>3}  {'-':>8}  {'-':>7}  {'-':>8}  "
                  f"invalid: {r['invalid'].split(': ', 2)[-1]}")
            continue
        ok = "yes" if r["success"] else "no"
        t = f"{r['time_s']:.1f}" if r["success"] else "-"
        dist = ", ".join(f"{d:.2f}" for d in r["distances"])
        print(f"{v:>24}  {seed_txt}{ok:>3}  {t:>8}  {str(r['escaped']):>7}  "
              f"{r['contacts']:>8}  {r['reason']} (to goal: {dist} m)")
    good = [r for r in rows if r.get("success") and not r.get("escaped")]
    if good and args.field == "formation.guiders":
        fewest = min(r["overrides"][args.field] for r in good)
        print(f"fewest guiders that succeed without an escape: {fewest}")
    if args.json:
        print(json.dumps(rows))
    return 0

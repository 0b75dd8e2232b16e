"""``swarm sweep SCENARIO FIELD VALUES...``: one parameter over a range, inproc, on all cores.

    swarm sweep paper-one-obstacle formation.guiders 6 8 10 12 14
    swarm sweep paper-one-obstacle seed --range 0 10
    swarm sweep paper-one-obstacle 'obstacles[0].box.center' '[2.95, 0.475]' '[3.5, 0.475]'

Each value (a TOML value: a number, a list, a quoted string) replaces the
field before validation; a value that makes the scenario invalid is a row of
its own, not a crash, and so is a run that fails (raises, or loses its
worker). Runs go to the Dask engine (``swarm_tools.engine``: a local cluster
of worker processes, one per core by default, or ``--scheduler``'s), each in
inproc mode with no record, and the table lists
success, transport time (simulated seconds to eq. (2)), escapes and
robot-obstacle contacts per value.
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from typing import Any

from swarm_tools.engine import add_engine_arguments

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
    add_engine_arguments(p)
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


def sweep_row(row: dict[str, Any]) -> dict[str, Any]:
    """An engine row as the sweep's: the outcome, ``invalid`` or ``failed`` with the reason."""
    ov = {**row["spec"]["overrides"]}
    if row["status"] == "invalid":
        return {"overrides": ov, "invalid": row["reason"]}
    if row["status"] != "ran":
        return {"overrides": ov, "failed": row["reason"]}
    s = row["summary"]
    return {
        "overrides": ov,
        "success": s["success"],
        "reason": s["reason"],
        "time_s": s["sim_time_s"],
        "escaped": s["escaped"],
        "contacts": s["robot_obstacle_contacts"],
        "distances": [o["distance_to_goal"] for o in s["objects"]],
        "wall_s": s["wall_time_s"],
    }


def cmd_sweep(args: argparse.Namespace) -> int:
    from swarm_tools.engine import Engine, EngineError, RunSpec, plan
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
    specs = []
    for v in values:
        for seed in range(args.seeds) if args.seeds > 1 else [None]:
            ov = {**fixed, args.field: v}
            if seed is not None:
                ov["seed"] = seed
            specs.append(RunSpec(args.scenario, ov))
    try:
        with Engine(args.scheduler, args.jobs, quiet=args.quiet) as engine:
            rows = [sweep_row(r) for r in engine.run(plan(specs), what=f"sweep {args.field}: runs")]
    except EngineError as exc:
        print(f"swarm sweep: {exc}", file=sys.stderr)
        return 2
    invalid_all = all("invalid" in r for r in rows)
    if invalid_all:
        print(f"swarm sweep: {rows[0]['invalid']}", file=sys.stderr)
        return 2
    print_sweep(rows, args.field)
    if args.json:
        print(json.dumps(rows))
    return 0


def print_sweep(rows: list[dict[str, Any]], field: str) -> None:
    """The sweep's table, a row per run, and for a guider count the fewest that succeed."""
    # the seed column, unless the seed is the swept field itself
    seed_col = field != "seed"
    head = f"{'seed':>4}  " if seed_col else ""
    print(f"{field:>24}  {head}{'ok':>3}  {'time s':>8}  {'escaped':>7}  "
          f"{'contacts':>8}  outcome")
    for r in rows:
        ov = r["overrides"]
        v = json.dumps(ov[field])
        seed_txt = f"{str(ov.get('seed', '-')):>4}  " if seed_col else ""
        if "invalid" in r:
            print(f"{v:>24}  {seed_txt}{'-':>3}  {'-':>8}  {'-':>7}  {'-':>8}  "
                  f"invalid: {r['invalid'].split(': ', 2)[-1]}")
            continue
        if "failed" in r:
            print(f"{v:>24}  {seed_txt}{'-':>3}  {'-':>8}  {'-':>7}  {'-':>8}  "
                  f"failed: {r['failed']}")
            continue
        ok = "yes" if r["success"] else "no"
        t = f"{r['time_s']:.1f}" if r["success"] else "-"
        dist = ", ".join(f"{d:.2f}" for d in r["distances"])
        print(f"{v:>24}  {seed_txt}{ok:>3}  {t:>8}  {str(r['escaped']):>7}  "
              f"{r['contacts']:>8}  {r['reason']} (to goal: {dist} m)")
    good = [r for r in rows if r.get("success") and not r.get("escaped")]
    if good and field == "formation.guiders":
        fewest = min(r["overrides"][field] for r in good)
        print(f"fewest guiders that succeed without an escape: {fewest}")

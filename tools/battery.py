"""``swarm battery FILE...``: many scenario files, inproc, on all cores, one table.

    swarm layouts held-out --seed 4242 --count 80 --mirror
    swarm battery held-out/*.toml --json > held-out.json

Each file runs once, inproc, with no record. The table gives per file the
outcome, the transport time, escapes, robot-obstacle contacts and the worst
controller step in CPU time (which the machine's other load leaves alone);
the totals give the success rate (success with no escape and no contact),
the worst step over the battery, and, for files
written with ``swarm layouts --mirror``, how many layout/mirror pairs differ in
outcome. A file that does not load is a row of its own, not a crash, and
so is a run that fails (raises, or loses its worker). Runs go to the Dask
engine (``swarm_tools.engine``: local worker processes, or ``--scheduler``'s).
Exit status 0 when every file that loads ran, 1 when a run failed, 2 when
none could be loaded.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from swarm_tools.engine import add_engine_arguments


def register(sub: Any) -> None:
    p = sub.add_parser("battery", help="run many scenario files and tabulate the outcomes",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("files", nargs="+", help="scenario files (or built-in names)")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="an override applied to every run")
    add_engine_arguments(p)
    p.add_argument("--json", action="store_true", help="print the rows as JSON, last line")
    p.add_argument("--rows", metavar="FILE",
                   help="append each run's row to FILE (JSON lines) as it ends: an "
                        "interrupted battery keeps what it ran; a file run again by "
                        "--recheck gets a second row, the merged one (the last row of a "
                        "name holds)")
    p.add_argument("--recheck", type=float, metavar="MS",
                   help="run again each file whose worst step took more than MS ms of CPU, "
                        "and keep each role's lower worst step of the two runs (the same "
                        "seed makes the same steps; the machine's noise differs)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=cmd_battery)


def battery_row(row: dict[str, Any]) -> dict[str, Any]:
    """An engine row as the battery's: the outcome and the step timing, or
    ``invalid`` (the file does not load) or ``failed`` (the run raised or lost
    its worker) with the reason."""
    name = row["spec"]["scenario"]
    out: dict[str, Any] = {"file": name, "name": Path(name).stem}
    if row["status"] == "invalid":
        return {**out, "invalid": row["reason"]}
    if row["status"] != "ran":
        return {**out, "failed": row["reason"]}
    s = row["summary"]
    return {
        **out,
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
        "trajectory_sha256": s.get("trajectory_sha256"),
    }


def worst_cpu(row: dict[str, Any]) -> float:
    """The row's worst controller step over its roles, ms of CPU (0 if none)."""
    return max((v for v in (row.get("worst_step_cpu_ms") or {}).values() if v is not None),
               default=0.0)


def merge_recheck(row: dict[str, Any], again: dict[str, Any]) -> dict[str, Any]:
    """``row`` with its run's second go ``again``: each role's lower worst
    step, both kept (``worst_step_cpu_ms_runs``). A second go whose trajectory
    differs (or that did not run) is not merged: ``recheck`` says why."""
    if not _ran(again):
        return {**row, "recheck": "did not run: " + again.get("failed", again.get("invalid", ""))}
    if again["trajectory_sha256"] != row["trajectory_sha256"]:
        return {**row, "recheck": "the second run's trajectory differs (not deterministic)"}
    first, second = row["worst_step_cpu_ms"], again["worst_step_cpu_ms"]
    low = {role: min(v for v in (first.get(role), second.get(role)) if v is not None)
           for role in first if first.get(role) is not None or second.get(role) is not None}
    return {**row, "worst_step_cpu_ms": low, "worst_step_cpu_ms_runs": [first, second],
            "recheck": "same trajectory"}


def _ran(row: dict[str, Any]) -> bool:
    return "invalid" not in row and "failed" not in row


def mirror_pairs(rows: list[dict[str, Any]]) -> list[tuple[str, bool, bool]]:
    """(name, clean, mirror clean) for every NAME with a NAME-mirror beside it."""
    by_name = {r["name"]: r for r in rows if _ran(r)}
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
        if not _ran(r):
            what = f"invalid: {r['invalid']}" if "invalid" in r else f"failed: {r['failed']}"
            print(f"{r['name']:<{width}}  {'-':>3}  {'-':>8}  {'-':>3}  {'-':>4}  {'-':>7}  "
                  + what)
            continue
        ok = "yes" if r["clean"] else "no"
        t = f"{r['time_s']:.1f}" if r["success"] else "-"
        steps = [v for v in (r["worst_step_cpu_ms"] or {}).values() if v is not None]
        step = f"{max(steps):.2f}" if steps else "-"
        dist = ", ".join(f"{d:.2f}" for d in r["distances"])
        print(f"{r['name']:<{width}}  {ok:>3}  {t:>8}  {str(r['escaped'])[0]:>3}  "
              f"{r['contacts']:>4}  {step:>7}  {r['reason']} (to goal: {dist} m)")


def print_totals(rows: list[dict[str, Any]]) -> None:
    ran = [r for r in rows if _ran(r)]
    clean = [r for r in ran if r["clean"]]
    print(f"\nclean successes: {len(clean)} of {len(ran)}"
          + (f" ({100.0 * len(clean) / len(ran):.1f} %)" if ran else ""))
    failed = [r["name"] for r in ran if not r["clean"]]
    lost = [r["name"] for r in rows if "failed" in r]
    if lost:
        print("could not run (see the table): " + ", ".join(lost))
    if failed:
        print("not clean: " + ", ".join(failed))
    pairs = mirror_pairs(rows)
    if pairs:
        differ = [name for name, a, b in pairs if a != b]
        print(f"mirror pairs differing in outcome: {len(differ)} of {len(pairs)}"
              + (": " + ", ".join(differ) if differ else ""))
    checked = [r for r in ran if "recheck" in r]
    if checked:
        odd = [r["name"] for r in checked if r["recheck"] != "same trajectory"]
        print(f"run again (worst step over the --recheck limit): {len(checked)}"
              + (f"; not merged: {', '.join(odd)}" if odd else ", each the same trajectory"))
    ms, where = _worst(ran, "worst_step_cpu_ms")
    wall, wall_where = _worst(ran, "worst_step_ms")
    print(f"worst controller step: {ms:.2f} ms of CPU ({where}); "
          f"{wall:.2f} ms of wall time ({wall_where})")


def cmd_battery(args: argparse.Namespace) -> int:
    from swarm_tools.engine import Engine, EngineError, RunSpec, plan
    from swarm_tools.run import parse_overrides

    from world_server.scenario import ScenarioError

    try:
        fixed = parse_overrides(args.set)
    except ScenarioError as exc:
        print(f"swarm battery: {exc}", file=sys.stderr)
        return 2
    try:
        sink = open(args.rows, "a", encoding="utf-8") if args.rows else None  # noqa: SIM115
    except OSError as exc:
        print(f"swarm battery: --rows {args.rows}: {exc.strerror}", file=sys.stderr)
        return 2

    def keep(row: dict[str, Any]) -> None:
        if sink is not None:
            sink.write(json.dumps(row) + "\n")
            sink.flush()

    specs = [RunSpec(f, fixed) for f in args.files]
    try:
        with Engine(args.scheduler, args.jobs, quiet=args.quiet) as engine:
            rows = [battery_row(r) for r in engine.run(plan(specs),
                                                        on_row=lambda r: keep(battery_row(r)),
                                                        what="battery: runs")]
            if args.recheck is not None:
                slow = [i for i, r in enumerate(rows) if _ran(r) and worst_cpu(r) > args.recheck]
                again = engine.run(plan([specs[i] for i in slow]), what="battery: again")
                for i, r in zip(slow, again, strict=True):
                    rows[i] = merge_recheck(rows[i], battery_row(r))
                    keep(rows[i])
    except EngineError as exc:
        print(f"swarm battery: {exc}", file=sys.stderr)
        return 2
    finally:
        if sink is not None:
            sink.close()
    if all("invalid" in r for r in rows):
        for r in rows:
            print(f"swarm battery: {r['invalid']}", file=sys.stderr)
        return 2
    print_table(rows)
    print_totals(rows)
    if args.json:
        print(json.dumps(rows))
    return 1 if any("failed" in r for r in rows) else 0

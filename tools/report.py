"""``swarm report BATTERY.toml``: a declared battery of runs, to a results page and plots.

    swarm report docs/battery.toml                 # writes docs/results.md, docs/results/
    swarm report my.toml --out /tmp/mine --scheduler tcp://HOST:8786

The battery (``docs/report.md`` gives its format) declares blocks of runs:
scenarios (or random layouts) x swept fields x methods x seeds, and single
guider kills. Every run goes to the Dask engine (an embedded local cluster,
one worker process per core, or ``--scheduler``'s) and its row to a cache
keyed by the content of its inputs and the code: after Ctrl-C, or when the
inputs of a run have not changed, a rerun runs only what is missing. The
page, ``OUT/results.md``, gives success rates with Wilson 95 % intervals,
median and worst transport times, escapes, contacts and the worst controller
step per group; ``OUT/results/`` holds the plots and every run's row
(``rows.json``). Exit status: 0 every run ran, 1 a run failed (its row says
why; a rerun tries it again), 2 usage or battery error.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from swarm_tools.engine import add_engine_arguments


def register(sub: Any) -> None:
    p = sub.add_parser("report", help="run a declared battery to a results table and plots",
                       description=__doc__.split("\n\n")[0] if __doc__ else None)
    p.add_argument("battery", help="the battery file (TOML; docs/report.md)")
    p.add_argument("--out", metavar="DIR",
                   help="where results.md and results/ go (default: the battery's directory)")
    add_engine_arguments(p)
    p.add_argument("--cache", metavar="DIR",
                   help="the run cache (default $SWARM_CACHE or ~/.cache/swarm-transport/runs)")
    p.add_argument("--no-cache", action="store_true",
                   help="run everything again and keep nothing")
    p.add_argument("--dry-run", action="store_true",
                   help="list the blocks and how many of their runs are cached; run nothing")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=cmd_report)


def _fail(text: str) -> int:
    print(f"swarm report: {text}", file=sys.stderr)
    return 2


def _usage_problem(battery: Any, planned: list[Any]) -> str | None:
    """A block none of whose runs loads is a mistake in the battery, not a result."""
    for block in battery.blocks:
        items = [p for run, p in zip(battery.runs, planned, strict=True) if run.block == block]
        if items and all(isinstance(p, dict) for p in items):
            return f"{battery.source}: block {block!r}: no run loads: {items[0]['reason']}"
    return None


def _dry_run(battery: Any, planned: list[Any], cache: Any) -> int:
    from swarm_tools.engine import Job

    print(f"{battery.name}: {len(battery.runs)} runs")
    for block in battery.blocks:
        mine = [p for run, p in zip(battery.runs, planned, strict=True) if run.block == block]
        jobs = [p for p in mine if isinstance(p, Job)]
        cached = sum(1 for j in jobs if cache is not None and cache.get(j.key) is not None)
        print(f"  {block}: {len(mine)} runs, {len(mine) - len(jobs)} invalid, {cached} cached")
    return 0


def write_outputs(battery: Any, rows: list[dict[str, Any]], out: Path, command: str,
                  code: str) -> Path:
    """``out/results.md``, its plots and ``rows.json`` under ``out/results/``."""
    from swarm_tools.results import (
        block_params,
        plot_success,
        plot_times,
        results_markdown,
        slug,
    )

    pictures = out / "results"
    pictures.mkdir(parents=True, exist_ok=True)
    figures: dict[str, str] = {}
    for name in block_params(rows):
        path = plot_success(rows, name, pictures / f"success-{slug(name)}.png")
        if path is not None:
            figures[name] = f"results/{path.name}"
    path = plot_times(rows, battery.blocks, pictures / "times.png")
    if path is not None:
        figures["times"] = f"results/{path.name}"
    (pictures / "rows.json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    page = out / "results.md"
    page.write_text(results_markdown(battery, rows, command, code, figures) + "\n",
                    encoding="utf-8")
    return page


def cmd_report(args: argparse.Namespace) -> int:
    from swarm_tools.batteryfile import BatteryError, load_battery
    from swarm_tools.engine import (
        Engine,
        EngineError,
        RunCache,
        code_version,
        default_cache_dir,
        plan,
    )
    from swarm_tools.results import report_row

    try:
        battery = load_battery(args.battery)
    except BatteryError as exc:
        return _fail(str(exc))
    out = Path(args.out) if args.out else Path(args.battery).parent
    if out.exists() and not out.is_dir():
        return _fail(f"--out {out}: exists and is not a directory")
    code = code_version()
    planned = plan([r.spec for r in battery.runs], code)
    problem = _usage_problem(battery, planned)
    if problem:
        return _fail(problem)
    cache: RunCache | None = None
    try:
        cache = None if args.no_cache else RunCache(args.cache or default_cache_dir())
        if args.dry_run:
            return _dry_run(battery, planned, cache)
        try:
            (out / "results").mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            return _fail(f"--out {out}: {exc.strerror or exc}")
        with Engine(args.scheduler, args.jobs, quiet=args.quiet) as engine:
            rows = engine.run(planned, cache=cache, what=f"report {battery.name}: runs")
    except EngineError as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        if cache is not None:
            print(f"swarm report: interrupted; the runs that ended are in {cache.root}: the "
                  "same command goes on from there", file=sys.stderr)
        return 130
    table = [report_row(run, row) for run, row in zip(battery.runs, rows, strict=True)]
    try:
        page = write_outputs(battery, table, out, f"swarm report {args.battery}", code)
    except OSError as exc:
        return _fail(f"--out {out}: cannot write the results ({exc}); the runs are cached")
    cached = sum(1 for r in rows if r.get("cached"))
    invalid = sum(1 for r in rows if r["status"] == "invalid")
    failed = [r for r in table if r["status"] in ("error", "lost")]
    print(f"{len(table)} runs: {len(table) - cached - invalid} run now, {cached} from the "
          f"cache, {invalid} invalid; {len(failed)} failed")
    print(f"wrote {page} and {out / 'results'}/")
    return 1 if failed else 0

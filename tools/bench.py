"""``swarm bench SCENARIO``: real-time factors, inproc and processes, one after the other.

    swarm bench paper-one-obstacle --sim-time 30

Runs the scenario (cut to ``--sim-time`` simulated seconds, with no record)
inproc, then as one OS process per robot in lockstep, and prints each
real-time factor (simulated seconds per wall second) and their ratio.
Targets for the paper's 16 robots at dt = 0.05 s: inproc >= 500x, processes
>= 20x. A benchmark, not a test: numbers depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from swarm_tools.run import add_run_arguments, load_for_cli, run_inproc_cli, run_processes

from world_server.loop import LoopOptions
from world_server.scenario import ScenarioError


def register(sub: Any) -> None:
    p = sub.add_parser(
        "bench",
        help="measure real-time factors inproc and as processes",
        description=__doc__.split("\n\n")[0],
    )
    add_run_arguments(p, bench=True)
    p.add_argument(
        "--sim-time",
        type=float,
        default=30.0,
        metavar="S",
        help="simulated seconds per run (default 30; the run also ends at success)",
    )
    p.set_defaults(func=cmd_bench)


def rtf(summary: dict[str, Any]) -> float:
    wall = summary["wall_time_s"]
    return summary["sim_time_s"] / wall if wall > 0 else float("inf")


def describe(summary: dict[str, Any]) -> str:
    ticks, wall = summary["ticks"], summary["wall_time_s"]
    return (f"{rtf(summary):8.1f}x real time  ({ticks} ticks in {wall:.2f} s, "
            f"{1e3 * wall / max(ticks, 1):.3f} ms/tick")


def _options(scenario: Any, args: argparse.Namespace, label: str, spawn: int = 0
             ) -> LoopOptions:
    """Loop options with a progress display of their own (a spinner while ``spawn``
    processes start). The display costs the measured loop one callback per 0.5 s."""
    from swarm_tools.progress import RunProgress

    progress = RunProgress(scenario.max_time, [o.id for o in scenario.objects],
                           quiet=args.quiet, label=label)
    if spawn:
        progress.starting(f"{label}starting {spawn} robot processes")
    return LoopOptions(progress=progress, connected=progress.connected)


def cmd_bench(args: argparse.Namespace) -> int:
    try:
        scenario = load_for_cli(args.scenario, [*args.set, f"max_time={args.sim_time}"])
    except ScenarioError as exc:
        print(f"swarm bench: {exc}", file=sys.stderr)
        return 2
    args.clock = "lockstep"
    n = len(scenario.robots)
    print(
        f"{scenario.name}: {n} robots, dt = {scenario.dt} s, {args.sim_time:.0f} s simulated "
        f"per run",
        file=sys.stderr,
    )
    options = _options(scenario, args, "inproc: ")
    try:
        inproc = run_inproc_cli(scenario, args, options)
    finally:
        options.progress.done()  # type: ignore[union-attr]
    r_in = rtf(inproc)
    print(f"inproc:    {describe(inproc)})")
    options = _options(scenario, args, "processes: ", n)
    try:
        procs = run_processes(scenario, args, options, None)
    finally:
        options.progress.done()  # type: ignore[union-attr]
    r_pr = rtf(procs)
    print(f"processes: {describe(procs)}, {procs['processes']} robot processes)")
    ratio = r_in / r_pr if r_pr > 0 else float("inf")
    print(f"ratio inproc/processes: {ratio:.1f}")
    same = inproc["trajectory_sha256"] == procs["trajectory_sha256"]
    print(f"same trajectory_sha256: {same}")
    if args.json:
        print(
            json.dumps(
                {
                    "scenario": scenario.name,
                    "robots": n,
                    "sim_time_s": args.sim_time,
                    "inproc_rtf": r_in,
                    "processes_rtf": r_pr,
                    "ratio": ratio,
                    "same_trajectory": same,
                }
            )
        )
    return 0 if same else 1

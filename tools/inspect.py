"""``swarm inspect RECORD``: what a run record holds, and whether it is whole.

Prints the scenario, duration, ticks, outcome, each robot's share of time in
each FSM state, events and drop counts, and checks the recorded
``trajectory_sha256`` against the poses. Exit status: 0 a whole record, 1 a
damaged one (it says how much was readable), 2 not a record at all.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from collections.abc import Mapping
from typing import Any, TextIO

from swarm_tools.draw import states_in
from swarm_tools.record import Record, load, recompute_hash


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "inspect",
        help="summarize a run record and check it is whole",
        description="Print a run record's scenario, duration, outcome, state time shares and "
        "drops. Exit 0 if the record is whole, 1 if damaged or truncated, 2 if unreadable.",
    )
    p.add_argument("record", help="run record (.mcap)")
    p.set_defaults(func=run)


def state_shares(record: Record) -> dict[str, dict[str, float]]:
    """Per robot id, the fraction of readable ticks it spent in each state."""
    out: dict[str, dict[str, float]] = {}
    n = record.n_ticks
    for k, rid in enumerate(record.robot_ids):
        c = Counter(tick[k] for tick in record.states if k < len(tick))
        out[rid] = {s: c[s] / n for s in c} if n else {}
    return out


def drop_counts(record: Record) -> dict[str, int]:
    """Drops by kind: the summary's ``drops`` if it has them, else the ``drop`` events."""
    s = record.summary or {}
    drops = s.get("dropped_packets", s.get("drops"))
    if isinstance(drops, Mapping):
        flat: dict[str, int] = {}
        for k, v in drops.items():
            if isinstance(v, Mapping):  # per robot, then per kind
                for kk, vv in v.items():
                    if isinstance(vv, (int, float)):
                        flat[kk] = flat.get(kk, 0) + int(vv)
            elif isinstance(v, (int, float)):
                flat[str(k)] = flat.get(str(k), 0) + int(v)
        return flat
    c: Counter[str] = Counter()
    for e in record.events:
        if e.kind == "drop":
            c[str(e.fields.get("reason", e.fields.get("drop", e.fields.get("what", "drop"))))] += (
                int(e.fields.get("count", 1)) if isinstance(e.fields.get("count", 1), int) else 1
            )
    return dict(c)


def _outcome(summary: Mapping[str, Any] | None) -> str:
    if summary is None:
        return "unknown: the run's end is not in the file"
    ok = summary.get("success")
    reason = summary.get("reason")
    word = (
        {True: "success", False: "failure"}.get(ok, "finished")
        if isinstance(ok, bool)
        else "finished"
    )
    return f"{word} ({reason})" if reason and reason != word else word


def report(record: Record, out: TextIO) -> int:
    w = out.write
    dt = (record.times[1] - record.times[0]) if record.n_ticks > 1 else 0.0
    w(f"record      {record.path} ({record.file_size} bytes, {record.chunks_read} chunks)\n")
    w(f"scenario    {record.scenario_name}\n")
    t0 = float(record.times[0]) if record.n_ticks else 0.0
    w(
        f"duration    {record.duration:.2f} s simulated, {record.n_ticks} ticks"
        + (f" (dt {dt:g} s)" if dt else "")
        + "\n"
    )
    w(f"outcome     {_outcome(record.summary)}\n")
    roles = Counter(record.roles)
    w(
        f"team        {len(record.robot_ids)} robots ("
        + ", ".join(f"{n} {r}{'s' if n > 1 else ''}" for r, n in roles.items())
        + f"), {len(record.object_ids)} objects\n"
    )
    status = 0
    h = recompute_hash(record)
    what = "t = 0 poses and every tick" if record.hash_covers == "initial+ticks" else "every tick"
    world = (record.summary or {}).get("trajectory_sha256")
    if record.recorded_hash is not None and record.recorded_hash != h:
        w(f"hash        MISMATCH: the poses give {h}, the recorder wrote {record.recorded_hash}\n")
        status = 1
    elif isinstance(world, str) and world != h:
        w(
            f"hash        MISMATCH: the poses give {h}, the world's summary says {world} "
            "(the world hashed poses it did not show the recorder)\n"
        )
        status = 1
    elif isinstance(world, str):
        w(f"hash        {h} (over {what}; matches the world's trajectory_sha256)\n")
    elif record.recorded_hash is not None:
        w(f"hash        {h} (over {what}; matches the recorder's; the world gave none)\n")
    else:
        w(f"hash        {h} (over {what} readable; nothing recorded to check it against)\n")
    if record.n_ticks:
        states = states_in(record)
        shares = state_shares(record)
        width = max(6, *(len(s) for s in states))
        w("\nstate time shares (% of ticks)\n")
        w("  robot  role    " + " ".join(f"{s:>{width}}" for s in states) + "\n")
        for k, rid in enumerate(record.robot_ids):
            row = " ".join(f"{100 * shares[rid].get(s, 0.0):>{width}.1f}" for s in states)
            role = record.roles[k] if k < len(record.roles) else "?"
            w(f"  {rid:<6} {role:<7} {row}\n")
    kinds = Counter(e.kind for e in record.events)
    w("\nevents      " + (", ".join(f"{k} {n}" for k, n in sorted(kinds.items())) or "none") + "\n")
    kills = [e for e in record.events if e.kind == "kill"]
    for e in kills:
        w(f"  kill at {e.time:.2f} s: {e.fields.get('robot', '?')}\n")
    drops = drop_counts(record)
    w(
        "drops       "
        + (", ".join(f"{k} {n}" for k, n in sorted(drops.items())) or "none recorded")
        + "\n"
    )
    if record.damage:
        w(f"\nDAMAGED: {record.damage}.\n")
        w(
            f"readable    {record.n_ticks} ticks, {t0:.2f} to {record.duration:.2f} s simulated, "
            f"{record.bytes_read} of {record.file_size} bytes\n"
        )
        status = 1
    elif record.summary is None:
        w("\nINCOMPLETE: the file is whole but holds no run summary.\n")
        status = 1
    return status


def run(args: argparse.Namespace) -> int:
    record, err = load(args.record)
    if record is None:
        print(f"swarm inspect: {err}", file=sys.stderr)
        return 2
    return report(record, sys.stdout)

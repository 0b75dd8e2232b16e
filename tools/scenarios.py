"""``swarm scenarios``: the built-in scenarios, with their descriptions."""

from __future__ import annotations

import argparse
from typing import Any

from world_server.scenario import ScenarioError, builtin_names, load_scenario


def register(sub: Any) -> None:
    p = sub.add_parser("scenarios", help="list the built-in scenarios",
                       description=__doc__.split("\n\n")[0] if __doc__ else None)
    p.set_defaults(func=cmd_scenarios)


def plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def cmd_scenarios(args: argparse.Namespace) -> int:
    for name in builtin_names():
        try:
            sc = load_scenario(name)
        except ScenarioError as exc:  # a broken built-in is a bug; say so, keep listing
            print(f"{name:28s} BROKEN: {exc}")
            continue
        print(f"{name:28s} {plural(len(sc.robots), 'robot')}, "
              f"{plural(len(sc.objects), 'object')}, "
              f"{plural(len(sc.obstacles), 'obstacle')}  {sc.description}")
    return 0

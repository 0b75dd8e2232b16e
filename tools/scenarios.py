"""``swarm scenarios``: the built-in scenarios, with their descriptions."""

from __future__ import annotations

import argparse
from typing import Any

from world_server.scenario import ScenarioError, builtin_names, load_scenario


def register(sub: Any) -> None:
    p = sub.add_parser("scenarios", help="list the built-in scenarios",
                       description=__doc__.split("\n\n")[0] if __doc__ else None)
    p.set_defaults(func=cmd_scenarios)


def cmd_scenarios(args: argparse.Namespace) -> int:
    for name in builtin_names():
        try:
            sc = load_scenario(name)
        except ScenarioError as exc:  # a broken built-in is a bug; say so, keep listing
            print(f"{name:28s} BROKEN: {exc}")
            continue
        print(f"{name:28s} {len(sc.robots):2d} robots, {len(sc.objects)} objects, "
              f"{len(sc.obstacles)} obstacles  {sc.description}")
    return 0

"""``swarm``: the user's entry point.

Each subcommand lives in its own module of ``swarm_tools`` and registers
itself through a ``register(subparsers)`` function that adds its parser and
sets ``func`` to a callable ``(args) -> int`` (the exit status).
Exit status: 0 success, 1 the run or check failed, 2 usage or scenario error.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: Modules of swarm_tools that provide a subcommand, in help order.
SUBCOMMAND_MODULES = (
    "run",
    "bench",
    "sweep",
    "plot",
    "frames",
    "animate",
    "inspect",
    "replay",
    "router",
    "compose",
    "secure",
    "scenarios",
    "layouts",
    "hardware",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="swarm",
        description="Decentralized multi-robot object transport (Eoh 2022) over Zenoh.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMAND_MODULES:
        try:
            mod = importlib.import_module(f"swarm_tools.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"swarm_tools.{name}":
                continue  # not built yet
            raise
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())

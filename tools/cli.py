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
    "compare",
    "battery",
    "report",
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


def plain(text: str | None) -> str | None:
    """Help text without reST markup: ````swarm layouts````: reads ``swarm layouts``."""
    return None if text is None else text.replace("``", "")


def _plain_help(parser: argparse.ArgumentParser) -> None:
    parser.description = plain(parser.description)
    for action in parser._actions:
        if isinstance(action.help, str):
            action.help = plain(action.help)
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                choice.help = plain(choice.help)
            for sub in action.choices.values():
                _plain_help(sub)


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
    _plain_help(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        code = int(args.func(args))
        sys.stdout.flush()  # a closed pipe must fail here, not in the interpreter's exit
        return code
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # `swarm inspect RECORD | head`: the reader left; so do we, quietly. Point
        # stdout at /dev/null so that the interpreter's final flush does not fail too.
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())

"""``robot-agent``: one robot's controller process.

    robot-agent --run paper-one-obstacle --id G3 --connect tcp/10.0.0.5:7447

The agent asks the world server (or a hardware gateway) for its configuration,
then answers every sense packet with an act packet until its world announces
the end of the run, the world server goes away, or SIGINT/SIGTERM. Its last
line says which. An id the run does not have is refused at once.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import logging
import os
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from robot_agent.interfaces import AgentConfig, Controller
from robot_agent.runtime import WATCHDOG_PERIODS

#: Seconds the agent gives its Zenoh cleanup before it exits regardless.
EXIT_GRACE = 3.0
#: Seconds an agent told to stop by a signal has for its cleanup: a launcher
#: interrupted by Ctrl-C must be gone within 2 s, its agents with it.
SIGNAL_EXIT_GRACE = 1.0


def load_controller(spec: str | None, config: AgentConfig) -> Controller[Any]:
    """The controller for this robot: the role's own, or ``module:Name`` / ``file.py:Name``."""
    if spec is None:
        from robot_agent.controllers import controller_for

        return controller_for(config.role, config.method)
    target, _, name = spec.partition(":")
    if not name:
        raise ValueError(f"--controller {spec!r}: expected MODULE:NAME or FILE.py:NAME")
    if target.endswith(".py"):
        path = Path(target)
        mod_spec = importlib.util.spec_from_file_location(path.stem, path)
        if mod_spec is None or mod_spec.loader is None:
            raise ValueError(f"--controller: cannot load {target}")
        module = importlib.util.module_from_spec(mod_spec)
        sys.modules[mod_spec.name] = module  # dataclasses look their module up there
        mod_spec.loader.exec_module(module)
    else:
        module = importlib.import_module(target)
    factory = getattr(module, name)
    return factory(config) if callable(factory) and not hasattr(factory, "step") else factory


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="robot-agent",
                                description=__doc__.split("\n\n")[0].replace("``", ""))
    need = p.add_argument_group("required arguments")
    need.add_argument("--run", required=True,
                   help="run name: the world's --run, which defaults to its scenario's name")
    need.add_argument("--id", required=True, dest="robot_id",
                   help="robot id: L, P, G1, ... (the world server lists its run's ids)")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="Zenoh router endpoint (default tcp/127.0.0.1:7447)")
    p.add_argument("--zenoh-config", metavar="FILE", help="Zenoh config file (JSON5)")
    p.add_argument("--controller", metavar="MODULE:NAME",
                   help="use another controller than the role's (for tests and experiments)")
    p.add_argument("--watchdog-periods", type=int, default=WATCHDOG_PERIODS,
                   help="periods without a sense packet before stopping "
                        f"(default {WATCHDOG_PERIODS})")
    p.add_argument("--config-timeout", type=float, default=30.0,
                   help="seconds to wait for the world server and its config (default 30)")
    p.add_argument("--exit-with-parent", type=int, metavar="PID",
                   help="exit when this process is no longer the agent's parent (the launcher "
                        "passes its own PID)")
    p.add_argument("-v", "--verbose", action="store_true")
    from robot_agent.gateway_link import add_hardware_arguments

    add_hardware_arguments(p)
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format=f"[{args.robot_id}] %(levelname)s %(message)s")
    log = logging.getLogger("robot_agent")
    if args.hardware:
        from robot_agent.gateway_link import gateway_main

        return gateway_main(args)
    from robot_agent.zenoh_link import (
        DEFAULT_ENDPOINT,
        ConfigRefused,
        ZenohAgent,
        ZenohConfigError,
        fetch_config,
        install_stop_signals,
        make_config,
        open_process_session,
    )

    stop = install_stop_signals()
    try:
        conf = make_config("client", connect=args.connect or ([] if args.zenoh_config else
                                                             [DEFAULT_ENDPOINT]),
                           config_file=args.zenoh_config)
    except ZenohConfigError as exc:
        print(f"robot-agent: {exc}", file=sys.stderr)
        return 2
    # The launcher's PID comes on the command line: reading getppid() here could
    # already see init if the launcher died while this interpreter started.
    parent = args.exit_with_parent
    # A robot may boot before its world server (or gateway): keep trying, unless
    # told to stop or the launcher that started it is gone.
    session, give_up = open_process_session(conf, args.config_timeout, stop, parent,
                                            "robot-agent")
    if session is None:
        return 1
    try:
        try:
            config = fetch_config(session, args.run, args.robot_id, args.config_timeout,
                                  give_up)
        except ConfigRefused as exc:
            print(f"robot-agent: {exc}", file=sys.stderr)
            return 2
        except (TimeoutError, RuntimeError) as exc:
            print(f"robot-agent: {exc}", file=sys.stderr)
            return 1
        try:
            controller = load_controller(args.controller, config)
        except (ValueError, ImportError, AttributeError, KeyError) as exc:
            print(f"robot-agent: {exc}", file=sys.stderr)
            return 2
        with ZenohAgent(session, config, controller, args.watchdog_periods) as agent:
            log.debug("running as %s (%s)", config.robot_id, config.role)
            def stop_on_signal() -> None:
                stop.wait()
                # A step that never returns holds the agent's lock: leave regardless.
                arm_exit_timer(SIGNAL_EXIT_GRACE)
                agent.stop()

            # The watchdog loop ends when a signal sets `stop`.
            threading.Thread(target=stop_on_signal, daemon=True).start()
            agent.spin(parent=parent)
            # Leaving already: a launcher's SIGTERM now must not kill the interpreter
            # mid-shutdown (Python restores the default handlers as it finalizes).
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, signal.SIG_IGN)
            log.info("exiting: %s", agent.exit_reason or "stopped")
            arm_exit_timer()
        return 0
    finally:
        arm_exit_timer()
        session.close()


def arm_exit_timer(seconds: float = EXIT_GRACE) -> None:
    """Leave for sure: undeclaring on a session whose router died can block."""
    timer = threading.Timer(seconds, os._exit, args=(0,))
    timer.daemon = True
    timer.start()


if __name__ == "__main__":
    sys.exit(main())

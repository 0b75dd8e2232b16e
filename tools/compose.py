"""``swarm compose SCENARIO``: a Compose file for one run, a container per process.

    swarm compose paper-one-obstacle -o deploy/compose.paper-one-obstacle.yaml
    podman-compose -f deploy/compose.paper-one-obstacle.yaml up --abort-on-container-exit
    # secured: credentials first (deploy/setup.sh does both)
    swarm secure paper-one-obstacle --out deploy/secure --cert-dir /run/secrets
    swarm compose paper-one-obstacle --secure -o deploy/compose.paper-one-obstacle.secure.yaml

The file follows the Compose specification (no top-level ``name`` or
``version``, so older validators read it too). Services: ``router`` (a Zenoh
router, ``swarm router``, with a health check: its port accepts), ``world``
(the world server as the router's client, writing the record to the mounted
``../runs``) and one ``robot-<id>`` per robot, each a ``robot-agent``; all on
one internal network, started once the router is healthy. The router and the
agents restart on failure (an agent whose robot the scenario kills does not);
the world does not: its exit status is the run's outcome. Compose resolves
relative paths against the file's own folder, so the paths to the repository
(build context, runs/) are computed from where the file is written (``-o``;
the current folder for stdout), and a scenario given by path is mounted
read-only into the world's container at ``/scenarios/<file name>``, which
its command names. With ``--secure``
every process gets its certificate, key and Zenoh config as Compose secrets
(``/run/secrets/<file>``) from the directory ``swarm secure`` wrote.
The image is built from deploy/Dockerfile.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from world_server.scenario import ScenarioError, load_scenario

PORT = 7447
#: Where Compose mounts a service's secrets.
SECRETS = "/run/secrets"


def register(sub: Any) -> None:
    p = sub.add_parser("compose", help="write a Compose file for a scenario",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", help="a built-in scenario name or a path")
    p.add_argument("-o", "--output", help="file to write (default: stdout)")
    p.add_argument("--image", default="swarm-transport",
                   help="image name (default swarm-transport)")
    p.add_argument("--secure", action="store_true",
                   help="mutual TLS and access rules: credentials from `swarm secure ... "
                        f"--cert-dir {SECRETS}` as Compose secrets")
    p.add_argument("--secrets-dir", default="secure", metavar="DIR",
                   help="with --secure: that directory, relative to the Compose file "
                        "(default: secure)")
    p.set_defaults(func=cmd_compose)


#: The repository: the image's build context.
REPO = Path(__file__).resolve().parent.parent
#: Where a scenario file given by path appears inside the world's container.
SCENARIO_MOUNT = "/scenarios"


@dataclass(frozen=True)
class Mounts:
    """Host paths as the Compose file names them: relative to the file's own folder."""

    context: str = ".."
    """The repository, the image's build context."""
    runs: str = "../runs"
    """Where the world's record goes on the host."""
    scenario: tuple[str, str] | None = None
    """A scenario file given by path: (host path, path in the world's container)."""


def _rel(target: Path, base: Path) -> str:
    return Path(os.path.relpath(target.resolve(), base.resolve())).as_posix()


def mounts_for(base: Path, scenario_file: Path | None = None) -> Mounts:
    """The mounts of a Compose file written into folder ``base``."""
    inside = None
    if scenario_file is not None:
        inside = (_rel(scenario_file, base), f"{SCENARIO_MOUNT}/{scenario_file.name}")
    return Mounts(_rel(REPO, base), _rel(REPO / "runs", base), inside)


def services(name: str, robot_ids: Sequence[str], scenario_arg: str, image: str,
             secure: bool = False, killed: Sequence[str] = (),
             mounts: Mounts = Mounts()) -> dict[str, dict[str, Any]]:
    """Every service of the run: its command, dependencies, secrets and policies."""
    proto = "tls" if secure else "tcp"
    volumes = [f"{mounts.runs}:/runs"]
    if mounts.scenario is not None:
        volumes.append(f"{mounts.scenario[0]}:{mounts.scenario[1]}:ro")
        scenario_arg = mounts.scenario[1]
    base: dict[str, Any] = {
        "image": image,
        "build": {"context": mounts.context, "dockerfile": "deploy/Dockerfile"},
        "networks": ["swarm"],
    }
    healthy = {"router": {"condition": "service_healthy"}}

    def creds(who: str) -> dict[str, Any]:
        if not secure:
            return {}
        return {"secrets": ["ca.pem", f"{who}.pem", f"{who}.key", f"{who}.json5"]}

    def zenoh(who: str) -> list[str]:
        return ["--zenoh-config", f"{SECRETS}/{who}.json5"] if secure else []

    out: dict[str, dict[str, Any]] = {
        "router": {
            **base,
            "command": ["swarm", "router", "--listen", f"{proto}/0.0.0.0:{PORT}",
                        *zenoh("router")],
            "restart": "on-failure",
            "healthcheck": {
                "test": ["CMD", "python", "-c",
                         f"import socket; socket.create_connection(('127.0.0.1', {PORT}), 2)"],
                "interval": "2s", "timeout": "3s", "retries": 30,
            },
            **creds("router"),
        },
        "world": {
            **base,
            "command": ["world-server", scenario_arg, "--connect", f"{proto}/router:{PORT}",
                        *zenoh("world"), "--record", f"/runs/{name}.mcap", "--json"],
            "depends_on": healthy,
            "volumes": volumes,
            "restart": "no",
            **creds("world"),
        },
    }
    for rid in robot_ids:
        out[f"robot-{rid.lower()}"] = {
            **base,
            "command": ["robot-agent", "--run", name, "--id", rid, "--connect",
                        f"{proto}/router:{PORT}", *zenoh(rid)],
            "depends_on": healthy,
            "restart": "no" if rid in killed else "on-failure",
            **creds(rid),
        }
    return out


def compose_document(name: str, robot_ids: Sequence[str], scenario_arg: str, image: str,
                     secure: bool = False, secrets_dir: str = "secure",
                     killed: Sequence[str] = (), mounts: Mounts = Mounts()) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "services": services(name, robot_ids, scenario_arg, image, secure, killed, mounts),
        "networks": {"swarm": {"internal": True}},
    }
    if secure:
        files = ["ca.pem"] + [f"{who}.{ext}" for who in ("router", "world", *robot_ids)
                              for ext in ("pem", "key", "json5")]
        doc["secrets"] = {f: {"file": f"./{secrets_dir}/{f}"} for f in files}
    return doc


def _yaml(value: Any, indent: int = 0) -> list[str]:
    """Block mappings down to the values, which are JSON (YAML's flow style)."""
    pad = "  " * indent
    lines = []
    for key, v in value.items():
        if isinstance(v, dict) and v and not (indent >= 2 and key != "healthcheck"):
            lines.append(f"{pad}{key}:")
            lines.extend(_yaml(v, indent + 1))
        else:
            lines.append(f"{pad}{key}: {json.dumps(v)}")
    return lines


def compose_yaml(name: str, robot_ids: Sequence[str], scenario_arg: str, image: str,
                 secure: bool = False, secrets_dir: str = "secure",
                 killed: Sequence[str] = (), mounts: Mounts = Mounts()) -> str:
    flag = " --secure" if secure else ""
    head = (f"# Generated by `swarm compose {scenario_arg}{flag}`: a Zenoh router, the world "
            f"server and {len(robot_ids)} robot agents.\n")
    doc = compose_document(name, robot_ids, scenario_arg, image, secure, secrets_dir, killed,
                           mounts)
    return head + "\n".join(_yaml(doc)) + "\n"


def cmd_compose(args: argparse.Namespace) -> int:
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"swarm compose: {exc}", file=sys.stderr)
        return 2
    base = Path(args.output).parent if args.output else Path.cwd()
    scenario_file = None if scenario.source.startswith("builtin:") else Path(args.scenario)
    text = compose_yaml(scenario.name, list(scenario.robot_ids()), args.scenario, args.image,
                        args.secure, args.secrets_dir, [k.robot for k in scenario.faults.kill],
                        mounts_for(base, scenario_file))
    if args.output:
        with open(args.output, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    return 0

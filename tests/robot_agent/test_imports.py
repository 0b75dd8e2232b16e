"""Controllers see only the agent's own interfaces: never world_server, never zenoh."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import robot_agent

PACKAGE = Path(robot_agent.__file__).parent
#: The transports may use Zenoh (the simulated robot's and the hardware gateway's);
#: nothing else in robot_agent (main.py goes through them).
TRANSPORT = {"zenoh_link.py", "gateway_link.py"}


def imported_modules(path: Path) -> set[str]:
    mods = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            mods |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            mods.add(node.module.split(".")[0])
    return mods


def test_no_module_of_robot_agent_imports_world_server() -> None:
    files = sorted(PACKAGE.rglob("*.py"))
    assert len(files) >= 8
    offenders = [str(f) for f in files if "world_server" in imported_modules(f)]
    assert offenders == []


def test_only_the_transport_imports_zenoh() -> None:
    offenders = [str(f) for f in PACKAGE.rglob("*.py")
                 if "zenoh" in imported_modules(f) and f.name not in TRANSPORT]
    assert offenders == []
    assert "zenoh" in imported_modules(PACKAGE / "zenoh_link.py")


def test_loading_every_controller_pulls_in_neither() -> None:
    code = (
        "import sys, robot_agent.controllers as c, robot_agent.runtime\n"
        "for role in ('leader', 'pusher', 'guider'): c.controller_for(role)\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('zenoh', 'world_server')]\n"
        "print(bad); sys.exit(1 if bad else 0)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr

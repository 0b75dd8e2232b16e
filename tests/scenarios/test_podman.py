"""``deploy/setup.sh`` and ``podman-compose up`` of the generated files: 18 containers
(router, world, 16 agents) run paper-one-obstacle to success, the record on the host.

Slow (it builds a base image from Debian's packages the first time) and skipped
where podman is not installed or the caller is not root.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DEPLOY = REPO / "deploy"


def have_podman() -> bool:
    return os.geteuid() == 0 and all(shutil.which(t) for t in ("podman", "podman-compose"))


@pytest.fixture(scope="module")
def set_up() -> None:
    out = subprocess.run(["sh", str(DEPLOY / "setup.sh")], capture_output=True, text=True,
                         timeout=3600, env={**os.environ, "SWARM": str(REPO / ".venv/bin/swarm")})
    assert out.returncode == 0, out.stderr[-3000:]


@pytest.mark.slow
@pytest.mark.skipif(not have_podman(), reason="needs root and podman-compose")
@pytest.mark.parametrize("variant", ["", ".secure"], ids=["plain", "secure"])
def test_podman_compose_runs_paper_one_obstacle(set_up: None, variant: str) -> None:
    compose = f"compose.paper-one-obstacle{variant}.yaml"
    record = REPO / "runs" / "paper-one-obstacle.mcap"
    record.unlink(missing_ok=True)
    project = f"swarm{variant.replace('.', '-')}"
    cmd = ["podman-compose", "-p", project, "-f", compose]
    try:
        # podman-compose 1.0.3's `up --abort-on-container-exit` did not return when the
        # world exited (measured): start detached and wait for the world's container.
        subprocess.run([*cmd, "up", "-d"], cwd=DEPLOY, capture_output=True, timeout=1200)
        subprocess.run(["podman", "wait", f"{project}_world_1"], capture_output=True,
                       timeout=3600)
        logs = subprocess.run(["podman", "logs", f"{project}_world_1"], capture_output=True,
                              text=True, timeout=60)
        listed = subprocess.run(["podman", "ps", "-a", "--filter", f"name={project}_",
                                 "--format", "{{.Names}}"], capture_output=True, text=True)
    finally:
        subprocess.run([*cmd, "down"], cwd=DEPLOY, capture_output=True, timeout=600)
    assert len(listed.stdout.split()) == 18, listed.stdout
    summary = json.loads(logs.stdout.strip().splitlines()[-1])
    assert summary["success"], summary["reason"]
    assert summary["trajectory_sha256"].startswith("0d938986")
    assert record.stat().st_size > 0

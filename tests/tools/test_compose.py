"""The Compose file: generated from the scenario, in step with the committed ones, and
within the Compose specification's vocabulary."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from swarm_tools.cli import build_parser
from swarm_tools.compose import compose_yaml

import robot_agent.main
import world_server.main
from world_server.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]
#: The keys of the Compose specification this generator uses, per level.
TOP = {"services", "networks", "secrets", "volumes"}
SERVICE = {"image", "build", "command", "depends_on", "volumes", "restart", "healthcheck",
           "networks", "secrets"}


@pytest.mark.parametrize(("secure", "path"), [(False, "compose.paper-one-obstacle.yaml"),
                                              (True, "compose.paper-one-obstacle.secure.yaml")])
def test_committed_compose_file_is_what_the_generator_writes(secure: bool, path: str) -> None:
    sc = load_scenario("paper-one-obstacle")
    text = compose_yaml(sc.name, list(sc.robot_ids()), "paper-one-obstacle", "swarm-transport",
                        secure)
    assert (REPO / "deploy" / path).read_text() == text


@pytest.mark.parametrize("secure", [False, True], ids=["plain", "secure"])
def test_every_service_command_parses_with_the_real_parsers(secure: bool) -> None:
    sc = load_scenario("paper-one-obstacle")
    doc = yaml.safe_load(compose_yaml(sc.name, list(sc.robot_ids()), sc.name, "img", secure))
    assert set(doc) <= TOP and "name" not in doc and "version" not in doc
    services = doc["services"]
    assert set(services) == {"router", "world", *(f"robot-{r.lower()}" for r in sc.robot_ids())}
    proto = "tls" if secure else "tcp"
    for svc in services.values():
        assert set(svc) <= SERVICE and svc["networks"] == ["swarm"]
        for secret in svc.get("secrets", []):
            assert secret in doc["secrets"]
    assert doc["networks"]["swarm"]["internal"] is True
    router = build_parser().parse_args(services["router"]["command"][1:])
    assert router.listen == [f"{proto}/0.0.0.0:7447"]
    assert services["router"]["healthcheck"]["test"][0] == "CMD"
    world = world_server.main.parse_args(services["world"]["command"][1:])
    assert world.scenario == "paper-one-obstacle" and world.connect == [f"{proto}/router:7447"]
    assert services["world"]["volumes"] == ["../runs:/runs"]
    for rid in sc.robot_ids():
        svc = services[f"robot-{rid.lower()}"]
        assert svc["command"][0] == "robot-agent"
        assert svc["depends_on"] == {"router": {"condition": "service_healthy"}}
        args = robot_agent.main.parse_args(svc["command"][1:])
        assert (args.run, args.robot_id, args.connect) == (sc.name, rid, [f"{proto}/router:7447"])
        if secure:
            assert args.zenoh_config == f"/run/secrets/{rid}.json5"
            assert f"{rid}.key" in svc["secrets"]

def test_paths_work_wherever_the_file_is_written_and_a_scenario_file_is_mounted(
        tmp_path: Path) -> None:
    from swarm_tools.cli import main as swarm

    scenario = tmp_path / "mine.toml"
    scenario.write_text((REPO / "world_server" / "scenarios" / "paper-one-obstacle.toml")
                        .read_text())
    out = tmp_path / "elsewhere" / "compose.yaml"
    out.parent.mkdir()
    assert swarm(["compose", str(scenario), "-o", str(out)]) == 0
    doc = yaml.safe_load(out.read_text())
    world = doc["services"]["world"]
    # Compose resolves relative paths against the file's folder.
    assert (out.parent / world["build"]["context"]).resolve() == REPO
    assert (out.parent / world["build"]["context"] / world["build"]["dockerfile"]).exists()
    runs, _ = world["volumes"][0].split(":")
    assert (out.parent / runs).resolve() == REPO / "runs"
    src, dest, mode = world["volumes"][1].split(":")
    assert (out.parent / src).resolve() == scenario.resolve() and mode == "ro"
    assert world["command"][1] == dest == "/scenarios/mine.toml"
    agent = doc["services"]["robot-g3"]
    assert (out.parent / agent["build"]["context"]).resolve() == REPO


def test_the_image_copies_every_package_the_project_installs() -> None:
    # pyproject's package directories must all be in the image, or `pip install .`
    # inside it fails (robot_emulator was missing: "package directory
    # 'robot_emulator' does not exist", found by running tests/scenarios/test_podman.py)
    import tomllib

    repo = Path(__file__).resolve().parents[2]
    dirs = set(tomllib.loads((repo / "pyproject.toml").read_text())["tool"]["setuptools"]
               ["package-dir"].values())
    copied = {line.split()[1] for line in (repo / "deploy" / "Dockerfile").read_text().splitlines()
              if line.startswith("COPY ")}
    assert dirs and dirs <= copied, dirs - copied

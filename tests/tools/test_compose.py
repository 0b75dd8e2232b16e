"""The Compose file: generated from the scenario, in step with the committed one."""

from __future__ import annotations

from pathlib import Path

import yaml
from swarm_tools.compose import compose_yaml

import robot_agent.main
import world_server.main
from world_server.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]


def test_committed_compose_file_is_what_the_generator_writes() -> None:
    sc = load_scenario("paper-one-obstacle")
    text = compose_yaml(sc.name, list(sc.robot_ids()), "paper-one-obstacle", "swarm-transport")
    assert (REPO / "deploy" / "compose.paper-one-obstacle.yaml").read_text() == text


def test_every_service_command_parses_with_the_real_parsers() -> None:
    sc = load_scenario("paper-one-obstacle")
    doc = yaml.safe_load(compose_yaml(sc.name, list(sc.robot_ids()), sc.name, "img"))
    services = doc["services"]
    assert set(services) == {"world", *(f"robot-{r.lower()}" for r in sc.robot_ids())}
    world = world_server.main.parse_args(services["world"]["command"][1:])
    assert world.scenario == "paper-one-obstacle" and world.listen == ["tcp/0.0.0.0:7447"]
    for rid in sc.robot_ids():
        svc = services[f"robot-{rid.lower()}"]
        assert svc["command"][0] == "robot-agent" and svc["depends_on"] == ["world"]
        args = robot_agent.main.parse_args(svc["command"][1:])
        assert (args.run, args.robot_id, args.connect) == (sc.name, rid, ["tcp/world:7447"])

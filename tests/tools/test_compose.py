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
    agent = doc["x-agent"]
    assert (out.parent / agent["build"]["context"]).resolve() == REPO

"""The scenario's optional ``method``: its default, its validation, and the
priors the world senses for it (only for the methods whose papers assume them)."""

from __future__ import annotations

import math

import msgpack
import pytest

from robot_agent.interfaces import METHODS, ObjectSighting
from robot_agent.protocol import (
    PacketError,
    _judge_sense,
    decode_config,
    decode_sense,
    encode_config,
    encode_sense,
)
from world_server.agentconfig import agent_configs
from world_server.loop import run_inproc
from world_server.scenario import ScenarioError, load_scenario, load_scenario_text
from world_server.world import World

FILE = """\
format = 1
name = "m"
max_time = 10.0
{method}
[world]
size = [7.0, 2.0]
[goal]
position = [6.3, 1.0]
radius = 0.4
[formation]
leader = [2.3, 1.0]
heading = 0.0
guiders = 6
[[objects]]
radius = 0.12
"""

#: paper-one-obstacle's and paper-epuck-experiment's hashes over 10 s, taken
#: before the method field existed (commit 2a93a96): a file without the field
#: runs as it did. paper-one-obstacle's since the planner's grown edges keep
#: exactly the clearance (it was d995a5ca...).
HASH_10S = {
    "paper-one-obstacle": "40c9b409af1cd0d4a74f9f3684c685fe31ab4ee129615bc2a505ee5182a04584",
    "paper-epuck-experiment": "8299fe263d130714fb5015d5c9064fb9946fb76b8e766fbd9f86a622d7a90b8c",
}


def test_a_file_without_method_runs_the_papers() -> None:
    s = load_scenario_text(FILE.format(method=""), "t.toml")
    assert s.method == "eoh2022"
    assert all(c.method == "eoh2022" for c in agent_configs(s).values())


@pytest.mark.parametrize("method", METHODS)
def test_every_method_loads(method: str) -> None:
    s = load_scenario_text(FILE.format(method=f'method = "{method}"'), "t.toml")
    assert s.method == method


def test_an_unknown_method_names_the_allowed_ones() -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(FILE.format(method='method = "cagin"'), "t.toml")
    assert info.value.field == "method"
    assert "did you mean 'caging'" in str(info.value)
    for m in METHODS:
        assert m in str(info.value)


def test_a_method_that_is_not_a_string_is_refused() -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(FILE.format(method="method = 3"), "t.toml")
    assert info.value.field == "method" and "string" in info.value.problem


def test_the_override_sets_it() -> None:
    s = load_scenario("paper-one-obstacle", overrides={"method": "occlusion"})
    assert s.method == "occlusion" and ("method", "occlusion") in s.overrides


@pytest.mark.parametrize("name", sorted(HASH_10S))
def test_builtins_keep_their_trajectory(name: str) -> None:
    s = load_scenario(name, overrides={"max_time": 10.0})
    assert run_inproc(s)["trajectory_sha256"] == HASH_10S[name]


def _packets(method: str) -> tuple[list, dict]:
    s = load_scenario("paper-caging-comparison", overrides={"method": method})
    w = World(s)
    return w.sense(0, [()] * len(s.robots)), agent_configs(s)


def test_eoh2022_packets_have_no_priors_and_the_leader_its_pose_and_map() -> None:
    packets, configs = _packets("eoh2022")
    assert all(p.goal_bearing is None and p.objects is None for p in packets)
    assert packets[0].pose is not None and configs["L"].static_map is not None
    raw = msgpack.unpackb(encode_sense(packets[0]))
    assert "beacon" not in raw and "objs" not in raw


@pytest.mark.parametrize("method", ["caging", "occlusion"])
def test_baselines_get_beacon_and_objects_but_no_pose_nor_map(method: str) -> None:
    packets, configs = _packets(method)
    ids = ["L", "P", "G1", "G2", "G3", "G4", "G5", "G6"]
    by_id = dict(zip(ids, packets, strict=True))
    assert all(p.pose is None for p in packets)
    assert all(c.static_map is None for c in configs.values())
    # the leader at (2.3, 1.0) heading +x; goal (6.3, 1.0); O1 (2.035, 1.0), O2 (1.75, 1.0)
    lead = by_id["L"]
    assert lead.goal_bearing == pytest.approx(0.0)
    assert lead.objects == (ObjectSighting("O1", pytest.approx(0.265), pytest.approx(math.pi)),
                            ObjectSighting("O2", pytest.approx(0.55), pytest.approx(math.pi)))
    g1 = by_id["G1"]  # (2.3, 0.75)
    assert g1.goal_bearing == pytest.approx(math.atan2(0.25, 4.0))
    # the wire carries them, both decoders alike
    data = encode_sense(lead)
    assert decode_sense(data) == lead == _judge_sense(data)


def test_beyond_neighbour_range_an_object_is_not_seen() -> None:
    s = load_scenario("paper-caging-comparison",
                      overrides={"method": "caging", "robot.neighbour_range": 0.4})
    lead = World(s).sense(0, [()] * len(s.robots))[0]
    assert [o.id for o in lead.objects or ()] == ["O1"]


def test_a_bad_objs_field_is_malformed() -> None:
    packets, _ = _packets("caging")
    raw = msgpack.unpackb(encode_sense(packets[0]))
    raw["objs"] = [["O1", 0.3]]
    with pytest.raises(PacketError) as info:
        decode_sense(msgpack.packb(raw))
    assert info.value.kind == "malformed"
    raw["objs"] = [["O1", float("nan"), 0.0]]
    with pytest.raises(PacketError) as info:
        decode_sense(msgpack.packb(raw))
    assert info.value.kind == "nonfinite"


def test_the_config_carries_the_method_and_refuses_an_unknown_one() -> None:
    s = load_scenario("paper-caging-comparison", overrides={"method": "caging"})
    c = agent_configs(s)["G1"]
    assert decode_config(encode_config(c)).method == "caging"
    raw = msgpack.unpackb(encode_config(c))
    raw["method"] = "teleport"
    with pytest.raises(PacketError):
        decode_config(msgpack.packb(raw))
    del raw["method"]  # an older world's config: the paper's method
    assert decode_config(msgpack.packb(raw)).method == "eoh2022"

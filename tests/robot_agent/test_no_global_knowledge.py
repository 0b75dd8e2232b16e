"""Controllers use no world position or global knowledge.

* Guider and pusher modules never touch ``SensePacket.pose`` (source check);
  their configs carry no map.
* Their step results do not change when the pose field is filled in, and a
  whole run gives the same guider/pusher commands when the world is
  translated (same relative sensing), to rounding.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect

import numpy as np

from robot_agent.controllers import controller_for, guider, pusher
from robot_agent.interfaces import Pose
from world_server.agentconfig import agent_configs
from world_server.scenario import load_scenario
from world_server.world import World


def _attributes(module: object) -> set[str]:
    tree = ast.parse(inspect.getsource(module))  # type: ignore[arg-type]
    return {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}


def test_guider_and_pusher_never_read_a_pose() -> None:
    for mod in (guider, pusher):
        attrs = _attributes(mod)
        assert "pose" not in attrs and "static_map" not in attrs, mod.__name__


def test_only_the_leader_gets_the_map() -> None:
    cfgs = agent_configs(load_scenario("paper-one-obstacle"))
    assert cfgs["L"].static_map is not None
    assert all(c.static_map is None for k, c in cfgs.items() if k != "L")


def _run(overrides: dict | None, ticks: int) -> list[np.ndarray]:
    sc = load_scenario("paper-no-obstacle", overrides)
    w = World(sc)
    cfgs = agent_configs(sc)
    ctrls = [controller_for(r.role) for r in sc.robots]
    states = [c.initial_state(cfgs[r.id]) for c, r in zip(ctrls, sc.robots, strict=True)]
    inboxes: list = [()] * len(sc.robots)
    out = []
    for k in range(ticks):
        pk = w.sense(k, inboxes)
        cmds = np.zeros((len(sc.robots), 2))
        boxes = []
        for i, r in enumerate(sc.robots):
            states[i], c, ob = ctrls[i].step(states[i], pk[i], cfgs[r.id])
            cmds[i] = (c.v, c.omega)
            boxes.append(ob)
        out.append(cmds.copy())
        w.step(cmds)
        inboxes = w.deliver(boxes)
    return out


def test_pose_field_is_ignored_by_guider_and_pusher() -> None:
    sc = load_scenario("paper-no-obstacle")
    w = World(sc)
    cfgs = agent_configs(sc)
    pk = w.sense(0, [()] * len(sc.robots))
    for i, r in enumerate(sc.robots):
        if r.role == "leader":
            continue
        c = controller_for(r.role)
        s0 = c.initial_state(cfgs[r.id])
        a = c.step(s0, pk[i], cfgs[r.id])
        b = c.step(s0, dataclasses.replace(pk[i], pose=Pose(99.0, -5.0, 1.0)), cfgs[r.id])
        assert a == b


def test_translated_world_gives_the_same_guider_and_pusher_commands() -> None:
    ticks = 600  # 30 s: the first cycle, tails following in contact and lining up
    base = _run(None, ticks)
    moved = _run({"formation.leader": [3.3, 1.0], "goal.position": [6.8, 1.0]}, ticks)
    for k in range(ticks):
        assert np.allclose(base[k][1:], moved[k][1:], atol=1e-6), k


def test_the_range_noise_figure_is_the_robots_own_and_nothing_else() -> None:
    # faults.sensor_noise reaches the controllers as their sensors' noise
    # figure (RobotParams.range_noise); the rest of the config is unchanged
    plain = agent_configs(load_scenario("paper-no-obstacle"))
    noisy = agent_configs(load_scenario("paper-no-obstacle", {"faults.sensor_noise": 0.005}))
    assert all(c.robot.range_noise == 0.0 for c in plain.values())
    for k, c in noisy.items():
        assert c.robot.range_noise == 0.005
        assert dataclasses.replace(c, robot=dataclasses.replace(c.robot, range_noise=0.0)) \
            == plain[k]

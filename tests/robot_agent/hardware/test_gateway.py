"""The gateway's period: tracker, radio and calibration into the unchanged controller."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from robot_agent.controllers import controller_for
from robot_agent.hardware.calibration import load_calibration
from robot_agent.hardware.gateway import Gateway, GatewayOptions, decode_radio, encode_radio
from robot_agent.hardware.link import LinkStats, Reading
from robot_agent.hardware.models import MODELS
from robot_agent.hardware.tracker import TrackedPose, decode_pose, encode_pose
from robot_agent.interfaces import Command, Pose, SensePacket
from robot_agent.runtime import AgentRuntime
from world_server.agentconfig import agent_configs
from world_server.scenario import load_scenario


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def now(self) -> float:
        return self.t


class FakeDriver:
    def __init__(self, clock: Clock) -> None:
        self.model = MODELS["epuck"]
        self.stats = LinkStats()
        self.clock = clock
        self.steps = (0, 0)
        self.prox = (40,) * 8
        self.commands: list[tuple[int, int]] = []
        self.stops = 0

    def read(self) -> Reading | None:
        return Reading(self.prox, self.steps, self.clock.t)

    def drive(self, left: int, right: int) -> None:
        self.commands.append((left, right))

    def stop(self) -> None:
        self.stops += 1
        self.commands.append((0, 0))

    def close(self) -> None:
        pass


class Recorder:
    """A controller that records its percepts and drives forward."""

    def __init__(self) -> None:
        self.seen: list[SensePacket] = []

    def initial_state(self, config: Any) -> int:
        return 0

    def step(self, state: int, percept: SensePacket, config: Any) -> tuple[int, Command, list]:
        self.seen.append(percept)
        return state + 1, Command(0.05, 0.0), [{"k": state}]

    def state_name(self, state: int) -> str:
        return "rec"


def epuck_configs() -> dict[str, Any]:
    ring = [-17, -46, -90, -151, 151, 90, 46, 17]
    sc = load_scenario("paper-epuck-experiment", overrides={"robot.sensor_angles_deg": ring})
    return agent_configs(sc)


def make(robot_id: str = "G1", tracker: bool = True) -> tuple[Gateway, FakeDriver, Clock, Recorder]:
    clock = Clock()
    cfg = epuck_configs()[robot_id]
    rec = Recorder()
    drv = FakeDriver(clock)
    gw = Gateway(AgentRuntime(cfg, rec, clock=clock), drv, load_calibration(), clock,
                 GatewayOptions(tracker=tracker, start_pose=Pose(0.4, 0.3, 0.0)))
    return gw, drv, clock, rec


def track(gw: Gateway, rid: str, x: float, y: float, th: float = 0.0) -> None:
    gw.on_tracker(TrackedPose(rid, 0.0, Pose(x, y, th)))


def test_tracker_pose_message_round_trips() -> None:
    tp = decode_pose(encode_pose("G1", 12.5, 0.1, 0.2, -1.0))
    assert tp.id == "G1" and tp.stamp == 12.5 and tp.pose == Pose(0.1, 0.2, -1.0)


def test_no_tracker_pose_no_step_and_the_robot_stopped() -> None:
    gw, drv, clock, rec = make()
    assert gw.period() is None
    assert rec.seen == [] and drv.commands[-1] == (0, 0)
    track(gw, "G1", 0.5, 0.2)
    assert gw.period() == [{"k": 0}]
    assert drv.commands[-1] == MODELS["epuck"].wheel_steps(0.05, 0.0)
    clock.t += 0.3  # the tracker goes silent
    assert gw.period() is None and drv.commands[-1] == (0, 0)
    track(gw, "G1", 0.5, 0.2)  # and comes back: the robot goes on
    assert gw.period() is not None


def test_neighbours_heading_radio_reach_from_the_tracker() -> None:
    gw, drv, clock, rec = make("G1")
    track(gw, "G1", 0.5, 0.2, math.pi / 2)
    track(gw, "G3", 0.6, 0.2)  # 0.1 m to the right in the map: bearing -pi/2 for G1
    track(gw, "P", 0.5, 0.6)  # 0.4 m: a neighbour, beyond comm_range (0.25)
    track(gw, "L", 0.5, 0.95)  # 0.75 m: out of neighbour_range (0.5)
    for sender in ("P", "G3", "L"):
        gw.on_radio(sender, [{"from": sender}])
    gw.on_radio("G1", [{"from": "me"}])
    gw.period()
    p = rec.seen[-1]
    assert p.heading == math.pi / 2 and p.pose is None
    assert [n.id for n in p.neighbours] == ["G3", "P"]
    assert math.isclose(p.neighbours[0].distance, 0.1)
    assert math.isclose(p.neighbours[0].bearing, -math.pi / 2)
    assert [m.sender for m in p.inbox] == ["G3"]
    assert p.ranges == (0.05,) * 8  # floor raw values: nothing seen


def test_only_the_leader_gets_its_pose() -> None:
    gw, _, _, rec = make("L")
    track(gw, "L", 0.4, 0.3, 0.1)
    gw.period()
    assert rec.seen[-1].pose == Pose(0.4, 0.3, 0.1)


def test_odometry_from_step_counters_across_a_wrap() -> None:
    gw, drv, clock, rec = make(tracker=False)
    drv.steps = (32700, 32700)
    gw.period()
    clock.t += 0.1
    drv.steps = (-32736, -32736)  # 100 steps on, across the wrap
    gw.period()
    p = rec.seen[-1]
    assert math.isclose(p.v, 100 * MODELS["epuck"].metres_per_step / 0.1)
    assert p.omega == 0.0 and p.neighbours == ()


def test_radio_packets_round_trip_and_bad_ones_drop() -> None:
    assert decode_radio(encode_radio("G2", [{"a": 1}])) == ("G2", [{"a": 1}])
    assert decode_radio(b"\x01garbage") is None


def test_the_gateway_runs_the_simulations_controller_classes_and_configuration() -> None:
    """No hardware-only controller code: gateway_main loads the controller exactly as the
    simulated agent does, on the world's config with only the ring from the calibration."""
    import robot_agent.gateway_link as gl
    from robot_agent.main import load_controller

    cal = load_calibration()
    for cfg in epuck_configs().values():
        hw = replace(cfg, robot=cal.robot_params(cfg.robot))
        assert type(load_controller(None, hw)) is type(controller_for(cfg.role))
        # everything but the sensor figures is the simulation's
        assert replace(hw, robot=cfg.robot) == cfg
        assert hw.robot.sensor_angles == cfg.robot.sensor_angles
        assert hw.robot.sensing_range == cfg.robot.sensing_range
    src = open(gl.__file__).read()
    assert "load_controller(args.controller, config)" in src
    assert "sense_key" not in src  # the gateway never listens to the world's senses


def test_tracker_frames_are_averaged() -> None:
    from robot_agent.hardware.tracker import TrackerView

    tv = TrackerView("G1", 0.5, 0.25, smoothing=2)
    tv.update(TrackedPose("G1", 0.0, Pose(0.0, 0.0, 3.1)), 0.0)
    tv.update(TrackedPose("G1", 0.1, Pose(0.002, 0.0, -3.1)), 0.1)
    p = tv.own(0.1, 0.25)
    assert p is not None and math.isclose(p.x, 0.001)
    assert abs(abs(p.theta) - math.pi) < 1e-9  # the mean across +-pi is pi, not 0

"""The baselines' controllers, one step at a time on packets built by hand."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from robot_agent.controllers import controller_for
from robot_agent.controllers.baselines import caging, cyclic, occlusion
from robot_agent.controllers.guider import FIC, LINE, STOP_S
from robot_agent.interfaces import (
    AgentConfig,
    Message,
    Neighbour,
    ObjectSighting,
    Pose,
    SensePacket,
)
from world_server.agentconfig import agent_configs
from world_server.scenario import load_scenario


def configs(method: str, name: str = "paper-caging-comparison") -> dict[str, AgentConfig]:
    return agent_configs(load_scenario(name, overrides={"method": method}))


def packet(cfg: AgentConfig, *, nbrs: tuple[Neighbour, ...] = (), objs=None, goal=None,
           inbox: tuple[Message, ...] = (), ranges=None, pose=None, heading=0.0,
           tick: int = 5) -> SensePacket:
    s = cfg.robot.sensing_range
    rr = tuple(ranges) if ranges is not None else (s,) * len(cfg.robot.sensor_angles)
    return SensePacket(tick, tick * cfg.dt, rr, nbrs, heading, 0.0, 0.0, inbox, pose, goal, objs)


def test_every_method_has_a_controller_for_every_role() -> None:
    for role in ("leader", "pusher", "guider"):
        assert type(controller_for(role, "caging")).__name__ == "CagingController"
        assert type(controller_for(role, "occlusion")).__name__ == "OcclusionController"
    assert type(controller_for("guider", "cyclic-shift")).__name__ == "CyclicGuider"
    assert type(controller_for("pusher", "cyclic-shift")).__name__ == "PusherController"
    with pytest.raises(ValueError, match="methods: eoh2022"):
        controller_for("guider", "teleport")


# ------------------------------------------------------------------ caging

#: Two objects behind the robot (O1 r = 0.14 at 0.265 m, O2 r = 0.12 at 0.55 m):
#: it cages the nearer, O1, on the ring of radius 0.14 + 0.1 + 0.025 = 0.265 m.
OBJS = (ObjectSighting("O1", 0.265, math.pi), ObjectSighting("O2", 0.55, math.pi))


def _mates(gap: float, r: float = 0.1) -> tuple[Neighbour, Neighbour]:
    """Two ring neighbours either side of the robot on the ring round O1 (-0.265, 0)."""
    c, radius = (-0.265, 0.0), 0.265
    half = 2 * math.asin((gap + 2 * r) / (2 * radius))
    out = []
    for rid, sign in (("A", 1), ("B", -1)):
        a = sign * half
        x, y = c[0] + radius * math.cos(a), c[1] + radius * math.sin(a)
        out.append(Neighbour(rid, math.hypot(x, y), math.atan2(y, x)))
    return out[0], out[1]


def test_caging_sees_its_cage_and_closure() -> None:
    cfg = configs("caging")["G1"]
    p = caging.CagingParams.of(cfg)
    c = caging.cage(packet(cfg, objs=OBJS, nbrs=_mates(0.05)), cfg, p)
    assert c is not None
    assert (c.cx, c.cy) == pytest.approx((-0.265, 0.0))  # the nearest object
    assert c.radius == pytest.approx(0.14 + 0.1 + p.ring_margin)
    assert c.succ is not None and c.pred is not None and {c.succ.id, c.pred.id} == {"A", "B"}
    assert c.closure
    # a gap wider than 0.9 of O1's diameter (0.252 m) is open
    open_ = caging.cage(packet(cfg, objs=OBJS, nbrs=_mates(0.26)), cfg, p)
    assert open_ is not None and not open_.closure
    assert caging.cage(packet(cfg, objs=()), cfg, p) is None


def test_caging_transports_only_when_both_ring_neighbours_see_closure() -> None:
    cfg = configs("caging")["G1"]
    ctrl = caging.CagingController()
    s = caging.CagingState(caging.SURROUND, True, 10)
    yes = (Message("A", {"cage": True}), Message("B", {"cage": True}))
    half = (Message("A", {"cage": True}), Message("B", {"cage": False}))
    pk = packet(cfg, objs=OBJS, nbrs=_mates(0.05), goal=0.0, inbox=yes)
    new, cmd, out = ctrl.step(s, pk, cfg)
    assert new.mode == caging.TRANSPORT and out == ({"cage": True},)
    assert cmd.v > 0.0  # the goal is straight ahead, the objects behind
    new, _, _ = ctrl.step(s, replace(pk, inbox=half), cfg)
    assert new.mode == caging.SURROUND
    # closure failing here falls back too
    new, _, out = ctrl.step(s, replace(pk, neighbours=_mates(0.3), inbox=yes), cfg)
    assert new.mode == caging.SURROUND and out == ({"cage": False},)
    # O2 nearer than O1: the cage is O2's
    swapped = (ObjectSighting("O1", 0.55, math.pi), ObjectSighting("O2", 0.245, math.pi))
    c = caging.cage(packet(cfg, objs=swapped), cfg, caging.CagingParams.of(cfg))
    assert c is not None and c.radius == pytest.approx(0.12 + 0.1 + 0.025)


def test_caging_approaches_from_afar_and_surround_keeps_the_ring() -> None:
    cfg = configs("caging")["G1"]
    ctrl = caging.CagingController()
    far = (ObjectSighting("O1", 0.9, 0.3),)
    new, cmd, _ = ctrl.step(ctrl.initial_state(cfg), packet(cfg, objs=far), cfg)
    assert new.mode == caging.APPROACH and cmd.v > 0.0 and cmd.omega > 0.0  # turns to it
    p = caging.CagingParams.of(cfg)
    # inside the ring (0.25 m from O1's centre, ring 0.265): steps outward
    near = (ObjectSighting("O1", 0.25, math.pi), ObjectSighting("O2", 0.535, math.pi))
    c = caging.cage(packet(cfg, objs=near), cfg, p)
    assert c is not None and c.rho == pytest.approx(0.25) and c.rho < c.radius
    vx, _ = caging.surround(c, packet(cfg, objs=near), cfg, p, None)
    assert vx == pytest.approx(p.k_radial * (c.radius - c.rho))  # away from the centre
    # transporting (goal to the side), the ring never pushes off the objects
    vx_t, vy_t = caging.surround(c, packet(cfg, objs=near), cfg, p, 0.5 * math.pi)
    assert vx_t == pytest.approx(0.0, abs=1e-12) and vy_t > 0.0


def test_caging_with_nothing_in_view_turns_to_look() -> None:
    cfg = configs("caging")["G1"]
    ctrl = caging.CagingController()
    new, cmd, out = ctrl.step(ctrl.initial_state(cfg), packet(cfg, objs=()), cfg)
    assert new.mode == caging.SEARCH and cmd.v == 0.0 and cmd.omega > 0.0
    assert out == ({"cage": False},)


# ------------------------------------------------------------------ occlusion


def test_occlusion_is_the_object_hiding_the_goal() -> None:
    o = occlusion.Seen("O1", 0.5, 0.0, 0.14)
    assert occlusion.occludes(o, 0.0)
    assert occlusion.occludes(o, 0.27)  # asin(0.14 / 0.5) = 0.284
    assert not occlusion.occludes(o, 0.30)
    assert not occlusion.occludes(o, math.pi)


def test_occlusion_pushes_where_it_occludes_and_moves_round_where_not() -> None:
    cfg = configs("occlusion")["G1"]
    ctrl = occlusion.OcclusionController()
    s = ctrl.initial_state(cfg)
    touching = (ObjectSighting("O1", 0.14 + 0.1 + 0.02, 0.0),)
    new, cmd, out = ctrl.step(s, packet(cfg, objs=touching, goal=0.05), cfg)
    assert new.mode == occlusion.PUSH and cmd.v > 0.0 and abs(cmd.omega) < 1e-9
    assert out == ()
    # the goal on the robot's left of the object: round it clockwise, i.e. to
    # the object's right side, which is the far side from a goal up there
    new, cmd, _ = ctrl.step(s, packet(cfg, objs=touching, goal=1.2), cfg)
    assert new.mode == occlusion.AROUND
    assert cmd.omega < 0.0 or cmd.v < 0.0
    far = (ObjectSighting("O1", 0.9, -0.4),)
    new, cmd, _ = ctrl.step(s, packet(cfg, objs=far, goal=0.0), cfg)
    assert new.mode == occlusion.APPROACH and cmd.omega < 0.0


def test_occlusion_walks_at_random_repeatably_and_away_from_walls() -> None:
    cfg = configs("occlusion")["G1"]
    ctrl = occlusion.OcclusionController()
    s0 = ctrl.initial_state(cfg)
    assert s0.rng == occlusion.seed_of("G1") != occlusion.seed_of("G2")
    a = ctrl.step(s0, packet(cfg, objs=(), goal=0.0), cfg)
    b = ctrl.step(s0, packet(cfg, objs=(), goal=0.0), cfg)
    assert a == b and a[0].mode == occlusion.SEARCH and a[1].v > 0.0
    assert occlusion.xorshift32(1) == 270369
    angles = cfg.robot.sensor_angles
    blocked = [0.02 if abs(x - 0.26) < 0.01 else cfg.robot.sensing_range for x in angles]
    _, cmd, _ = ctrl.step(s0, packet(cfg, objs=(), goal=0.0, ranges=blocked), cfg)
    assert cmd.v == 0.0 and cmd.omega < 0.0  # something ahead-left: turn right


# ------------------------------------------------------------------ cyclic shift


def test_progress_merges_by_maximum_and_ignores_junk() -> None:
    p = cyclic.Progress(1, 0, 1)
    inbox = (Message("G2", {"cs": [2, 1, 0], "g": 0.5}), Message("G3", {"cs": [9, "x", 0]}),
             Message("G4", {"cs": [3, 3]}))
    merged, gamma = p.merge(inbox)
    assert merged == cyclic.Progress(2, 1, 1) and gamma == 0.5
    assert merged.completed() == 2


def test_lining_up_order_turns_with_each_shift() -> None:
    cfg = configs("cyclic-shift", "paper-one-obstacle")["G1"]
    assert cyclic.head_of(cfg, 1, 7, 0) == "G1"
    assert cyclic.head_of(cfg, 1, 7, 1) == "G7"  # the old tail
    assert cyclic.head_of(cfg, 2, 7, 2) == "G13"


def test_the_tail_sets_off_by_itself_when_the_leader_has_stopped() -> None:
    cfgs = configs("cyclic-shift", "paper-one-obstacle")
    ctrl = cyclic.CyclicGuider()
    go = (Message("L", {"cs": [0, -1, -1], "g": 0.0}),)
    tail = cfgs["G7"]
    new, _, out = ctrl.step(ctrl.initial_state(tail), packet(tail, inbox=go), tail)
    assert new.mode == FIC and new.head == "G1" and new.shift == 0
    assert out == ({"cs": [0, -1, -1], "g": 0.0},)
    mid = cfgs["G4"]
    new, cmd, _ = ctrl.step(ctrl.initial_state(mid), packet(mid, inbox=go), mid)
    assert new.mode == STOP_S and (cmd.v, cmd.omega) == (0.0, 0.0)
    # without the leader's word nobody moves
    new, _, _ = ctrl.step(ctrl.initial_state(tail), packet(tail), tail)
    assert new.mode == STOP_S


def test_the_vedf_origin_is_one_step_ahead_of_the_head() -> None:
    cfg = configs("cyclic-shift", "paper-one-obstacle")["G7"]
    ctrl = cyclic.CyclicGuider()
    adv = 2 * 0.1 + 0.05 + 0.15 * 0.1  # Gains.advance
    s = replace(ctrl.initial_state(cfg), mode=LINE, shift=0, head="G1", gamma=0.0,
                progress=cyclic.Progress(0, -1, -1))
    # the head behind on the right: the origin ahead of it is 0.18 m off, ahead-right
    new, cmd, _ = ctrl.step(s, packet(cfg, nbrs=(Neighbour("G1", 0.3, -2.5),)), cfg)
    assert new.mode == LINE and cmd.omega < 0.0
    # the head exactly one step behind: arrived, row 1's shift 0 done
    new, cmd, out = ctrl.step(s, packet(cfg, nbrs=(Neighbour("G1", adv, math.pi),)), cfg)
    assert new.mode == STOP_S and new.progress == cyclic.Progress(0, 0, -1)
    assert out[0]["cs"] == [0, 0, -1]


def test_the_leader_steps_once_a_cycle_and_waits_for_both_rows() -> None:
    cfg = configs("cyclic-shift", "paper-no-obstacle")["L"]
    ctrl = cyclic.CyclicLeader()
    pusher = Neighbour("P", 0.6, math.pi)
    s, cmd, _ = ctrl.step(ctrl.initial_state(cfg),
                          packet(cfg, pose=Pose(2.3, 1.0, 0.0), nbrs=(pusher,)), cfg)
    assert s.mode == cyclic.MOVING and s.gamma == pytest.approx(0.0) and cmd.v > 0.0
    s, cmd, out = ctrl.step(s, packet(cfg, pose=Pose(2.3 + 0.265, 1.0, 0.0), nbrs=(pusher,)),
                            cfg)
    assert s.mode == STOP_S and s.progress.go == 0 and cmd.v == 0.0
    assert out[0]["cs"] == [0, -1, -1]
    here = Pose(2.565, 1.0, 0.0)
    one = (Message("G7", {"cs": [0, 0, -1]}),)
    s, _, _ = ctrl.step(s, packet(cfg, pose=here, nbrs=(pusher,), inbox=one), cfg)
    assert s.mode == STOP_S  # row 2 not yet
    both = (Message("G14", {"cs": [0, 0, 0]}),)
    far = Neighbour("P", 2.0, math.pi)
    held, _, _ = ctrl.step(s, packet(cfg, pose=here, nbrs=(far,), inbox=both), cfg)
    assert held.mode == STOP_S  # the pusher lags: it waits
    s, cmd, _ = ctrl.step(s, packet(cfg, pose=here, nbrs=(pusher,), inbox=both), cfg)
    assert s.mode == cyclic.MOVING and cmd.v > 0.0

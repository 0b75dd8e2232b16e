"""Occlusion-based pushing (Chen, Gauci, Li, Kolling and Gross, T-RO 2015), a
reconstruction (``docs/baselines.md``).

Every robot runs this program, whatever its role in the roster; there is no
radio at all. Its priors (``METHOD_PRIORS["occlusion"]``) are the object
sensor and the goal beacon's bearing, which is what Chen et al.'s camera
gives: whether an object is in view, where, and whether it hides the goal.

A robot pushes only where the object *occludes* the goal: seen from the
robot, the goal's bearing lies within the object's angular radius,
|goal - b_o| < asin(r_o / d_o). Pushing there drives the object towards the
goal (for a convex object, Chen et al. prove it). The state machine of the
re-implementations ``docs/baselines.md`` names, one function each:

* ``search`` (:func:`search`): no object in view: a random walk (forward,
  a new turn rate every ``walk_period``, from a pseudo-random generator that
  lives in the state, seeded by the robot's id: no global random state),
  turning in place away from anything the front rays see;
* ``approach`` (:func:`towards`): an object in view, farther than
  ``near`` from its surface: straight at it;
* ``push`` (:func:`towards`): near and the object occludes the goal: into it;
* ``move-around`` (:func:`move_around`): near, not occluding: round the
  object at ``near`` from its surface, the short way to its far side from
  the goal, until it occludes.

With several objects in view the robot works on the nearest. The goal
beacon is seen through obstacles, but an obstacle between object and goal
blocks the push: the method has no way round one (Chen et al. assume free
space), which is the contrast it gives.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from robot_agent.controllers.baselines._common import Seen, clip_norm, drive, seen_objects
from robot_agent.interfaces import AgentConfig, Command, Payload, SensePacket

SEARCH = "search"
APPROACH = "approach"
PUSH = "push"
AROUND = "move-around"


@dataclass(frozen=True, slots=True)
class OcclusionParams:
    """Gains, resolved for one robot (r = ``robot.radius``, v = ``max_speed``)."""

    near: float
    """m from the object's surface to this robot's: within it the robot pushes
    or moves round; 0.5 r (choice: close enough to touch within a second)."""
    walk_speed: float
    """m/s of the random walk: 0.6 v (choice)."""
    walk_period: int
    """Ticks between the random walk's new turn rates: 40 (2 s at 20 Hz; choice)."""
    push_speed: float
    """m/s into the object: 0.6 v (choice: Chen et al.'s e-pucks push at a
    fraction of their top speed so the object does not bounce off)."""
    around_speed: float
    """m/s round the object: 0.6 v (choice)."""
    k_radial: float
    """1/s: radial speed per metre off the ``near`` circle while moving round, 3."""
    front_block: float
    """m: a front ray (within 45 deg) reading below this turns a walker away: 0.6 s_max."""
    turn_gain: float
    """rad/s per rad of heading error of the drive: 4 (choice)."""

    @staticmethod
    def of(config: AgentConfig) -> OcclusionParams:
        p = config.robot
        r, v = p.radius, p.max_speed
        return OcclusionParams(near=0.5 * r, walk_speed=0.6 * v, walk_period=40,
                               push_speed=0.6 * v, around_speed=0.6 * v, k_radial=3.0,
                               front_block=0.6 * p.sensing_range, turn_gain=4.0)


@dataclass(frozen=True, slots=True)
class OcclusionState:
    mode: str
    """``search``, ``approach``, ``push`` or ``move-around``."""
    rng: int
    """The random walk's xorshift32 state (never 0)."""
    turn: float
    """The random walk's current turn rate, rad/s."""
    ticks: int
    """Ticks in the current mode."""


def xorshift32(x: int) -> int:
    """One step of Marsaglia's xorshift32 (a generator a microcontroller runs)."""
    x ^= (x << 13) & 0xFFFFFFFF
    x ^= x >> 17
    x ^= (x << 5) & 0xFFFFFFFF
    return x & 0xFFFFFFFF


def seed_of(robot_id: str) -> int:
    """A non-zero seed from the robot's id (FNV-1a: the same on every machine)."""
    h = 0x811C9DC5
    for b in robot_id.encode():
        h = ((h ^ b) * 0x01000193) & 0xFFFFFFFF
    return h or 1


def occludes(o: Seen, goal_bearing: float) -> bool:
    """Whether object ``o`` (robot frame) hides the goal beacon from this robot."""
    d = math.hypot(o.x, o.y)
    half = math.pi / 2 if d <= o.radius else math.asin(o.radius / d)
    return abs(math.remainder(goal_bearing - math.atan2(o.y, o.x), 2.0 * math.pi)) < half


def search(s: OcclusionState, percept: SensePacket, config: AgentConfig, p: OcclusionParams
           ) -> tuple[OcclusionState, Command]:
    """The random walk, away from what the front rays see."""
    rng, turn = s.rng, s.turn
    if s.mode != SEARCH or s.ticks % p.walk_period == 0:
        rng = xorshift32(rng)
        turn = (rng / 0xFFFFFFFF - 0.5) * config.robot.max_turn_rate
    angles = config.robot.sensor_angles
    front = [(v, a) for v, a in zip(percept.ranges, angles, strict=True)
             if abs(math.remainder(a, 2.0 * math.pi)) <= math.pi / 4]
    blocked = [(v, a) for v, a in front if v < p.front_block]
    ticks = s.ticks + 1 if s.mode == SEARCH else 0
    state = OcclusionState(SEARCH, rng, turn, ticks)
    if blocked:
        side = min(blocked)[1]
        w = -math.copysign(0.6 * config.robot.max_turn_rate, side if side != 0.0 else 1.0)
        return state, Command(0.0, w)
    return state, Command(p.walk_speed, turn)


def towards(o: Seen, speed: float, config: AgentConfig, p: OcclusionParams) -> Command:
    """Straight at the object's centre (approach, and push)."""
    d = math.hypot(o.x, o.y)
    return drive(speed * o.x / d, speed * o.y / d, p.turn_gain, config)


def move_around(o: Seen, goal_bearing: float, config: AgentConfig, p: OcclusionParams
                ) -> Command:
    """Round the object at ``near`` from its surface, the short way to the side
    of it away from the goal (the beacon taken as far: the goal's bearing
    from the object is about its bearing from the robot)."""
    d = math.hypot(o.x, o.y)
    qx, qy = -o.x / d, -o.y / d  # this robot from the object, unit
    gx, gy = math.cos(goal_bearing), math.sin(goal_bearing)
    # +1: counter-clockwise round the object brings the robot behind it
    sense = 1.0 if (o.x * gy - o.y * gx) >= 0.0 else -1.0
    radial = p.k_radial * (o.radius + config.robot.radius + p.near - d)
    vx = radial * qx + sense * p.around_speed * -qy
    vy = radial * qy + sense * p.around_speed * qx
    vx, vy = clip_norm(vx, vy, config.robot.max_speed)
    return drive(vx, vy, p.turn_gain, config)


class OcclusionController:
    """Every robot's occlusion-based pushing; see the module docstring."""

    def initial_state(self, config: AgentConfig) -> OcclusionState:
        return OcclusionState(SEARCH, seed_of(config.robot_id), 0.0, 0)

    def step(self, state: OcclusionState, percept: SensePacket, config: AgentConfig
             ) -> tuple[OcclusionState, Command, Sequence[Payload]]:
        p = OcclusionParams.of(config)
        objs = seen_objects(percept.objects, config)
        goal = percept.goal_bearing
        if not objs or goal is None:
            state, cmd = search(state, percept, config, p)
            return state, cmd, ()
        o = min(objs, key=lambda s: math.hypot(s.x, s.y))
        gap = math.hypot(o.x, o.y) - o.radius - config.robot.radius
        if gap > p.near + config.robot.radius:
            mode, cmd = APPROACH, towards(o, config.robot.max_speed, config, p)
        elif occludes(o, goal):
            mode, cmd = PUSH, towards(o, p.push_speed, config, p)
        else:
            mode, cmd = AROUND, move_around(o, goal, config, p)
        ticks = state.ticks + 1 if mode == state.mode else 0
        return OcclusionState(mode, state.rng, state.turn, ticks), cmd, ()

    def state_name(self, state: OcclusionState) -> str:
        return state.mode

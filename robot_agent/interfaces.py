"""The robot's contract: what a controller sees and what it answers.

This module is the seam between a controller and whatever runs it (the world
server's simulation, or a hardware gateway on an e-puck). Everything a
controller may know arrives in a :class:`SensePacket`; everything it may do
leaves in a :class:`Command` and an outbox of radio payloads. Nothing here
imports the world server or Zenoh.

Frames and units (ROS REP 103): SI units, radians, angles counter-clockwise.
The robot's own frame has x forward and y to its left, so a bearing of +pi/2
is the robot's left side and -pi/2 its right side. The world (map) frame has
its origin at the arena's lower-left corner, x right, y up.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol, TypeVar

#: A radio payload: a msgpack-able mapping of str to None, bool, int, float,
#: str, or lists/maps of those. The controller owns its meaning.
Payload = Mapping[str, Any]

ROLES = ("leader", "pusher", "guider")

#: The transport methods a run may use (the scenario's optional ``method``).
#: ``eoh2022`` is the paper's; the others are the baselines it is measured
#: against (``docs/baselines.md``): caging (Pereira, Campos and Kumar 2004),
#: occlusion-based pushing (Chen et al. 2015) and the paper's own predecessor,
#: the cyclic shift without obstacles (Eoh et al. 2017, as section III of the
#: paper describes it).
METHODS = ("eoh2022", "caging", "occlusion", "cyclic-shift")
DEFAULT_METHOD = "eoh2022"

#: What each method's robots sense beyond the range ring, the range-and-bearing
#: board, the compass, odometry and the radio, which every robot has:
#:
#: * ``leader_pose``, ``leader_map``: the leader's own pose
#:   (:attr:`SensePacket.pose`) and the static map (:attr:`AgentConfig.static_map`),
#:   the path-planning leader of the paper's section II-A (and of its predecessor);
#: * ``goal_bearing``: a goal beacon's bearing (:attr:`SensePacket.goal_bearing`);
#: * ``objects``: each object's range and bearing within ``neighbour_range``
#:   (:attr:`SensePacket.objects`).
#:
#: Caging's robots know where the object is relative to them and which way the
#: goal lies (Pereira et al.: potential fields towards the object and the
#: goal); occlusion pushing's see the object and a goal beacon (Chen et al.: a
#: camera that tells whether the object hides the goal). Neither has a leader
#: with a map. Nothing else crosses the seam.
METHOD_PRIORS: Mapping[str, frozenset[str]] = {
    "eoh2022": frozenset({"leader_pose", "leader_map"}),
    "cyclic-shift": frozenset({"leader_pose", "leader_map"}),
    "caging": frozenset({"goal_bearing", "objects"}),
    "occlusion": frozenset({"goal_bearing", "objects"}),
}


class Neighbour(NamedTuple):
    """One range-and-bearing reading of another robot (like the e-puck range & bearing board).

    A named tuple, like pymunk's query results: immutable, and cheap enough to
    build dozens of per tick.
    """

    id: str
    """The other robot's id (``L``, ``P``, ``G1``...)."""
    distance: float
    """Centre-to-centre distance, m."""
    bearing: float
    """Direction of the other robot's centre in this robot's frame, rad, in (-pi, pi]."""


class ObjectSighting(NamedTuple):
    """One object seen by a method's object sensor (``METHOD_PRIORS``: ``objects``).

    Like :class:`Neighbour`, but of an object: a camera that picks out each
    object (colour-coded, as Chen et al.'s and most caging setups do). Its
    size is the robot's prior (``AgentConfig.object_radii``, by the id's
    number: ``O1`` is index 0)."""

    id: str
    """The object's id (``O1``, ``O2``...)."""
    distance: float
    """Centre-to-centre distance, m (the object's surface is ``radius`` nearer)."""
    bearing: float
    """Direction of the object's centre in this robot's frame, rad, in (-pi, pi]."""


class Message(NamedTuple):
    """One radio message received from a neighbour within ``comm_range``."""

    sender: str
    """Id of the robot that sent it."""
    payload: Payload
    """What the sender put in its outbox (one item of it)."""


@dataclass(frozen=True, slots=True)
class Pose:
    """A pose in the map frame: x, y in m, theta in rad (counter-clockwise from +x)."""

    x: float
    y: float
    theta: float


@dataclass(frozen=True, slots=True)
class SensePacket:
    """Everything one robot senses in one control period.

    Filled by the world server in simulation and by the hardware gateway on a
    real robot; the contract is the same for both.
    """

    tick: int
    """Control period index, starting at 0."""
    time: float
    """The injected clock: seconds since the run started (simulated or wall)."""
    ranges: tuple[float, ...]
    """Range ring: distance in m from the robot's surface to the first surface
    along each direction of ``RobotParams.sensor_angles`` (same order), capped
    at ``sensing_range``. A reading equal to ``sensing_range`` means nothing seen."""
    neighbours: tuple[Neighbour, ...]
    """Robots within ``neighbour_range`` (centre to centre), in id order."""
    heading: float
    """Compass heading in rad, counter-clockwise from map +x, in (-pi, pi]."""
    v: float
    """Odometry: forward speed, m/s."""
    omega: float
    """Odometry: turn rate, rad/s, counter-clockwise positive."""
    inbox: tuple[Message, ...]
    """What robots within ``comm_range`` sent last period, in sender-id order."""
    pose: Pose | None = None
    """Own pose in the map frame, from a localization system. Only the leader
    gets it (the paper's path-planning leader); ``None`` for everyone else."""
    goal_bearing: float | None = None
    """Bearing of the goal beacon (p_GOAL) in this robot's frame, rad, in
    (-pi, pi], seen from anywhere in the arena, through obstacles: a light or
    radio beacon at the goal. Only for methods whose paper assumes it
    (``METHOD_PRIORS``: caging, occlusion); ``None`` otherwise."""
    objects: tuple[ObjectSighting, ...] | None = None
    """Objects whose centre is within ``neighbour_range`` of this robot's
    centre, in id order (``()``: none in view). Only for methods whose paper
    assumes an object sensor (``METHOD_PRIORS``: caging, occlusion); ``None``
    (no such sensor) otherwise."""


@dataclass(frozen=True, slots=True)
class Command:
    """What a controller asks of its wheels this period."""

    v: float
    """Forward speed, m/s; the body clamps it to ``max_speed`` and ``max_accel``."""
    omega: float
    """Turn rate, rad/s; the body clamps it to ``max_turn_rate`` and ``max_turn_accel``."""


STOP = Command(0.0, 0.0)


@dataclass(frozen=True, slots=True)
class RobotParams:
    """The body and sensors of one robot. Defaults are the simulated robot of
    the paper's section VI (r = 10 cm); see ``world_server.scenario`` for where
    each value comes from."""

    radius: float
    """r, m."""
    max_speed: float
    """m/s."""
    max_turn_rate: float
    """rad/s."""
    max_accel: float
    """a_max of the bang-bang controller, m/s^2."""
    max_turn_accel: float
    """alpha_max of the bang-bang controller, rad/s^2."""
    sensing_range: float
    """s_max, m, measured from the robot's surface."""
    sensor_angles: tuple[float, ...]
    """Directions of the range sensors in the robot's frame, rad."""
    neighbour_range: float
    """Range-and-bearing range, centre to centre, m."""
    comm_range: float
    """Neighbour radio range, centre to centre, m."""
    margin: float
    """epsilon of eqs. (1) and (8), m."""
    range_noise: float = 0.0
    """Standard deviation of each range reading, m (0: exact). The sensor's own
    figure, as a robot's firmware has it from calibration: in simulation the
    scenario's ``faults.sensor_noise``. The controllers read a range within
    ``detect_sigmas`` (4) of these below ``sensing_range`` as nothing seen
    (``robot_agent.controllers._common.detected``)."""

    def sensor_index(self, angle: float) -> int:
        """Index of the range sensor whose direction is closest to ``angle`` (rad)."""
        best, best_err = 0, math.inf
        for i, a in enumerate(self.sensor_angles):
            err = abs(math.remainder(a - angle, math.tau))
            if err < best_err:
                best, best_err = i, err
        return best


@dataclass(frozen=True, slots=True)
class StaticMap:
    """The leader's prior: the known static map (section II-A, the path planner's input)."""

    size: tuple[float, float]
    """Arena width and height, m; walls on its border."""
    obstacles: tuple[tuple[tuple[float, float], ...], ...]
    """Convex polygons, counter-clockwise vertices, map frame, m."""
    goal: tuple[float, float]
    """p_GOAL, map frame, m."""
    goal_radius: float
    """delta of eq. (2), m."""


@dataclass(frozen=True, slots=True)
class TeamMember:
    """One entry of the prepared formation's roster (section II-A: roles are
    predefined). Says who is on the team, not where anybody is."""

    id: str
    role: str
    """``leader``, ``pusher`` or ``guider``."""
    row: int
    """1 (the leader's right) or 2 (its left) for guiders; 0 otherwise."""
    rank: int
    """Place in the row at t = 0, 0 at the head; 0 for leader and pusher."""


@dataclass(frozen=True, slots=True)
class AgentConfig:
    """What one robot's controller is given when it starts. Fixed for the run."""

    run: str
    """Run name; part of every key expression."""
    robot_id: str
    role: str
    dt: float
    """Control period, s."""
    robot: RobotParams
    team: tuple[TeamMember, ...]
    """The prepared formation's roster, in id order."""
    object_radii: tuple[float, ...]
    """Sizes of the objects, known in advance (section II-A), m."""
    static_map: StaticMap | None = None
    """Only the leader gets the map."""
    gains: Mapping[str, float] | None = None
    """Optional overrides of controller gains by name (see ``robot_agent.params``)."""
    method: str = DEFAULT_METHOD
    """The run's transport method (:data:`METHODS`): which controller every
    robot runs (``robot_agent.controllers.controller_for``)."""

    def member(self, robot_id: str) -> TeamMember:
        for m in self.team:
            if m.id == robot_id:
                return m
        raise KeyError(robot_id)


S = TypeVar("S")


class Controller(Protocol[S]):
    """A firmware-style controller: a pure step function over immutable state.

    ``step`` must not read clocks, globals or random state; everything it
    needs is in its arguments. The runtime calls it once per control period.
    """

    def initial_state(self, config: AgentConfig) -> S:
        """The state at t = 0."""
        ...

    def step(
        self, state: S, percept: SensePacket, config: AgentConfig
    ) -> tuple[S, Command, Sequence[Payload]]:
        """One control period: new state, wheel command, radio outbox."""
        ...

    def state_name(self, state: S) -> str:
        """The FSM state's name, for monitoring (``stop``, ``lining-up``, ...)."""
        ...

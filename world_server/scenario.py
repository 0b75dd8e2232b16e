"""Scenario files, format 1 (``shared/docs/scenario-format.md``), as frozen dataclasses.

:func:`load_scenario` reads a TOML file (or a built-in scenario by name),
validates it, resolves the prepared formation into initial poses and returns
a :class:`Scenario`. A bad file raises :class:`ScenarioError` with the file,
the field and the problem; the CLI turns that into exit status 2.

Defaults the format leaves to the project (``[robot]`` and the formation's
spacing) live in :data:`ROBOT_DEFAULTS` and :data:`ROW_SPACING_GAP`, with the
reason for each value.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from robot_agent.interfaces import RobotParams

FORMAT = 1

#: Defaults for ``[robot]``: the paper's simulated robot (section VI, r = 10 cm);
#: speeds and ranges are ours (the paper leaves them open), chosen as below.
ROBOT_DEFAULTS: dict[str, float | tuple[float, ...]] = {
    "radius": 0.10,  # paper, section VI-A
    "max_speed": 0.25,  # m/s; a mid-size differential-drive robot
    "max_turn_rate": 2.5,  # rad/s
    "max_accel": 0.5,  # m/s^2, a_max of eq. (7)
    "max_turn_accel": 5.0,  # rad/s^2, alpha_max of eq. (5)
    "sensing_range": 0.15,  # s_max from the surface; 1.5 r, an IR/ToF ring
    # every 15 deg: holds the +-30, +-60 (pi/3) and +-90 (pi/2) directions the FSMs read
    "sensor_angles_deg": tuple(float(a) for a in range(-165, 181, 15)),
    "neighbour_range": 1.0,  # m, centre to centre; a range & bearing board
    "comm_range": 0.6,  # m; reaches about two robots along a row, so orders hop
    "margin": 0.05,  # epsilon of eqs. (1), (8); gap smaller than any object
}

#: Gap between neighbouring guiders of a row at t = 0 is epsilon, so the
#: centre spacing is 2 r + epsilon: no object of radius > epsilon / 2 slips through.
ROW_SPACING_GAP = "margin"

#: Default object mass, kg (a paper cup or a light box) and robot mass, kg.
OBJECT_MASS_DEFAULT = 0.3
ROBOT_MASS = 2.0


class ScenarioError(Exception):
    """A scenario file that cannot be run. ``str()`` is the one-line user message."""

    def __init__(self, source: str, field_name: str, problem: str) -> None:
        super().__init__(f"{source}: {field_name}: {problem}")
        self.source = source
        self.field = field_name
        self.problem = problem


@dataclass(frozen=True, slots=True)
class RobotSpec:
    """One robot of the prepared formation, resolved to its pose at t = 0."""

    id: str
    """``L``, ``P``, ``G1``..``Gn``."""
    role: str
    """``leader``, ``pusher`` or ``guider``."""
    row: int
    """1 (leader's right) or 2 (its left) for guiders, 0 for leader and pusher."""
    rank: int
    """0 at the head of the row, increasing towards the tail; 0 for leader and pusher."""
    x: float
    y: float
    theta: float
    """Initial heading, rad (the formation heading)."""


@dataclass(frozen=True, slots=True)
class ObjectSpec:
    id: str
    """``O1``, ``O2``, ... in file order."""
    radius: float
    x: float
    y: float
    mass: float


@dataclass(frozen=True, slots=True)
class KillFault:
    robot: str
    at: float
    """Simulated time, s."""


@dataclass(frozen=True, slots=True)
class Faults:
    radio_loss: float = 0.0
    sensor_noise: float = 0.0
    kill: tuple[KillFault, ...] = ()


@dataclass(frozen=True, slots=True)
class Scenario:
    """A validated, resolved scenario."""

    name: str
    source: str
    """Where it came from: a path, or ``builtin:<name>``."""
    description: str
    seed: int
    max_time: float
    size: tuple[float, float]
    dt: float
    physics_substeps: int
    goal: tuple[float, float]
    goal_radius: float
    robot: RobotParams
    formation_leader: tuple[float, float]
    formation_heading: float
    guiders: int
    robots: tuple[RobotSpec, ...]
    """Leader first, then pusher, then guiders G1..Gn."""
    objects: tuple[ObjectSpec, ...]
    obstacles: tuple[tuple[tuple[float, float], ...], ...]
    """Convex polygons, counter-clockwise, boxes converted to vertices."""
    faults: Faults = field(default_factory=Faults)
    text: str = ""
    """The TOML text as loaded, for records."""

    def robot_ids(self) -> tuple[str, ...]:
        return tuple(r.id for r in self.robots)


def builtin_dir() -> Path:
    return Path(__file__).with_name("scenarios")


def builtin_names() -> list[str]:
    return sorted(p.stem for p in builtin_dir().glob("*.toml"))


def load_scenario(name_or_path: str) -> Scenario:
    """Load a built-in scenario by name, or a TOML file by path."""
    raise NotImplementedError  # written by the scenario loader change

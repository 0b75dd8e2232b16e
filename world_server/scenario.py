"""Scenario files, format 1 (``docs/scenarios.md``), as frozen dataclasses.

:func:`load_scenario` reads a TOML file (or a built-in scenario by name),
validates it, resolves the prepared formation into initial poses and returns
a :class:`Scenario`; :func:`load_scenario_text` does the same from a string,
and :func:`apply_overrides` sets dotted-path fields (``"formation.guiders"``)
in the parsed TOML before validation, for parameter sweeps. A bad file raises
:class:`ScenarioError` with the file, the field and the problem (the first
one found); the CLI turns that into one line and exit status 2.
``docs/scenarios.md`` lists the defaults and the rules the loader adds.

Defaults the format leaves to the project (``[robot]`` and the formation's
spacing) live in :data:`ROBOT_DEFAULTS` and :data:`ROW_SPACING_GAP`, with the
reason for each value. The optional fields the project adds to the format,
``formation.spacing`` and ``formation.heading_deg``, are read here too (see
``docs/scenarios.md``, the complete reference of the format).
"""

from __future__ import annotations

import copy
import difflib
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn, cast

from robot_agent.controllers import formation
from robot_agent.controllers.formation import Side
from robot_agent.interfaces import DEFAULT_METHOD, METHODS, RobotParams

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

#: By default the gap between neighbouring guiders of a row at t = 0 is epsilon,
#: so the centre spacing is 2 r + epsilon: no object of radius > epsilon / 2 slips
#: through. ``formation.spacing`` (optional, the project's addition) overrides
#: the centre spacing; its gap must then stay below the smallest object's diameter.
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
    overrides: tuple[tuple[str, object], ...] = ()
    """Dotted-path overrides applied on top of ``text`` before validation
    (see :func:`apply_overrides`), in the order given; ``()`` if none."""
    formation_spacing: float | None = None
    """``formation.spacing`` as given (centre spacing along a row at t = 0, m);
    without it, the spacing the loader derived because the default 2 r +
    epsilon leaves too little room for the objects (``_Builder.derive_spacing``),
    or ``None`` when the default holds; use :meth:`row_spacing` for the value
    in effect."""
    warnings: tuple[str, ...] = ()
    """Values that load but look like a mistake (a heading over 2 pi rad, likely
    degrees), one line each, ``<source>: <field>: <why>``; the CLI prints them."""
    method: str = DEFAULT_METHOD
    """The transport method every robot runs (the project's optional top-level
    ``method``, one of ``robot_agent.interfaces.METHODS``); ``eoh2022``, the
    paper's, when the file leaves it out."""

    def robot_ids(self) -> tuple[str, ...]:
        return tuple(r.id for r in self.robots)

    def row_spacing(self) -> float:
        """Centre spacing along a row at t = 0, m: ``formation.spacing`` or 2 r + epsilon."""
        return row_spacing(self.robot, self.formation_spacing)


def builtin_dir() -> Path:
    return Path(__file__).with_name("scenarios")


def builtin_names() -> list[str]:
    return sorted(p.stem for p in builtin_dir().glob("*.toml"))


def load_scenario(
    name_or_path: str, overrides: Mapping[str, object] | None = None
) -> Scenario:
    """Load a built-in scenario by name, or a TOML file by path.

    A name of a file ``world_server/scenarios/<name>.toml`` that is not also an
    existing path loads the built-in (``source = "builtin:<name>"``); anything
    else is a path (``source`` is the path as given). ``overrides`` maps dotted
    field paths to values set before validation (see :func:`apply_overrides`).
    """
    path = Path(name_or_path)
    names = builtin_names()
    if not path.exists() and name_or_path in names:
        source = f"builtin:{name_or_path}"
        path = builtin_dir() / f"{name_or_path}.toml"
    else:
        source = name_or_path
        if not path.exists():
            raise ScenarioError(
                source, "file",
                f"no such file, and not a built-in scenario (built-ins: {', '.join(names)})",
            )
        if path.is_dir():
            raise ScenarioError(source, "file", "is a directory, not a scenario file")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(source, "toml", f"not UTF-8 text ({exc.reason})") from None
    except OSError as exc:
        raise ScenarioError(source, "file", f"cannot read it: {exc.strerror}") from None
    return load_scenario_text(text, source, overrides)


def load_scenario_text(
    text: str, source: str, overrides: Mapping[str, object] | None = None
) -> Scenario:
    """Parse, override, validate and resolve a scenario given as TOML text.

    ``source`` names it in error messages and in :attr:`Scenario.source`.
    """
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise ScenarioError(source, "toml", "arrays or tables nested too deeply") from None
    except tomllib.TOMLDecodeError as exc:
        message = str(exc)
        if message.endswith("(at end of document)"):
            # tomllib gives no position at the end; say where the end is.
            line = text.count("\n") + 1
            column = len(text) - text.rfind("\n")
            message = message[: -1] + f", line {line}, column {column})"
        raise ScenarioError(source, "toml", message) from None
    items: tuple[tuple[str, object], ...] = ()
    if overrides:
        data = apply_overrides(data, dict(overrides), source=source)
        items = tuple(overrides.items())
    return _Builder(source).build(data, text, items)


# ---------------------------------------------------------------------------
# Overrides

_PATH_SEGMENT = re.compile(r"([A-Za-z0-9_-]+)((?:\[\d+\])*)")


def _parse_field_path(path: str, source: str) -> list[str | int]:
    parts: list[str | int] = []
    for segment in path.split("."):
        m = _PATH_SEGMENT.fullmatch(segment)
        if m is None:
            raise ScenarioError(
                source, path,
                "not a field path (write it like 'formation.guiders' or 'obstacles[0].box.center')",
            )
        parts.append(m.group(1))
        parts.extend(int(i) for i in re.findall(r"\d+", m.group(2)))
    return parts


def _plain(value: object) -> object:
    """Tuples become lists, as TOML arrays parse, so overrides validate like file values."""
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


def apply_overrides(
    data: dict[str, Any], overrides: Mapping[str, object], *, source: str = "overrides"
) -> dict[str, Any]:
    """Return a copy of the parsed TOML ``data`` with dotted-path values set.

    A path is keys joined by ``.``, each optionally indexed: ``"formation.guiders"``,
    ``"obstacles[0].box.center"``, ``"faults.kill[0].at"``. Missing tables are
    created; an index equal to an array's length appends a new entry. Values are
    not checked here: the result is validated like a file. Tuples become lists.
    A path that cannot be followed raises :class:`ScenarioError` naming it.
    """
    out = copy.deepcopy(data)
    for path, value in overrides.items():
        parts = _parse_field_path(path, source)
        node: Any = out
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            parent = _format_parts(parts[:i])
            fresh: Any = None if last else ([] if isinstance(parts[i + 1], int) else {})
            if isinstance(part, str):
                if not isinstance(node, dict):
                    raise ScenarioError(
                        source, path, f"{parent} is not a table (it is {_describe(node)})"
                    )
                if last:
                    node[part] = _plain(value)
                else:
                    node = node.setdefault(part, fresh)
            else:
                if not isinstance(node, list):
                    raise ScenarioError(
                        source, path, f"{parent} is not an array (it is {_describe(node)})"
                    )
                if part > len(node):
                    raise ScenarioError(
                        source, path,
                        f"index {part} is past the end of {parent} ({len(node)} entries)",
                    )
                if part == len(node):
                    node.append(fresh)
                if last:
                    node[part] = _plain(value)
                else:
                    node = node[part]
    return out


def _format_parts(parts: Sequence[str | int]) -> str:
    text = ""
    for part in parts:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else part
    return text


# ---------------------------------------------------------------------------
# Validation

_MISSING: Any = object()
_NAME = re.compile(r"[a-z0-9-]+")
_TOP_KEYS = (
    "format", "name", "description", "seed", "max_time", "method",
    "world", "goal", "robot", "formation", "objects", "obstacles", "faults",
)
_WORLD_KEYS = ("size", "dt", "physics_substeps")
_GOAL_KEYS = ("position", "radius")
_FORMATION_KEYS = ("leader", "heading", "heading_deg", "guiders", "spacing")
#: A heading in radians beyond this (2 pi) is most likely degrees written by mistake.
HEADING_WARN_RAD = 2 * math.pi
_OBJECT_KEYS = ("radius", "position", "mass")
_OBSTACLE_KEYS = ("vertices", "box")
_BOX_KEYS = ("center", "size", "angle_deg")
_FAULT_KEYS = ("radio_loss", "sensor_noise", "kill")
_KILL_KEYS = ("robot", "at")
#: Defaults the format page gives for ``[world]``.
WORLD_DEFAULTS = {"dt": 0.05, "physics_substeps": 10}
#: The physical range of every numeric field, inclusive unless marked open,
#: keyed by its path with array indices as ``[]``. A value outside is refused
#: with the usual one line: the bounds are far beyond any robot, arena or run
#: this project models, and far inside what the arithmetic survives (an object
#: of 1e308 kg, a speed of 1e308 m/s or a range of 1e308 m turn poses and
#: readings into NaN or overflow; 1e9 physics substeps hang inside one tick).
LIMITS: dict[str, tuple[float, float, str]] = {
    # path: (low, high, why); a low of 0.0 for a "positive" field stays open (> 0)
    "max_time": (0.0, 1e6, "s; 11.6 simulated days"),
    "seed": (0, 2**63 - 1, "a 64-bit TOML integer"),
    "world.size": (0.0, 1000.0, "m; a hall, not a continent"),
    "world.dt": (1e-4, 1.0, "s; 0.1 ms to 1 s control periods"),
    "world.physics_substeps": (1, 1000, "steps per tick; 1000 is 100x the default"),
    "goal.radius": (0.0, 1000.0, "m"),
    "robot.radius": (1e-3, 5.0, "m; 1 mm to 5 m robots"),
    "robot.max_speed": (0.0, 10.0, "m/s"),
    "robot.max_turn_rate": (0.0, 100.0, "rad/s"),
    "robot.max_accel": (0.0, 100.0, "m/s^2; 10 g"),
    "robot.max_turn_accel": (0.0, 1000.0, "rad/s^2"),
    "robot.sensing_range": (0.0, 100.0, "m from the surface"),
    "robot.sensor_angles_deg[]": (-360.0, 360.0, "deg"),
    "robot.neighbour_range": (0.0, 1000.0, "m"),
    "robot.comm_range": (0.0, 1000.0, "m"),
    "robot.margin": (0.0, 5.0, "m"),
    "formation.heading": (-1000.0, 1000.0, "rad"),
    "formation.guiders": (2, 500, "robots; one process each"),
    "objects[].radius": (0.0, 100.0, "m"),
    "objects[].mass": (1e-3, 1e4, "kg; a gram to ten tonnes"),
    "obstacles[].box.size": (0.0, 1000.0, "m"),
    "obstacles[].box.angle_deg": (-360.0, 360.0, "deg"),
    "faults.sensor_noise": (0.0, 1.0, "m"),
    "faults.kill[].at": (0.0, 1e6, "s"),
}
#: At most this many range sensors (one a degree): each reading travels in every
#: sense packet, which must stay far below the 1 MB packet limit.
MAX_SENSOR_ANGLES = 360
#: At most this many ticks (``max_time / dt``): 10^8 ticks is a month of
#: lockstep at this project's pace; more is a typo, not a run.
MAX_TICKS = 10**8
_INDEX = re.compile(r"\[\d+\]")
#: Slack for obstacle vertices on the arena border: a rotated box computed
#: with cos/sin may land 1e-17 m outside a wall it was meant to touch.
_BORDER_TOLERANCE = 1e-9


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def unknown_field(
    table: Mapping[str, object], path: str, known: Sequence[str]
) -> tuple[str, str] | None:
    """The first key of ``table`` (at ``path``) not in ``known``, as the field to name
    and the problem to say (``unknown field; did you mean '...'? (known here: ...)``),
    or None if every key is known. The scenario and battery loaders both check so."""
    for key in table:
        if key not in known:
            close = difflib.get_close_matches(key, known, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            return _join(path, key), f"unknown field{hint} (known here: {', '.join(known)})"
    return None


def _describe(value: object) -> str:
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, int):
        return f"integer {value}"
    if isinstance(value, float):
        return f"float {value!r}"
    if isinstance(value, str):
        return f"string {value!r}"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return f"a {type(value).__name__}"


def _pt(p: Sequence[float]) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f})"


class _Builder:
    """Validates parsed TOML and resolves it; raises on the first problem."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.warnings: list[str] = []

    def fail(self, path: str, problem: str) -> NoReturn:
        if self.warnings:
            # A degree-looking heading often makes the formation fail a later check:
            # say so there, or the warning would never be seen.
            problem += " (note: " + "; ".join(w.split(": ", 1)[1] for w in self.warnings) + ")"
        raise ScenarioError(self.source, path, problem)

    # -- typed readers -----------------------------------------------------

    def keys(self, table: Mapping[str, object], path: str, known: Sequence[str]) -> None:
        unknown = unknown_field(table, path, known)
        if unknown is not None:
            self.fail(*unknown)

    def get(
        self, table: Mapping[str, object], path: str, key: str, required: bool,
        what: str = "field",
    ) -> Any:
        if key in table:
            return table[key]
        if required:
            where = f"in [{path}]" if path else "at the top level"
            self.fail(_join(path, key), f"missing required {what} ({where})")
        return _MISSING

    def table(
        self, parent: Mapping[str, object], path: str, key: str, required: bool
    ) -> dict[str, Any] | None:
        value = self.get(parent, path, key, required, f"table [{_join(path, key)}]")
        if value is _MISSING:
            return None
        if not isinstance(value, dict):
            self.fail(_join(path, key), f"expected a table, got {_describe(value)}")
        return value

    def tables(self, parent: Mapping[str, object], key: str) -> list[dict[str, Any]]:
        value = self.get(parent, "", key, False)
        if value is _MISSING:
            return []
        if not isinstance(value, list):
            self.fail(key, f"expected an array of tables ([[{key}]]), got {_describe(value)}")
        for i, item in enumerate(value):
            if not isinstance(item, dict):
                self.fail(f"{key}[{i}]", f"expected a table, got {_describe(item)}")
        return value

    def within(self, value: object, path: str) -> None:
        """Refuse a number (or a pair's numbers) outside the :data:`LIMITS` range of ``path``.

        Values of the wrong type pass: the typed readers refuse those."""
        limit = LIMITS.get(_INDEX.sub("[]", path))
        if limit is None:
            return
        lo, hi, why = limit
        for v in value if isinstance(value, list) else [value]:
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                continue
            if not lo <= v <= hi:
                low = f"> {lo:g}" if lo == 0.0 and isinstance(lo, float) else f">= {lo:g}"
                self.fail(path, f"must be {low} and <= {hi:g} ({why}), got {v:g}")

    def number(self, value: object, path: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(path, f"expected a number, got {_describe(value)}")
        if not math.isfinite(value):
            self.fail(path, f"must be a finite number, got {value}")
        return float(value)

    def integer(self, value: object, path: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(path, f"expected an integer, got {_describe(value)}")
        return value

    def positive(self, value: object, path: str) -> float:
        x = self.number(value, path)
        if x <= 0:
            self.fail(path, f"must be > 0, got {x:g}")
        return x

    def non_negative(self, value: object, path: str) -> float:
        x = self.number(value, path)
        if x < 0:
            self.fail(path, f"must be >= 0, got {x:g}")
        return x

    def pair(self, value: object, path: str) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) != 2:
            got = f"an array of {len(value)}" if isinstance(value, list) else _describe(value)
            self.fail(path, f"expected [x, y], an array of 2 numbers, got {got}")
        for v in value:
            if isinstance(v, bool) or not isinstance(v, int | float):
                self.fail(path, f"expected [x, y], an array of 2 numbers, got {_describe(v)} in it")
            if not math.isfinite(v):
                self.fail(path, f"must hold finite numbers, got {v}")
        return float(value[0]), float(value[1])

    def field(
        self, table: Mapping[str, object], path: str, key: str,
        kind: str, default: object = _MISSING,
    ) -> Any:
        """Read ``table[key]`` as ``kind`` (number, positive, int, str, pair),
        within its :data:`LIMITS` range if it has one."""
        value = self.get(table, path, key, default is _MISSING)
        if value is _MISSING:
            return default
        where = _join(path, key)
        out: Any
        if kind == "number":
            out = self.number(value, where)
        elif kind == "positive":
            out = self.positive(value, where)
        elif kind == "non_negative":
            out = self.non_negative(value, where)
        elif kind == "int":
            out = self.integer(value, where)
        elif kind == "pair":
            out = self.pair(value, where)
        elif kind == "str":
            if not isinstance(value, str):
                self.fail(where, f"expected a string, got {_describe(value)}")
            return value
        else:
            raise ValueError(kind)  # pragma: no cover - programming error
        self.within(value, where)
        return out

    # -- the file ----------------------------------------------------------

    def build(
        self, data: dict[str, Any], text: str, overrides: tuple[tuple[str, object], ...]
    ) -> Scenario:
        fmt = self.field(data, "", "format", "int")
        if fmt != FORMAT:
            self.fail("format", f"unsupported format {fmt}; this project reads format {FORMAT}")
        self.keys(data, "", _TOP_KEYS)
        name, description, seed, max_time = self.header(data)
        method = self.method(data)
        size, dt, substeps = self.world(data, max_time)
        goal_pos, goal_radius = self.goal(data, size)
        params = self.robot(self.table(data, "", "robot", False) or {})
        leader, heading, guiders, spacing = self.formation(data, params, size)
        robots = resolve_formation(leader, heading, guiders, params, spacing)
        ids = tuple(r.id for r in robots)
        objects_in = self.objects_in(data)
        obstacles, obstacle_keys = self.obstacles(data, size)
        faults = self.faults(self.table(data, "", "faults", False) or {}, ids)

        # -- geometry at t = 0 ---------------------------------------------
        self.check_robots(robots, params, size, guiders)
        objects = self.place_objects(
            objects_in, robots, params, leader, heading, guiders, size, spacing
        )
        self.check_obstacles_clear(obstacles, obstacle_keys, robots, objects, params.radius)

        return Scenario(
            name=name,
            source=self.source,
            description=description,
            seed=seed,
            max_time=max_time,
            size=size,
            dt=dt,
            physics_substeps=substeps,
            goal=goal_pos,
            goal_radius=goal_radius,
            robot=params,
            formation_leader=leader,
            formation_heading=heading,
            guiders=guiders,
            robots=robots,
            objects=objects,
            obstacles=tuple(obstacles),
            faults=faults,
            text=text,
            overrides=overrides,
            formation_spacing=spacing,
            warnings=tuple(self.warnings),
            method=method,
        )

    def header(self, data: Mapping[str, object]) -> tuple[str, str, int, float]:
        """The top level's ``name``, ``description``, ``seed`` and ``max_time``."""
        name = self.field(data, "", "name", "str")
        if not _NAME.fullmatch(name):
            self.fail(
                "name", f"must match [a-z0-9-]+ (lower-case letters, digits, '-'), got {name!r}"
            )
        description = self.field(data, "", "description", "str", "")
        if "\n" in description or "\r" in description:
            self.fail("description", "must be one line")
        seed = self.field(data, "", "seed", "int", 0)
        if seed < 0:
            self.fail("seed", f"must be >= 0 (it seeds numpy's generator), got {seed}")
        max_time = self.field(data, "", "max_time", "positive")
        return name, description, seed, max_time

    def world(
        self, data: Mapping[str, object], max_time: float
    ) -> tuple[tuple[float, float], float, int]:
        """``[world]``: the arena's size, dt (at most :data:`MAX_TICKS` of them in
        ``max_time``) and the physics substeps."""
        world = self.table(data, "", "world", True) or {}
        self.keys(world, "world", _WORLD_KEYS)
        size = self.field(world, "world", "size", "pair")
        if size[0] <= 0 or size[1] <= 0:
            self.fail("world.size", f"width and height must be > 0, got {list(size)}")
        dt = self.field(world, "world", "dt", "positive", WORLD_DEFAULTS["dt"])
        if max_time / dt > MAX_TICKS:
            self.fail(
                "max_time",
                f"{max_time:g} s at dt = {dt:g} s is {max_time / dt:.3g} ticks, more than "
                f"{MAX_TICKS:.0e}; shorten max_time or lengthen world.dt",
            )
        substeps = self.field(
            world, "world", "physics_substeps", "int", WORLD_DEFAULTS["physics_substeps"]
        )
        if substeps < 1:
            self.fail("world.physics_substeps", f"must be >= 1, got {substeps}")
        return size, dt, substeps

    def goal(
        self, data: Mapping[str, object], size: tuple[float, float]
    ) -> tuple[tuple[float, float], float]:
        """``[goal]``: its position, inside the arena, and its radius."""
        goal = self.table(data, "", "goal", True) or {}
        self.keys(goal, "goal", _GOAL_KEYS)
        goal_pos = self.field(goal, "goal", "position", "pair")
        if not (0 <= goal_pos[0] <= size[0] and 0 <= goal_pos[1] <= size[1]):
            self.fail(
                "goal.position",
                f"{_pt(goal_pos)} lies outside the {size[0]:g} x {size[1]:g} m arena",
            )
        goal_radius = self.field(goal, "goal", "radius", "positive")
        return goal_pos, goal_radius

    def formation(
        self, data: dict[str, Any], params: RobotParams, size: tuple[float, float]
    ) -> tuple[tuple[float, float], float, int, float | None]:
        """``[formation]``: the leader's position, the heading, the number of guiders
        and the row spacing (given, derived, or None for the default), rows that fit
        in the arena."""
        formation = self.table(data, "", "formation", True) or {}
        self.keys(formation, "formation", _FORMATION_KEYS)
        leader = self.field(formation, "formation", "leader", "pair")
        heading = self.heading(formation)
        guiders = self.field(formation, "formation", "guiders", "int")
        if guiders < 2:
            self.fail("formation.guiders", f"must be an even integer >= 2, got {guiders}")
        if guiders % 2:
            self.fail(
                "formation.guiders",
                f"must be even (two rows of equal length), got {guiders}; "
                f"use {guiders - 1} or {guiders + 1}",
            )
        spacing = self.field(formation, "formation", "spacing", "number", None)
        if spacing is not None and spacing <= 2 * params.radius:
            self.fail(
                "formation.spacing",
                f"must be > 2 r = {2 * params.radius:g} m (robot.radius = {params.radius:g} m), "
                f"or neighbouring guiders of a row overlap; got {spacing:g}",
            )
        if spacing is None:
            spacing = self.derive_spacing(data, params, guiders)
        length = pusher_offset(guiders, params, spacing)
        if length > math.hypot(*size):
            self.fail(
                "formation.guiders",
                f"rows of {guiders // 2} robots at {row_spacing(params, spacing):g} m spacing "
                f"are {length:g} m long, longer than the arena",
            )
        return leader, heading, guiders, spacing

    def objects_in(
        self, data: Mapping[str, object]
    ) -> list[tuple[float, tuple[float, float] | None, float]]:
        """Each ``[[objects]]`` table (at least one): radius, position if given, mass."""
        raw_objects = self.tables(data, "objects")
        if not raw_objects:
            self.fail("objects", "at least one [[objects]] table is required")
        objects_in: list[tuple[float, tuple[float, float] | None, float]] = []
        for i, obj in enumerate(raw_objects):
            path = f"objects[{i}]"
            self.keys(obj, path, _OBJECT_KEYS)
            radius = self.field(obj, path, "radius", "positive")
            position = self.field(obj, path, "position", "pair", None)
            mass = self.field(obj, path, "mass", "positive", OBJECT_MASS_DEFAULT)
            objects_in.append((radius, position, mass))
        return objects_in

    def obstacles(
        self, data: Mapping[str, object], size: tuple[float, float]
    ) -> tuple[list[tuple[tuple[float, float], ...]], list[str]]:
        """Each ``[[obstacles]]`` table as a polygon, and the key it was given by."""
        obstacles: list[tuple[tuple[float, float], ...]] = []
        obstacle_keys: list[str] = []
        for i, obs in enumerate(self.tables(data, "obstacles")):
            poly, key = self.obstacle(obs, f"obstacles[{i}]", size)
            obstacles.append(poly)
            obstacle_keys.append(key)
        return obstacles, obstacle_keys

    def check_obstacles_clear(
        self,
        obstacles: Sequence[tuple[tuple[float, float], ...]],
        obstacle_keys: Sequence[str],
        robots: Sequence[RobotSpec],
        objects: Sequence[ObjectSpec],
        robot_radius: float,
    ) -> None:
        """Refuse an obstacle that overlaps a robot or an object at t = 0."""
        for i, poly in enumerate(obstacles):
            where = f"obstacles[{i}].{obstacle_keys[i]}"
            for rb in robots:
                if circle_hits_polygon((rb.x, rb.y), robot_radius, poly):
                    self.fail(
                        where,
                        f"overlaps robot {rb.id} at t = 0 (robot at {_pt((rb.x, rb.y))}, "
                        f"r = {robot_radius:g} m); move the obstacle or the formation",
                    )
            for ob in objects:
                if circle_hits_polygon((ob.x, ob.y), ob.radius, poly):
                    self.fail(
                        where,
                        f"overlaps object {ob.id} at t = 0 (object at {_pt((ob.x, ob.y))}, "
                        f"r = {ob.radius:g} m); move the obstacle or the object",
                    )

    def method(self, data: Mapping[str, object]) -> str:
        """The project's optional ``method`` (default the paper's, ``eoh2022``)."""
        method = self.field(data, "", "method", "str", DEFAULT_METHOD)
        if method not in METHODS:
            close = difflib.get_close_matches(method, METHODS, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            self.fail("method", f"unknown method {method!r}{hint} "
                                f"(allowed: {', '.join(METHODS)})")
        return str(method)

    def heading(self, formation: Mapping[str, object]) -> float:
        """``formation.heading`` (rad) or the project's ``formation.heading_deg``, in rad."""
        if "heading_deg" in formation:
            if "heading" in formation:
                self.fail("formation.heading_deg",
                          "give heading (radians) or heading_deg (degrees), not both")
            return math.radians(self.field(formation, "formation", "heading_deg", "number"))
        heading: float = self.field(formation, "formation", "heading", "number")
        if abs(heading) > HEADING_WARN_RAD:
            self.warnings.append(
                f"{self.source}: formation.heading: {heading:g} rad is more than 2 pi; "
                f"heading is in radians (for degrees write heading_deg = {heading:g})")
        return heading

    def robot(self, table: dict[str, Any]) -> RobotParams:
        self.keys(table, "robot", tuple(ROBOT_DEFAULTS))
        values: dict[str, float] = {}
        for key, default in ROBOT_DEFAULTS.items():
            if key == "sensor_angles_deg":
                continue
            values[key] = self.field(table, "robot", key, "positive", default)
        angles = cast(tuple[float, ...], ROBOT_DEFAULTS["sensor_angles_deg"])
        if "sensor_angles_deg" in table:
            raw = table["sensor_angles_deg"]
            where = "robot.sensor_angles_deg"
            if not isinstance(raw, list):
                self.fail(where, f"expected an array of numbers, got {_describe(raw)}")
            if not raw:
                self.fail(where, "must list at least one sensor direction")
            if len(raw) > MAX_SENSOR_ANGLES:
                self.fail(where, f"at most {MAX_SENSOR_ANGLES} sensor directions (one a "
                                 f"degree), got {len(raw)}")
            angles = tuple(self.number(a, f"{where}[{i}]") for i, a in enumerate(raw))
            for i, a in enumerate(raw):
                self.within(a, f"{where}[{i}]")
        return RobotParams(
            radius=values["radius"],
            max_speed=values["max_speed"],
            max_turn_rate=values["max_turn_rate"],
            max_accel=values["max_accel"],
            max_turn_accel=values["max_turn_accel"],
            sensing_range=values["sensing_range"],
            sensor_angles=tuple(math.radians(a) for a in angles),
            neighbour_range=values["neighbour_range"],
            comm_range=values["comm_range"],
            margin=values["margin"],
        )

    def obstacle(
        self, obs: dict[str, Any], path: str, size: tuple[float, float]
    ) -> tuple[tuple[tuple[float, float], ...], str]:
        self.keys(obs, path, _OBSTACLE_KEYS)
        if ("vertices" in obs) == ("box" in obs):
            self.fail(path, "give exactly one of 'vertices' or 'box'")
        if "box" in obs:
            key = "box"
            where = f"{path}.box"
            box = self.table(obs, path, "box", True) or {}
            self.keys(box, where, _BOX_KEYS)
            center = self.field(box, where, "center", "pair")
            w, h = self.field(box, where, "size", "pair")
            if w <= 0 or h <= 0:
                self.fail(f"{where}.size", f"width and height must be > 0, got {[w, h]}")
            angle = math.radians(self.field(box, where, "angle_deg", "number", 0.0))
            poly = box_vertices(center, (w, h), angle)
        else:
            key = "vertices"
            where = f"{path}.vertices"
            raw = obs["vertices"]
            if not isinstance(raw, list):
                self.fail(where, f"expected an array of [x, y] pairs, got {_describe(raw)}")
            if len(raw) < 3:
                self.fail(where, f"a polygon needs at least 3 vertices, got {len(raw)}")
            poly = tuple(self.pair(v, f"{where}[{j}]") for j, v in enumerate(raw))
            problem = polygon_problem(poly)
            if problem:
                self.fail(where, problem)
        for v in poly:
            t = _BORDER_TOLERANCE
            if not (-t <= v[0] <= size[0] + t and -t <= v[1] <= size[1] + t):
                self.fail(
                    where,
                    f"vertex {_pt(v)} lies outside the {size[0]:g} x {size[1]:g} m arena",
                )
        return poly, key

    def faults(self, table: dict[str, Any], ids: tuple[str, ...]) -> Faults:
        self.keys(table, "faults", _FAULT_KEYS)
        loss = self.field(table, "faults", "radio_loss", "number", 0.0)
        if not 0 <= loss < 1:
            self.fail("faults.radio_loss", f"must be in [0, 1) (a probability), got {loss:g}")
        noise = self.field(table, "faults", "sensor_noise", "non_negative", 0.0)
        kills: list[KillFault] = []
        raw = self.get(table, "faults", "kill", False)
        if raw is not _MISSING:
            if not isinstance(raw, list):
                self.fail("faults.kill", f"expected an array of tables, got {_describe(raw)}")
            seen: dict[str, int] = {}
            for i, entry in enumerate(raw):
                path = f"faults.kill[{i}]"
                if not isinstance(entry, dict):
                    self.fail(
                        path, f"expected a table {{robot = ..., at = ...}}, got {_describe(entry)}"
                    )
                self.keys(entry, path, _KILL_KEYS)
                robot = self.field(entry, path, "robot", "str")
                if robot not in ids:
                    self.fail(
                        f"{path}.robot",
                        f"no robot {robot!r} in this formation (ids: L, P, G1..G{len(ids) - 2})",
                    )
                if robot in seen:
                    self.fail(
                        f"{path}.robot", f"{robot} is already killed by faults.kill[{seen[robot]}]"
                    )
                seen[robot] = i
                at = self.field(entry, path, "at", "non_negative")
                kills.append(KillFault(robot=robot, at=at))
        return Faults(radio_loss=loss, sensor_noise=noise, kill=tuple(kills))

    def check_robots(
        self, robots: tuple[RobotSpec, ...], params: RobotParams,
        size: tuple[float, float], guiders: int,
    ) -> None:
        r = params.radius
        for rb in robots:
            if not (r <= rb.x <= size[0] - r and r <= rb.y <= size[1] - r):
                self.fail(
                    "formation.leader",
                    f"robot {rb.id} would stand at {_pt((rb.x, rb.y))}, not inside the "
                    f"{size[0]:g} x {size[1]:g} m arena (r = {r:g} m); move the leader "
                    "or change the heading or the guider count",
                )
        for i, a in enumerate(robots):
            for b in robots[i + 1:]:
                if math.hypot(a.x - b.x, a.y - b.y) < 2 * r:
                    self.fail(
                        "formation.guiders",
                        f"robots {a.id} and {b.id} overlap at t = 0 with {guiders} guiders; "
                        "use more guiders",
                    )

    def derive_spacing(
        self, data: Mapping[str, object], params: RobotParams, guiders: int
    ) -> float | None:
        """The row spacing the objects need when ``formation.spacing`` is absent
        and the default 2 r + epsilon puts the pusher too close behind the
        leader for the chain of objects placed by default (eq. (1)): the
        shortest spacing, rounded up to the millimetre, that makes room for
        them. ``None`` when the default holds (or the objects are malformed:
        their own checks report that). Refuses a team that no spacing can
        hold: one whose gaps at that spacing would let the smallest object
        slip out of the row, or whose rows are one robot long."""
        raw = data.get("objects")
        if not isinstance(raw, list) or not raw or not all(isinstance(o, dict) for o in raw):
            return None
        radii = [o.get("radius") for o in raw]
        if not all(type(v) in (int, float) and 0 < v < math.inf for v in radii):
            return None
        rad = [float(cast(float, v)) for v in radii]
        defaults = [i for i, o in enumerate(raw) if "position" not in o]
        if not defaults:
            return None
        r, eps = params.radius, params.margin
        last = max(defaults)
        need = chain_offsets(rad, r, eps)[last] + rad[last] + eps / 2 + r
        if need <= pusher_offset(guiders, params, None):
            return None
        k = min(range(len(rad)), key=lambda j: rad[j])

        def needed(n: int) -> float:
            return math.ceil(need / (n // 2 - 1) * 1000.0 - 1e-6) / 1000.0

        if guiders // 2 < 2 or needed(guiders) - 2 * r >= 2 * rad[k]:
            n = max(guiders + 2, 4)
            while needed(n) - 2 * r >= 2 * rad[k]:
                n += 2
            why = ("rows of one robot put the pusher beside the leader" if guiders // 2 < 2
                   else f"the spacing would be {needed(guiders):g} m, whose gaps "
                        f"({needed(guiders) - 2 * r:.3f} m) the smallest object (O{k + 1}, "
                        f"{2 * rad[k]:g} m wide) slips through")
            self.fail(
                "formation.guiders",
                f"no row spacing holds the objects with {guiders} guiders: the chain "
                f"O1..O{last + 1} of eq. (1) and the pusher need {need:.3f} m behind the "
                f"leader, and {why}; use at least {n} guiders",
            )
        return needed(guiders)

    def place_objects(
        self,
        objects_in: list[tuple[float, tuple[float, float] | None, float]],
        robots: tuple[RobotSpec, ...],
        params: RobotParams,
        leader: tuple[float, float],
        heading: float,
        guiders: int,
        size: tuple[float, float],
        spacing: float | None = None,
    ) -> tuple[ObjectSpec, ...]:
        r, eps = params.radius, params.margin
        width = corridor_width(params)
        for i, (radius, _, _) in enumerate(objects_in):
            if 2 * radius > width:
                self.fail(
                    f"objects[{i}].radius",
                    f"an object {2 * radius:g} m wide does not fit the corridor between the "
                    f"rows (inner width 2(2r + eps) - 2r = {width:g} m)",
                )
            if 2 * radius <= eps:
                between = (
                    "the guiders of a row" if spacing is None
                    else "the leader and the rows' heads (eq. (8))"
                )
                self.fail(
                    f"objects[{i}].radius",
                    f"an object {2 * radius:g} m wide slips through the {eps:g} m gaps "
                    f"(robot.margin) between {between}",
                )
        radii = [o[0] for o in objects_in]
        if spacing is not None:
            gap = spacing - 2 * r
            k = min(range(len(radii)), key=lambda j: radii[j])
            if gap >= 2 * radii[k]:
                self.fail(
                    "formation.spacing",
                    f"{spacing:g} m leaves gaps of {gap:g} m (spacing - 2r) between the "
                    f"guiders of a row, not smaller than the smallest object (O{k + 1}, "
                    f"{2 * radii[k]:g} m wide), which would slip through; use a spacing "
                    f"below {2 * r + 2 * radii[k]:g} m",
                )
        behind = chain_offsets(radii, r, eps)
        defaults = [i for i, o in enumerate(objects_in) if o[1] is None]
        if defaults:
            last = max(defaults)
            need = behind[last] + radii[last] + eps / 2 + r
            have = pusher_offset(guiders, params, spacing)
            if need > have:
                n = guiders
                while pusher_offset(n, params, spacing) < need:
                    n += 2
                self.fail(
                    "formation.guiders",
                    f"{guiders} guiders are too few for the objects: the chain O1..O{last + 1} "
                    f"of eq. (1) and the pusher need {need:.3f} m behind the leader, but the "
                    f"pusher stands {have:.3f} m behind it; use at least {n} guiders",
                )
        cx, cy = math.cos(heading), math.sin(heading)
        objects: list[ObjectSpec] = []
        for i, (radius, position, mass) in enumerate(objects_in):
            where = f"objects[{i}].position" if position is not None else f"objects[{i}]"
            if position is None:
                position = (leader[0] - behind[i] * cx, leader[1] - behind[i] * cy)
            x, y = position
            if not (radius <= x <= size[0] - radius and radius <= y <= size[1] - radius):
                self.fail(
                    where,
                    f"O{i + 1} at {_pt(position)} (r = {radius:g} m) is not inside the "
                    f"{size[0]:g} x {size[1]:g} m arena",
                )
            for rb in robots:
                if math.hypot(x - rb.x, y - rb.y) < radius + r:
                    self.fail(where, f"O{i + 1} at {_pt(position)} overlaps robot {rb.id} at t = 0")
            for ob in objects:
                if math.hypot(x - ob.x, y - ob.y) < radius + ob.radius:
                    self.fail(where, f"O{i + 1} at {_pt(position)} overlaps {ob.id} at t = 0")
            objects.append(ObjectSpec(id=f"O{i + 1}", radius=radius, x=x, y=y, mass=mass))
        return tuple(objects)


# ---------------------------------------------------------------------------
# Geometry (pure functions, also useful to the world server and tests)


def head_offset(params: RobotParams) -> float:
    """Distance from the leader sideways to each row's head: 2 r + epsilon (eq. (8))."""
    return formation.head_offset(params.radius, params.margin)


def row_spacing(params: RobotParams, spacing: float | None = None) -> float:
    """Centre spacing along a row at t = 0, m: ``spacing`` (``formation.spacing``)
    if given, else 2 r + epsilon, the head offset of eq. (8)."""
    return formation.row_spacing(params.radius, params.margin, spacing)


def corridor_width(params: RobotParams) -> float:
    """Free width between the rows' inner surfaces, m: 2 (2 r + epsilon) - 2 r.

    Set by the heads' offset of eq. (8), so ``formation.spacing`` does not change it.
    """
    return formation.corridor_width(params.radius, params.margin)


def pusher_offset(
    guiders: int, params: RobotParams, spacing: float | None = None
) -> float:
    """Distance from the leader back to the pusher along the axis, m: (n/2 - 1) s,
    with s = :func:`row_spacing` (``spacing`` or 2 r + epsilon)."""
    return formation.pusher_offset(guiders, params.radius, params.margin, spacing)


def chain_offsets(radii: Sequence[float], r: float, eps: float) -> list[float]:
    """Distance behind the leader of each object's default centre (eq. (1) with eps / 2 gaps)."""
    return formation.chain_offsets(radii, r, eps)


def resolve_formation(
    leader: tuple[float, float], heading: float, guiders: int, params: RobotParams,
    spacing: float | None = None,
) -> tuple[RobotSpec, ...]:
    """Initial poses of L, P, G1..Gn in that order (the format page's prepared formation).

    Heads stand at the reference points of eq. (8), 2 r + epsilon beside the
    leader, p1 on its right (row 1) and p2 on its left (row 2); each row runs
    back along -heading at centre spacing ``spacing`` (default 2 r + epsilon,
    see :func:`row_spacing`); the pusher stands at the midpoint of the two tails.
    """
    d = head_offset(params)
    s = row_spacing(params, spacing)
    h = heading
    m = guiders // 2
    rows: list[RobotSpec] = []
    for side, first in ((Side.RIGHT, 1), (Side.LEFT, m + 1)):
        head = formation.slot_map(leader[0], leader[1], h, side, d)
        for rank in range(m):
            x, y = formation.rank_back(head, h, rank, s)
            rows.append(RobotSpec(id=f"G{first + rank}", role="guider", row=int(side), rank=rank,
                                  x=x, y=y, theta=h))
    tail1, tail2 = rows[m - 1], rows[-1]
    lead = RobotSpec("L", "leader", 0, 0, leader[0], leader[1], h)
    push = RobotSpec(
        "P", "pusher", 0, 0, (tail1.x + tail2.x) / 2, (tail1.y + tail2.y) / 2, h
    )
    return (lead, push, *rows)


def box_vertices(
    center: tuple[float, float], size: tuple[float, float], angle: float
) -> tuple[tuple[float, float], ...]:
    """A ``size = [w, h]`` rectangle rotated by ``angle`` rad, counter-clockwise vertices."""
    c, s = math.cos(angle), math.sin(angle)
    hw, hh = size[0] / 2, size[1] / 2
    corners = ((-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh))
    return tuple((center[0] + c * x - s * y, center[1] + s * x + c * y) for x, y in corners)


def _cross(o: Sequence[float], a: Sequence[float], b: Sequence[float]) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def polygon_problem(poly: Sequence[tuple[float, float]]) -> str | None:
    """Why ``poly`` is not a strictly convex counter-clockwise simple polygon, or ``None``."""
    n = len(poly)
    turns: list[float] = []
    for i in range(n):
        a, b, c = poly[i - 1], poly[i], poly[(i + 1) % n]
        if a == b:
            return f"vertices {(i - 1) % n} and {i} coincide"
        turns.append(_cross(a, b, c))
    if all(t < 0 for t in turns):
        return "the vertices run clockwise; list them counter-clockwise"
    for i, t in enumerate(turns):
        if t == 0:
            return f"vertex {i} {_pt(poly[i])} lies on the line of its neighbours; remove it"
    if not all(t > 0 for t in turns):
        bad = next(i for i, t in enumerate(turns) if t < 0)
        return (
            f"the polygon is concave (or clockwise) at vertex {bad} {_pt(poly[bad])}; "
            "obstacles must be convex and counter-clockwise: split it into convex parts"
        )
    winding = 0.0
    for i in range(n):
        a, b, c = poly[i - 1], poly[i], poly[(i + 1) % n]
        e1 = (b[0] - a[0], b[1] - a[1])
        e2 = (c[0] - b[0], c[1] - b[1])
        winding += math.atan2(e1[0] * e2[1] - e1[1] * e2[0], e1[0] * e2[0] + e1[1] * e2[1])
    if winding > 3 * math.pi:
        return "the polygon crosses itself; list the vertices in order around it"
    return None


def _segment_distance(p: Sequence[float], a: Sequence[float], b: Sequence[float]) -> float:
    dx, dy = b[0] - a[0], b[1] - a[1]
    t = ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)
    t = min(1.0, max(0.0, t))
    return math.hypot(p[0] - (a[0] + t * dx), p[1] - (a[1] + t * dy))


def circle_hits_polygon(
    center: tuple[float, float], radius: float, poly: Sequence[tuple[float, float]]
) -> bool:
    """Whether a disc overlaps a convex counter-clockwise polygon (touching is not overlap)."""
    inside = True
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        if _segment_distance(center, a, b) < radius:
            return True
        if _cross(a, b, center) <= 0:
            inside = False
    return inside

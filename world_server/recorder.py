"""The run record: one MCAP file per run, written as the run goes.

Layout (every timestamp is simulated time in ns since the run's start)::

    metadata   "swarm.start"    name, format, robot_ids/roles/object_ids (JSON lists)
    attachment "scenario.toml"  the scenario text as loaded (application/toml)
    /swarm/start    json  once, t = 0: {"format", "name", "scenario", "robot_ids",
                                        "roles", "object_ids",
                                        "initial": {"robots", "objects"} (the t = 0
                                        poses the scenario resolves to, if it loads)}
    /swarm/tick     json  per tick: {"tick", "time", "robots": [[x, y, theta]...],
                                     "objects": [[x, y, theta]...], "states": [str...],
                                     "commands": [[v, omega]...],
                                     "radio": [[sender, payload]...]}
    /swarm/event    json  per event: {"time", "kind", ...fields}; ``state`` events
                          (robot, from, to) are derived here by comparing ticks
    /swarm/summary  json  once, at close: {"summary": {...the world's...},
                                           "trajectory_sha256", "hash_covers",
                                           "ticks", "time"}
    /scene          foxglove.SceneUpdate      per tick: arena, obstacles, goal,
                                              robots, objects (map frame)
    /tf             foxglove.FrameTransforms  per tick: map -> each robot and object
    /log            foxglove.Log              per event, for Foxglove's Log panel
    metadata   "swarm.summary"  at close, the same summary as JSON

The ``/swarm/*`` channels are the record proper: JSON writes a float with
``repr``, which round-trips a float64 exactly, so a reader recovers the poses
bit for bit and can recompute ``trajectory_sha256``. The world loop hashes
its t = 0 poses before the first tick, which no sink is shown; ``hash_covers``
says ``initial+ticks`` when the recorded ``initial`` poses followed by every
tick reproduce the world's digest, ``ticks`` when the ticks alone do (or the
world gave none). The Foxglove channels use
the SDK's well-known protobuf schemas, so the file opens in Foxglove as is.

Crash safety: a chunk is closed and the OS file flushed every
``flush_seconds`` of simulated time or ``flush_bytes`` of messages, whichever
comes first. A writer killed mid-run leaves a file without a summary section
that still reads back up to its last complete chunk (``swarm_tools.record``).

:func:`scene_geometry` (what a scenario text says about the arena) and the
colour palettes live here too, because the live view and the pictures draw
the same scene.
"""

from __future__ import annotations

import json
import logging
import math
import re
import tomllib
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import foxglove.messages as fm
import numpy as np
from mcap.writer import CompressionType, Writer

from world_server.sink import TickFrame
from world_server.trajhash import TrajectoryHash

log = logging.getLogger(__name__)

#: Version of the record layout above; readers refuse a newer one.
RECORD_FORMAT = 1

TOPIC_START = "/swarm/start"
TOPIC_TICK = "/swarm/tick"
TOPIC_EVENT = "/swarm/event"
TOPIC_SUMMARY = "/swarm/summary"
TOPIC_SCENE = "/scene"
TOPIC_TF = "/tf"
TOPIC_LOG = "/log"
METADATA_START = "swarm.start"
METADATA_SUMMARY = "swarm.summary"
ATTACHMENT_SCENARIO = "scenario.toml"

#: The map frame every pose is given in (REP 103 ``map``).
MAP_FRAME = "map"

#: Defaults when the scenario text leaves them out (as world_server.scenario).
DEFAULT_RADIUS = 0.10
DEFAULT_MARGIN = 0.05

# Colours, RGB in 0..1, shared by the Foxglove scene and the pictures.
ROLE_COLOURS: dict[str, tuple[float, float, float]] = {
    "leader": (0.84, 0.15, 0.16),
    "pusher": (0.12, 0.39, 0.80),
    "guider": (0.17, 0.63, 0.17),
    "object": (0.72, 0.50, 0.28),  # cardboard brown: clear of every state colour
}
#: Guiders of row 2 (the leader's left) are drawn in a second shade of green.
ROW2_GUIDER_COLOUR = (0.09, 0.55, 0.55)
OBSTACLE_COLOUR = (0.45, 0.45, 0.48)
GOAL_COLOUR = (0.30, 0.75, 0.35)

#: The paper's FSM states (Fig. 4) and ours, by normalized name.
STATE_COLOURS: dict[str, tuple[float, float, float]] = {
    "stop": (0.55, 0.55, 0.58),
    "following-in-contact": (1.00, 0.55, 0.00),
    "lining-up": (0.58, 0.30, 0.80),
    "moving-to-the-goal": (0.84, 0.15, 0.16),
    "pushing": (0.12, 0.39, 0.80),
    "dead": (0.05, 0.05, 0.05),
    "silent": (0.82, 0.82, 0.82),
}
_STATE_ALIASES = {
    "stopped": "stop",
    "follow": "following-in-contact",
    "following": "following-in-contact",
    "follow-in-contact": "following-in-contact",
    "line-up": "lining-up",
    "lineup": "lining-up",
    "moving-to-goal": "moving-to-the-goal",
    "move-to-goal": "moving-to-the-goal",
    "move-to-the-goal": "moving-to-the-goal",
    "moving": "moving-to-the-goal",
    "push": "pushing",
}
_EXTRA_COLOURS = (
    (0.25, 0.25, 0.50),
    (0.89, 0.47, 0.76),
    (0.74, 0.74, 0.13),
    (0.09, 0.75, 0.81),
    (0.68, 0.78, 0.91),
    (1.00, 0.73, 0.47),
)


def _normal_state(name: str) -> str:
    key = re.sub(r"[\s_]+", "-", name.strip().lower())
    return _STATE_ALIASES.get(key, key)


def state_colour(state: str) -> tuple[float, float, float]:
    """The colour of an FSM state; an unknown state gets a stable colour of its own."""
    key = _normal_state(state)
    if key in STATE_COLOURS:
        return STATE_COLOURS[key]
    return _EXTRA_COLOURS[zlib.crc32(key.encode()) % len(_EXTRA_COLOURS)]


def robot_colour(role: str, row: int = 0) -> tuple[float, float, float]:
    if role == "guider" and row == 2:
        return ROW2_GUIDER_COLOUR
    return ROLE_COLOURS.get(role, (0.5, 0.5, 0.5))


@dataclass(frozen=True, slots=True)
class SceneGeometry:
    """What a scenario text says about the scene, for drawing it."""

    size: tuple[float, float] | None
    """Arena width and height, m; None if the text does not say."""
    goal: tuple[float, float] | None
    goal_radius: float
    obstacles: tuple[tuple[tuple[float, float], ...], ...]
    """Convex polygons, map frame, m."""
    robot_radius: float
    """r, m."""
    margin: float
    """epsilon of eq. (8), m."""
    object_radii: tuple[float, ...]
    rows: Mapping[str, int] = field(default_factory=dict)
    """Guider id to its row (1: the leader's right, 2: its left)."""


def _box_vertices(box: Mapping[str, Any]) -> tuple[tuple[float, float], ...]:
    cx, cy = (float(v) for v in box["center"])
    w, h = (float(v) for v in box["size"])
    a = math.radians(float(box.get("angle_deg", 0.0)))
    c, s = math.cos(a), math.sin(a)
    corners = ((-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2))
    return tuple((cx + c * x - s * y, cy + s * x + c * y) for x, y in corners)


def _infer_rows(robot_ids: Sequence[str], roles: Sequence[str]) -> dict[str, int]:
    """Rows by the format's rule: G1..G(n/2) in row 1, the rest in row 2."""
    guiders = [rid for rid, role in zip(robot_ids, roles, strict=False) if role == "guider"]
    half = (len(guiders) + 1) // 2
    return {g: (1 if i < half else 2) for i, g in enumerate(guiders)}


def _geometry_from_toml(text: str) -> SceneGeometry:
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        doc = {}

    def pair(v: Any) -> tuple[float, float] | None:
        try:
            a, b = (float(x) for x in v)
        except (TypeError, ValueError):
            return None
        return (a, b)

    world = doc.get("world", {}) if isinstance(doc.get("world"), dict) else {}
    goal = doc.get("goal", {}) if isinstance(doc.get("goal"), dict) else {}
    robot = doc.get("robot", {}) if isinstance(doc.get("robot"), dict) else {}
    obstacles = []
    for ob in doc.get("obstacles", []) or []:
        try:
            if "vertices" in ob:
                obstacles.append(tuple((float(x), float(y)) for x, y in ob["vertices"]))
            elif "box" in ob:
                obstacles.append(_box_vertices(ob["box"]))
        except (TypeError, ValueError, KeyError):
            continue
    radii = []
    for ob in doc.get("objects", []) or []:
        try:
            radii.append(float(ob["radius"]))
        except (TypeError, ValueError, KeyError):
            radii.append(0.1)
    return SceneGeometry(
        size=pair(world.get("size")),
        goal=pair(goal.get("position")),
        goal_radius=float(goal.get("radius", 0.0) or 0.0),
        obstacles=tuple(obstacles),
        robot_radius=float(robot.get("radius", DEFAULT_RADIUS)),
        margin=float(robot.get("margin", DEFAULT_MARGIN)),
        object_radii=tuple(radii),
    )


def scene_geometry(
    text: str, robot_ids: Sequence[str] = (), roles: Sequence[str] = (), source: str = "<record>"
) -> SceneGeometry:
    """The scene a scenario text describes.

    Uses the project's scenario loader when it accepts the text; otherwise
    (a record of an older version that today's validation refuses) reads the
    TOML itself with the documented defaults, so a record stays drawable.
    """
    rows = _infer_rows(robot_ids, roles)
    try:
        from world_server.scenario import load_scenario_text

        s = load_scenario_text(text, source)
        return SceneGeometry(
            size=(float(s.size[0]), float(s.size[1])),
            goal=(float(s.goal[0]), float(s.goal[1])),
            goal_radius=float(s.goal_radius),
            obstacles=tuple(tuple((float(x), float(y)) for x, y in p) for p in s.obstacles),
            robot_radius=float(s.robot.radius),
            margin=float(s.robot.margin),
            object_radii=tuple(float(o.radius) for o in s.objects),
            rows={r.id: r.row for r in s.robots if r.role == "guider"} or rows,
        )
    except Exception as exc:  # a record must stay readable whatever the loader thinks
        log.debug("scenario loader refused the record's text (%s); reading TOML directly", exc)
    g = _geometry_from_toml(text)
    return SceneGeometry(
        size=g.size,
        goal=g.goal,
        goal_radius=g.goal_radius,
        obstacles=g.obstacles,
        robot_radius=g.robot_radius,
        margin=g.margin,
        object_radii=g.object_radii,
        rows=rows,
    )


# ---------------------------------------------------------------- Foxglove scene


def _ts(time: float) -> fm.Timestamp:
    ns = max(0, int(round(time * 1e9)))
    return fm.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _colour(rgb: tuple[float, float, float], a: float = 1.0) -> fm.Color:
    return fm.Color(r=rgb[0], g=rgb[1], b=rgb[2], a=a)


def _yaw(theta: float) -> fm.Quaternion:
    return fm.Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2))


def _pose(x: float, y: float, z: float = 0.0, theta: float = 0.0) -> fm.Pose:
    return fm.Pose(position=fm.Vector3(x=x, y=y, z=z), orientation=_yaw(theta))


class SceneBuilder:
    """Builds the ``/scene`` and ``/tf`` messages of one tick.

    Robots are cylinders of their true radius coloured by role, topped by a
    disc coloured by FSM state, with a heading arrow and an id label; objects
    are orange cylinders; obstacles are grey prisms; the goal is a green disc.
    """

    ROBOT_HEIGHT = 0.08
    OBSTACLE_HEIGHT = 0.15

    def __init__(
        self,
        geometry: SceneGeometry,
        robot_ids: Sequence[str],
        roles: Sequence[str],
        object_ids: Sequence[str],
    ) -> None:
        self.geometry = geometry
        self.robot_ids = tuple(robot_ids)
        self.roles = tuple(roles)
        self.object_ids = tuple(object_ids)

    def _static(self, ts: fm.Timestamp) -> list[fm.SceneEntity]:
        g = self.geometry
        out = []
        if g.size is not None:
            w, h = g.size
            corners = [fm.Point3(x=x, y=y, z=0.0) for x, y in ((0, 0), (w, 0), (w, h), (0, h))]
            out.append(
                fm.SceneEntity(
                    timestamp=ts,
                    frame_id=MAP_FRAME,
                    id="arena",
                    lines=[
                        fm.LinePrimitive(
                            type=fm.LinePrimitiveLineType.LineLoop,
                            pose=_pose(0.0, 0.0),
                            thickness=0.02,
                            scale_invariant=False,
                            points=corners,
                            color=_colour((0.2, 0.2, 0.2)),
                        )
                    ],
                    cubes=[
                        fm.CubePrimitive(
                            pose=_pose(w / 2, h / 2, -0.006),
                            size=fm.Vector3(x=w, y=h, z=0.01),
                            color=_colour((0.96, 0.96, 0.94)),
                        )
                    ],
                )
            )
        for k, poly in enumerate(g.obstacles):
            out.append(
                fm.SceneEntity(
                    timestamp=ts,
                    frame_id=MAP_FRAME,
                    id=f"obstacle/{k}",
                    triangles=[
                        fm.TriangleListPrimitive(
                            pose=_pose(0.0, 0.0),
                            points=_prism(poly, self.OBSTACLE_HEIGHT),
                            color=_colour(OBSTACLE_COLOUR),
                        )
                    ],
                )
            )
        if g.goal is not None:
            d = 2 * g.goal_radius
            out.append(
                fm.SceneEntity(
                    timestamp=ts,
                    frame_id=MAP_FRAME,
                    id="goal",
                    cylinders=[
                        fm.CylinderPrimitive(
                            pose=_pose(g.goal[0], g.goal[1], 0.001),
                            size=fm.Vector3(x=d, y=d, z=0.002),
                            bottom_scale=1.0,
                            top_scale=1.0,
                            color=_colour(GOAL_COLOUR, 0.35),
                        )
                    ],
                    texts=[_label(g.goal[0], g.goal[1], 0.05, "goal", (0.1, 0.4, 0.1))],
                )
            )
        return out

    def scene(self, frame: TickFrame) -> fm.SceneUpdate:
        ts = _ts(frame.time)
        g = self.geometry
        r = g.robot_radius
        entities = self._static(ts)
        for i, rid in enumerate(self.robot_ids):
            x, y, th = (float(v) for v in frame.robot_poses[i])
            state = frame.states[i] if i < len(frame.states) else "?"
            role = self.roles[i] if i < len(self.roles) else "?"
            body = robot_colour(role, g.rows.get(rid, 0))
            h = self.ROBOT_HEIGHT
            entities.append(
                fm.SceneEntity(
                    timestamp=ts,
                    frame_id=MAP_FRAME,
                    id=f"robot/{rid}",
                    metadata=[
                        fm.KeyValuePair(key="role", value=role),
                        fm.KeyValuePair(key="state", value=state),
                    ],
                    cylinders=[
                        fm.CylinderPrimitive(
                            pose=_pose(x, y, h / 2, th),
                            size=fm.Vector3(x=2 * r, y=2 * r, z=h),
                            bottom_scale=1.0,
                            top_scale=1.0,
                            color=_colour(body),
                        ),
                        fm.CylinderPrimitive(
                            pose=_pose(x, y, h + 0.005, th),
                            size=fm.Vector3(x=1.2 * r, y=1.2 * r, z=0.01),
                            bottom_scale=1.0,
                            top_scale=1.0,
                            color=_colour(state_colour(state)),
                        ),
                    ],
                    arrows=[
                        fm.ArrowPrimitive(
                            pose=_pose(x, y, h + 0.012, th),
                            shaft_length=0.7 * r,
                            shaft_diameter=0.15 * r,
                            head_length=0.4 * r,
                            head_diameter=0.35 * r,
                            color=_colour((1.0, 1.0, 1.0)),
                        )
                    ],
                    texts=[_label(x, y, h + 0.12, f"{rid} {state}", (0.0, 0.0, 0.0))],
                )
            )
        for j, oid in enumerate(self.object_ids):
            x, y, th = (float(v) for v in frame.object_poses[j])
            ro = g.object_radii[j] if j < len(g.object_radii) else r
            entities.append(
                fm.SceneEntity(
                    timestamp=ts,
                    frame_id=MAP_FRAME,
                    id=f"object/{oid}",
                    cylinders=[
                        fm.CylinderPrimitive(
                            pose=_pose(x, y, 0.05, th),
                            size=fm.Vector3(x=2 * ro, y=2 * ro, z=0.10),
                            bottom_scale=1.0,
                            top_scale=1.0,
                            color=_colour(ROLE_COLOURS["object"]),
                        )
                    ],
                    texts=[_label(x, y, 0.2, oid, (0.5, 0.25, 0.0))],
                )
            )
        return fm.SceneUpdate(entities=entities)

    def transforms(self, frame: TickFrame) -> fm.FrameTransforms:
        ts = _ts(frame.time)
        tfs = []
        for ids, poses in (
            (self.robot_ids, frame.robot_poses),
            (self.object_ids, frame.object_poses),
        ):
            for i, cid in enumerate(ids):
                x, y, th = (float(v) for v in poses[i])
                tfs.append(
                    fm.FrameTransform(
                        timestamp=ts,
                        parent_frame_id=MAP_FRAME,
                        child_frame_id=cid,
                        translation=fm.Vector3(x=x, y=y, z=0.0),
                        rotation=_yaw(th),
                    )
                )
        return fm.FrameTransforms(transforms=tfs)


def _label(x: float, y: float, z: float, text: str, rgb: tuple[float, float, float]) -> Any:
    return fm.TextPrimitive(
        pose=_pose(x, y, z),
        billboard=True,
        font_size=14.0,
        scale_invariant=True,
        color=_colour(rgb),
        text=text,
    )


def _prism(poly: Sequence[tuple[float, float]], height: float) -> list[fm.Point3]:
    """Triangles of a convex polygon extruded to ``height``: top face and sides."""
    pts: list[fm.Point3] = []
    n = len(poly)
    for k in range(1, n - 1):
        for x, y in (poly[0], poly[k], poly[k + 1]):
            pts.append(fm.Point3(x=x, y=y, z=height))
    for k in range(n):
        (x0, y0), (x1, y1) = poly[k], poly[(k + 1) % n]
        for x, y, z in (
            (x0, y0, 0),
            (x1, y1, 0),
            (x1, y1, height),
            (x0, y0, 0),
            (x1, y1, height),
            (x0, y0, height),
        ):
            pts.append(fm.Point3(x=x, y=y, z=float(z)))
    return pts


def state_changes(
    robot_ids: Sequence[str], before: Sequence[str] | None, after: Sequence[str]
) -> list[dict[str, str]]:
    """The derived ``state`` events between two ticks: one per robot whose FSM state changed."""
    if before is None:
        return []
    return [
        {"robot": rid, "from": a, "to": b}
        for rid, a, b in zip(robot_ids, before, after, strict=False)
        if a != b
    ]


def event_log(time: float, kind: str, fields: Mapping[str, Any]) -> fm.Log:
    """An event as a foxglove.Log line (kills and failures as warnings)."""
    level = (
        fm.LogLevel.Warning if kind in ("kill", "drop", "failure", "timeout") else fm.LogLevel.Info
    )
    text = " ".join(f"{k}={v}" for k, v in fields.items())
    return fm.Log(
        timestamp=_ts(time),
        level=level,
        message=f"{kind} {text}".strip(),
        name="world",
        file="",
        line=0,
    )


# ---------------------------------------------------------------- the recorder


def initial_poses(
    text: str, robot_ids: Sequence[str], object_ids: Sequence[str]
) -> tuple[np.ndarray, np.ndarray] | None:
    """The t = 0 poses the scenario resolves to, in the given id order, or None.

    Robots stand at their formation pose (heading wrapped to (-pi, pi] as the
    world reports it); objects at their position with theta 0.
    """
    try:
        from world_server.scenario import load_scenario_text
        from world_server.sensors import wrap_angle

        s = load_scenario_text(text, "<record>")
        rob = {r.id: (r.x, r.y, r.theta) for r in s.robots}
        obj = {o.id: (o.x, o.y, 0.0) for o in s.objects}
        robots = np.array([rob[i] for i in robot_ids], dtype=np.float64).reshape(-1, 3)
        objects = np.array([obj[i] for i in object_ids], dtype=np.float64).reshape(-1, 3)
        robots[:, 2] = wrap_angle(robots[:, 2])
        return robots, objects
    except Exception as exc:  # no loader, a text it refuses, ids it does not know
        log.debug("no t = 0 poses from the scenario: %s", exc)
        return None


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, (bytes, bytearray)):
        return bytes(obj).hex()
    if isinstance(obj, (set, frozenset, tuple)):
        return list(obj)
    return repr(obj)


def dumps(obj: Any) -> bytes:
    """Compact JSON; floats as ``repr`` (exact round trip), NaN/Infinity kept."""
    return json.dumps(obj, separators=(",", ":"), default=_json_default).encode()


def _jsonschema(title: str, properties: Mapping[str, Any]) -> bytes:
    return json.dumps({"title": title, "type": "object", "properties": dict(properties)}).encode()


_FLOATS = {"type": "array", "items": {"type": "array", "items": {"type": "number"}}}
_SCHEMAS = {
    TOPIC_START: _jsonschema(
        "swarm.Start",
        {
            "format": {"type": "integer"},
            "name": {"type": "string"},
            "scenario": {"type": "string"},
            "robot_ids": {"type": "array", "items": {"type": "string"}},
            "roles": {"type": "array", "items": {"type": "string"}},
            "object_ids": {"type": "array", "items": {"type": "string"}},
        },
    ),
    TOPIC_TICK: _jsonschema(
        "swarm.Tick",
        {
            "tick": {"type": "integer"},
            "time": {"type": "number"},
            "robots": _FLOATS,
            "objects": _FLOATS,
            "states": {"type": "array", "items": {"type": "string"}},
            "commands": _FLOATS,
            "radio": {"type": "array"},
        },
    ),
    TOPIC_EVENT: _jsonschema(
        "swarm.Event", {"time": {"type": "number"}, "kind": {"type": "string"}}
    ),
    TOPIC_SUMMARY: _jsonschema(
        "swarm.Summary",
        {
            "summary": {"type": "object"},
            "trajectory_sha256": {"type": "string"},
            "ticks": {"type": "integer"},
            "time": {"type": "number"},
        },
    ),
}


def _ns(time: float) -> int:
    return max(0, int(round(time * 1e9)))


class McapRecorder:
    """A :class:`~world_server.sink.Sink` that writes the run record to ``path``.

    The constructor opens (and truncates) the file, so a path the user cannot
    write fails before the run starts, with ``OSError``. After that the
    recorder never raises into the world loop: a write error is logged once and
    recording stops.

    ``flush_seconds`` (simulated) and ``flush_bytes`` bound what a crash can
    lose. ``trajectory_sha256`` is the hash of every pose recorded so far, the
    same digest :mod:`world_server.trajhash` defines.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        flush_seconds: float = 1.0,
        flush_bytes: int = 64 * 1024,
        scene: bool = True,
    ) -> None:
        self.path = Path(path)
        self._file: IO[bytes] | None = open(self.path, "wb")  # closed in close()
        self._writer = Writer(
            self._file,
            chunk_size=4 * flush_bytes + (1 << 20),  # chunks are cut by _maybe_flush, not by size
            compression=CompressionType.LZ4,
        )
        self._flush_seconds = flush_seconds
        self._flush_bytes = flush_bytes
        self._with_scene = scene
        self._channels: dict[str, int] = {}
        self._hash = TrajectoryHash()
        self._hash_initial: TrajectoryHash | None = None
        self._initial: dict[str, list[list[float]]] | None = None
        self._ticks = 0
        self._last_time = 0.0
        self._last_flush_time = 0.0
        self._pending = 0
        self._prev_states: tuple[str, ...] | None = None
        self._scene: SceneBuilder | None = None
        self._robot_ids: tuple[str, ...] = ()
        self._started = False
        self._failed = False
        self._closed = False

    @property
    def trajectory_sha256(self) -> str:
        return self._hash.hexdigest()

    @property
    def ticks(self) -> int:
        return self._ticks

    # -- Sink

    def start(
        self,
        scenario_text: str,
        scenario_name: str,
        robot_ids: Sequence[str],
        roles: Sequence[str],
        object_ids: Sequence[str],
    ) -> None:
        self._guard(self._start, scenario_text, scenario_name, robot_ids, roles, object_ids)

    def tick(self, frame: TickFrame) -> None:
        if self._started:
            self._guard(self._tick, frame)

    def event(self, time: float, kind: str, fields: Mapping[str, Any]) -> None:
        if self._started:
            self._guard(self._event, time, kind, fields)

    def close(self, summary: Mapping[str, Any]) -> None:
        if self._closed:
            return
        self._guard(self._close, summary)
        self._closed = True
        if self._file is not None:
            try:
                self._file.close()
            except OSError as exc:
                log.error("record %s: closing failed: %s", self.path, exc)
            self._file = None

    # -- internals

    def _guard(self, fn: Any, *args: Any) -> None:
        if self._failed or self._closed:
            return
        try:
            fn(*args)
        except Exception as exc:  # a sink never raises into the world loop
            self._failed = True
            log.error("record %s: recording stopped: %s", self.path, exc, exc_info=True)

    def _start(
        self,
        scenario_text: str,
        scenario_name: str,
        robot_ids: Sequence[str],
        roles: Sequence[str],
        object_ids: Sequence[str],
    ) -> None:
        w = self._writer
        self._robot_ids = tuple(robot_ids)
        w.start(profile="", library="swarm-transport recorder")
        for topic, schema in _SCHEMAS.items():
            sid = w.register_schema(
                name=topic.strip("/").replace("/", "."), encoding="jsonschema", data=schema
            )
            self._channels[topic] = w.register_channel(
                topic=topic, message_encoding="json", schema_id=sid
            )
        if self._with_scene:
            for topic, cls in (
                (TOPIC_SCENE, fm.SceneUpdate),
                (TOPIC_TF, fm.FrameTransforms),
                (TOPIC_LOG, fm.Log),
            ):
                s = cls.get_schema()
                sid = w.register_schema(name=s.name, encoding=s.encoding, data=bytes(s.data))
                self._channels[topic] = w.register_channel(
                    topic=topic, message_encoding=s.encoding, schema_id=sid
                )
        self._prev_states = ("silent",) * len(self._robot_ids)
        start: dict[str, Any] = {
            "format": RECORD_FORMAT,
            "name": scenario_name,
            "scenario": scenario_text,
            "robot_ids": list(robot_ids),
            "roles": list(roles),
            "object_ids": list(object_ids),
        }
        initial = initial_poses(scenario_text, robot_ids, object_ids)
        if initial is not None:
            robots0, objects0 = initial
            self._hash_initial = TrajectoryHash()
            self._hash_initial.update(robots0, objects0)
            self._initial = {"robots": robots0.tolist(), "objects": objects0.tolist()}
            start["initial"] = self._initial
        w.add_metadata(
            METADATA_START,
            {
                "format": str(RECORD_FORMAT),
                "name": scenario_name,
                "robot_ids": json.dumps(list(robot_ids)),
                "roles": json.dumps(list(roles)),
                "object_ids": json.dumps(list(object_ids)),
            },
        )
        w.add_attachment(
            create_time=0,
            log_time=0,
            name=ATTACHMENT_SCENARIO,
            media_type="application/toml",
            data=scenario_text.encode(),
        )
        self._put(TOPIC_START, 0.0, dumps(start))
        if self._with_scene:
            geometry = scene_geometry(scenario_text, robot_ids, roles)
            self._scene = SceneBuilder(geometry, robot_ids, roles, object_ids)
        self._flush(0.0)
        self._started = True

    def _put(self, topic: str, time: float, data: bytes) -> None:
        ns = _ns(time)
        self._writer.add_message(self._channels[topic], log_time=ns, data=data, publish_time=ns)
        self._pending += len(data)

    def _tick(self, frame: TickFrame) -> None:
        robots = np.asarray(frame.robot_poses, dtype=np.float64)
        objects = np.asarray(frame.object_poses, dtype=np.float64)
        self._hash.update(robots, objects)
        if self._hash_initial is not None:
            self._hash_initial.update(robots, objects)
        t = float(frame.time)
        for fields in state_changes(self._robot_ids, self._prev_states, frame.states):
            self._event(t, "state", fields)
        self._prev_states = tuple(frame.states)
        msg = {
            "tick": int(frame.tick),
            "time": t,
            "robots": robots.tolist(),
            "objects": objects.tolist(),
            "states": list(frame.states),
            "commands": np.asarray(frame.commands, dtype=np.float64).tolist(),
            "radio": [[sender, payload] for sender, payload in frame.radio],
        }
        self._put(TOPIC_TICK, t, dumps(msg))
        if self._scene is not None:
            self._put(TOPIC_SCENE, t, self._scene.scene(frame).encode())
            self._put(TOPIC_TF, t, self._scene.transforms(frame).encode())
        self._ticks += 1
        self._last_time = t
        if t - self._last_flush_time >= self._flush_seconds or self._pending >= self._flush_bytes:
            self._flush(t)

    def _event(self, time: float, kind: str, fields: Mapping[str, Any]) -> None:
        body = {"time": float(time), "kind": kind}
        body.update({k: v for k, v in fields.items() if k not in body})
        self._put(TOPIC_EVENT, time, dumps(body))
        if self._with_scene:
            self._put(TOPIC_LOG, time, event_log(time, kind, fields).encode())

    def _flush(self, time: float) -> None:
        self._writer.flush()  # closes the chunk and flushes the Python buffer to the OS
        self._last_flush_time = time
        self._pending = 0

    def _close(self, summary: Mapping[str, Any]) -> None:
        if not self._started:
            return
        # The world may hash its poses before tick 0 too, which no sink is
        # shown; the recorder hashed the scenario's t = 0 poses alongside, and
        # says which digest reproduces the world's, if either does.
        world_hash = summary.get("trajectory_sha256")
        covers = "ticks"
        digest = self.trajectory_sha256
        if (
            self._hash_initial is not None
            and world_hash != digest
            and world_hash == self._hash_initial.hexdigest()
        ):
            covers, digest = "initial+ticks", self._hash_initial.hexdigest()
        body = {
            "summary": dict(summary),
            "trajectory_sha256": digest,
            "hash_covers": covers,
            "ticks": self._ticks,
            "time": self._last_time,
        }
        data = dumps(body)
        self._put(TOPIC_SUMMARY, self._last_time, data)
        self._writer.flush()
        self._writer.add_metadata(METADATA_SUMMARY, {"json": data.decode()})
        self._writer.finish()
        if self._file is not None:
            self._file.flush()

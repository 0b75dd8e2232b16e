"""Reading a run record (``world_server.recorder`` writes it).

:func:`read_record` reads the file chunk by chunk, in file order, without the
summary section, so a record whose writer was killed reads back up to its
last complete chunk; ``Record.damage`` then says where and why reading
stopped. :func:`recompute_hash` gives the run's ``trajectory_sha256`` from the
recorded poses.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from mcap.records import Attachment, Channel, Chunk, Footer, Message, Metadata
from mcap.stream_reader import StreamReader, breakup_chunk

from world_server import recorder as rec
from world_server.recorder import SceneGeometry, initial_poses, scene_geometry
from world_server.sink import TickFrame
from world_server.trajhash import TrajectoryHash

MCAP_MAGIC = b"\x89MCAP0\r\n"

#: A record larger than this is refused as corrupt rather than loaded, bytes.
RECORD_SIZE_LIMIT = 1 << 30


class RecordError(Exception):
    """A file that is not a readable run record; ``str()`` is the user message."""


@dataclass(frozen=True, slots=True)
class Event:
    time: float
    """Simulated seconds."""
    kind: str
    """``state``, ``order``, ``kill``, ``drop``, ``success``..."""
    fields: Mapping[str, Any]


@dataclass(frozen=True)
class Record:
    """Everything a run record holds, as arrays over its T readable ticks."""

    path: Path
    scenario_name: str
    scenario_text: str
    robot_ids: tuple[str, ...]
    roles: tuple[str, ...]
    """Per robot: ``leader``, ``pusher`` or ``guider``."""
    object_ids: tuple[str, ...]
    ticks: np.ndarray
    """(T,) int64 tick indices."""
    times: np.ndarray
    """(T,) float64 simulated seconds at the end of each tick."""
    robot_poses: np.ndarray
    """(T, N, 3) float64 x, y, theta (m, rad), exactly as the world had them."""
    object_poses: np.ndarray
    """(T, M, 3) float64."""
    states: tuple[tuple[str, ...], ...]
    """Per tick, per robot: its FSM state."""
    commands: np.ndarray
    """(T, N, 2) float64 applied (v, omega)."""
    radio: tuple[tuple[tuple[str, Mapping[str, Any]], ...], ...]
    """Per tick: every (sender, payload) sent that tick."""
    events: tuple[Event, ...]
    summary: Mapping[str, Any] | None
    """The world's summary; None if the run's end is not in the file."""
    recorded_hash: str | None
    """``trajectory_sha256`` the recorder computed while writing; None if cut short."""
    hash_covers: str
    """What ``recorded_hash`` covers: ``ticks`` (every recorded tick) or
    ``initial+ticks`` (the t = 0 poses first, as the world loop hashes them)."""
    initial_robot_poses: np.ndarray | None
    """(N, 3) t = 0 poses the scenario resolves to, if the recorder could tell."""
    initial_object_poses: np.ndarray | None
    chunks_read: int
    """Complete chunks read."""
    damage: str | None
    """Why reading stopped early (a truncated or corrupt file); None if the file is whole."""
    bytes_read: int
    file_size: int

    @property
    def n_ticks(self) -> int:
        return int(self.times.shape[0])

    @property
    def duration(self) -> float:
        """Simulated seconds covered by the readable ticks."""
        return float(self.times[-1]) if self.n_ticks else 0.0

    @property
    def complete(self) -> bool:
        return self.damage is None and self.summary is not None

    @cached_property
    def geometry(self) -> SceneGeometry:
        return scene_geometry(self.scenario_text, self.robot_ids, self.roles, str(self.path))

    def index_at(self, time: float) -> int:
        """Index of the last tick at or before ``time`` (the first tick if earlier)."""
        if not self.n_ticks:
            raise IndexError("the record holds no ticks")
        i = int(np.searchsorted(self.times, time, side="right")) - 1
        return min(max(i, 0), self.n_ticks - 1)


def _describe(exc: BaseException) -> str:
    name = type(exc).__name__
    text = str(exc)
    return f"{name}: {text}" if text else name


def read_record(path: str | Path) -> Record:
    """Read a run record; tolerates a truncated or damaged tail.

    Raises ``FileNotFoundError`` for a missing file and :class:`RecordError`
    for a file that is not an MCAP or holds no run start.
    """
    path = Path(path)
    size = path.stat().st_size
    with open(path, "rb") as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise RecordError(f"{path}: not an MCAP file (bad magic)")
        f.seek(0)
        return _read(path, size, f)


@dataclass
class _Contents:
    """What a record's stream holds, gathered record by record as it is read."""

    topics: dict[int, str] = field(default_factory=dict)
    start: dict[str, Any] | None = None
    ticks: list[dict[str, Any]] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    closing: dict[str, Any] | None = None
    scenario_attachment: str | None = None
    footer: bool = False

    def on_message(self, m: Message) -> None:
        topic = self.topics.get(m.channel_id)
        if topic is None or not topic.startswith("/swarm/"):
            return
        body = json.loads(m.data)
        if topic == rec.TOPIC_TICK:
            self.ticks.append(body)
        elif topic == rec.TOPIC_EVENT:
            fields = {k: v for k, v in body.items() if k not in ("time", "kind")}
            self.events.append(Event(float(body["time"]), str(body["kind"]), fields))
        elif topic == rec.TOPIC_START:
            self.start = {**(self.start or {}), **body}  # the full start; metadata was the preview
        elif topic == rec.TOPIC_SUMMARY:
            self.closing = body

    def on_record(self, r: Any) -> None:
        """A record inside a chunk, or one outside any that is no attachment or footer."""
        if isinstance(r, Channel):
            self.topics[r.id] = r.topic
        elif isinstance(r, Message):
            self.on_message(r)
        elif isinstance(r, Metadata) and r.name == rec.METADATA_START and self.start is None:
            # Written before any chunk, so even a file cut right after the start names its run.
            md = r.metadata
            self.start = {
                "format": int(md.get("format", "1")),
                "name": md.get("name", ""),
                "scenario": None,
                "robot_ids": json.loads(md.get("robot_ids", "[]")),
                "roles": json.loads(md.get("roles", "[]")),
                "object_ids": json.loads(md.get("object_ids", "[]")),
            }

    def on_top_level(self, r: Any) -> None:
        """A record outside any chunk."""
        if isinstance(r, Attachment) and r.name == rec.ATTACHMENT_SCENARIO:
            self.scenario_attachment = r.data.decode("utf-8", errors="replace")
        elif isinstance(r, Footer):
            self.footer = True
        else:
            self.on_record(r)


def _scan(f: Any, size: int, contents: _Contents) -> tuple[int, str | None, int]:
    """Read the stream into ``contents`` up to its end or its first damage:
    (complete chunks read, why reading stopped early or None, bytes read whole)."""
    chunks = 0
    good_until = 0
    reader = StreamReader(f, emit_chunks=True, record_size_limit=RECORD_SIZE_LIMIT)
    it = iter(reader.records)
    while True:
        try:
            r = next(it)
        except StopIteration:
            break
        except Exception as exc:  # whatever a damaged byte stream makes the parser raise
            damage = (
                f"unreadable after byte {good_until} of {size} ({_describe(exc)}); "
                f"{chunks} complete chunk(s) read"
            )
            return chunks, damage, good_until
        try:
            if isinstance(r, Chunk):
                inner = breakup_chunk(r, validate_crc=True)
                for x in inner:
                    contents.on_record(x)
                chunks += 1
            else:
                contents.on_top_level(r)
        except Exception as exc:  # lz4, CRC, JSON or a missing field: the chunk is damaged
            damage = (
                f"chunk {chunks + 1} after byte {good_until} of {size} is corrupt "
                f"({_describe(exc)}); {chunks} complete chunk(s) read"
            )
            return chunks, damage, good_until
        good_until = f.tell()
    if not contents.footer:
        return chunks, f"file ends without its summary section after {chunks} chunk(s)", good_until
    return chunks, None, good_until


def _check_start(path: Path, start: dict[str, Any] | None, damage: str | None) -> dict[str, Any]:
    """The run's start, refused if there is none or its format is too new."""
    if start is None:
        if damage is not None:
            raise RecordError(f"{path}: cut short before the run started ({damage})")
        raise RecordError(f"{path}: an MCAP file, but no swarm run start in it")
    if int(start.get("format", 1)) > rec.RECORD_FORMAT:
        raise RecordError(
            f"{path}: record format {start['format']} is newer than this reader "
            f"({rec.RECORD_FORMAT}); update swarm-transport"
        )
    return start


def _tick_arrays(
    ticks: list[dict[str, Any]], n: int, m: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, str | None]:
    """Robot poses (T, n, 3), object poses (T, m, 3) and commands (T, n, 2) of the ticks,
    with how many of them are good (up to the first malformed one) and, if one is, why."""
    t_count = len(ticks)
    robots = np.empty((t_count, n, 3), dtype=np.float64)
    objects = np.empty((t_count, m, 3), dtype=np.float64)
    commands = np.empty((t_count, n, 2), dtype=np.float64)
    for k, body in enumerate(ticks):
        try:
            robots[k] = np.array(body["robots"], dtype=np.float64).reshape(n, 3)
            objects[k] = np.array(body["objects"], dtype=np.float64).reshape(m, 3)
            commands[k] = np.array(body["commands"], dtype=np.float64).reshape(n, 2)
        except (KeyError, ValueError, TypeError) as exc:
            malformed = f"tick {body.get('tick', k)} is malformed ({_describe(exc)})"
            return robots, objects, commands, k, malformed
    return robots, objects, commands, t_count, None


def _initial_poses(
    start: Mapping[str, Any], n: int, m: int
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The (n, 3) robot and (m, 3) object poses at t = 0 the start holds, or None, None."""
    initial = start.get("initial")
    if isinstance(initial, dict):
        try:
            init_r = np.array(initial["robots"], dtype=np.float64).reshape(n, 3)
            init_o = np.array(initial["objects"], dtype=np.float64).reshape(m, 3)
        except (KeyError, ValueError, TypeError):
            return None, None
        return init_r, init_o
    return None, None


def _read(path: Path, size: int, f: Any) -> Record:
    contents = _Contents()
    chunks, damage, good_until = _scan(f, size, contents)
    start = _check_start(path, contents.start, damage)
    text = start.get("scenario") or contents.scenario_attachment or ""
    robot_ids = tuple(start.get("robot_ids", ()))
    object_ids = tuple(start.get("object_ids", ()))
    n, m = len(robot_ids), len(object_ids)
    robots, objects, commands, t_count, malformed = _tick_arrays(contents.ticks, n, m)
    damage = damage or malformed
    ticks = contents.ticks[:t_count]
    closing = contents.closing
    summary = closing.get("summary") if closing else None
    init_r, init_o = _initial_poses(start, n, m)
    return Record(
        path=path,
        scenario_name=str(start.get("name", "")),
        scenario_text=text,
        robot_ids=robot_ids,
        roles=tuple(start.get("roles", ())),
        object_ids=object_ids,
        ticks=np.array([int(b["tick"]) for b in ticks], dtype=np.int64),
        times=np.array([float(b["time"]) for b in ticks], dtype=np.float64),
        robot_poses=robots[:t_count],
        object_poses=objects[:t_count],
        states=tuple(tuple(b.get("states", ())) for b in ticks),
        commands=commands[:t_count],
        radio=tuple(tuple((str(s), p) for s, p in b.get("radio", ())) for b in ticks),
        events=tuple(contents.events),
        summary=summary if isinstance(summary, dict) else None,
        recorded_hash=closing.get("trajectory_sha256") if closing else None,
        hash_covers=str(closing.get("hash_covers", "ticks")) if closing else "ticks",
        initial_robot_poses=init_r,
        initial_object_poses=init_o,
        chunks_read=chunks,
        damage=damage,
        bytes_read=good_until,
        file_size=size,
    )


def recompute_hash(record: Record, covers: str | None = None) -> str:
    """``trajectory_sha256`` from the recorded poses (see ``world_server.trajhash``).

    ``covers`` is ``ticks`` or ``initial+ticks``; by default what the record's
    own hash covers, so the result is comparable to the world's summary.
    """
    covers = covers or record.hash_covers
    h = TrajectoryHash()
    if covers == "initial+ticks":
        if record.initial_robot_poses is None or record.initial_object_poses is None:
            raise ValueError("the record holds no t = 0 poses to hash")
        h.update(record.initial_robot_poses, record.initial_object_poses)
    elif covers != "ticks":
        raise ValueError(f"unknown hash coverage {covers!r}")
    for k in range(record.n_ticks):
        h.update(record.robot_poses[k], record.object_poses[k])
    return h.hexdigest()


#: The record's name in a run directory (``swarm run --out DIR``).
RUN_DIR_RECORD = "record.mcap"


def load(path: str) -> tuple[Record | None, str | None]:
    """For the subcommands: the record, or a one-line user message if it cannot be read.
    A run directory stands for the record in it."""
    if Path(path).is_dir():
        inner = Path(path) / RUN_DIR_RECORD
        if not inner.exists():
            return None, f"{path}: a directory with no {RUN_DIR_RECORD} in it"
        path = str(inner)
    try:
        return read_record(path), None
    except FileNotFoundError:
        return None, f"{path}: no such file"
    except IsADirectoryError:
        return None, f"{path}: is a directory, not a record"
    except PermissionError:
        return None, f"{path}: permission denied"
    except RecordError as exc:
        return None, str(exc)


# ---------------------------------------------------------------------------
# A fake run, for tests and for looking at the pictures before the controllers
# exist. It imitates the paper's circular shift (Sec. V, Fig. 5) kinematically:
# the leader steps forward by one spacing, both rows' tail guiders follow the
# outside of their row (following-in-contact) and curve in beside the leader
# (lining-up), the pusher closes up behind the objects (pushing). No physics.

DEMO_SCENARIO = """\
format = 1
name = "demo-two-rows"
description = "Synthetic record: a kinematic imitation of the circular shift"
max_time = 300.0

[world]
size = [7.0, 2.0]
dt = 0.05

[goal]
position = [6.3, 1.0]
radius = 0.4

[robot]
radius = 0.10
margin = 0.05

[formation]
leader = [2.0, 1.0]
heading = 0.0
guiders = 10

[[objects]]
radius = 0.14

[[objects]]
radius = 0.12

[[obstacles]]
box = { center = [4.6, 0.2], size = [1.0, 0.3] }
"""


@dataclass(frozen=True)
class DemoRun:
    """A fake run, as the world loop would hand it to its sinks."""

    scenario_text: str
    name: str
    robot_ids: tuple[str, ...]
    roles: tuple[str, ...]
    object_ids: tuple[str, ...]
    frames: tuple[Any, ...]
    """TickFrames, in tick order."""
    events: tuple[tuple[int, float, str, dict[str, Any]], ...]
    """(tick, time, kind, fields) the world loop reports, each right after that tick."""
    summary: dict[str, Any]


def _resample(points: list[tuple[float, float]], step: float) -> list[tuple[float, float]]:
    """Points every ``step`` m of arc length along a dense polyline, its first point left out."""
    pts = np.asarray(points, dtype=np.float64)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(1, int(round(arc[-1] / step)))
    at = np.linspace(0.0, arc[-1], n + 1)[1:]
    return list(zip(np.interp(at, arc, pts[:, 0]), np.interp(at, arc, pts[:, 1]), strict=True))


#: The fake run's robot radius, epsilon and speed (m, m, m/s), its objects' radii (m),
#: and where its leader starts (m).
_DEMO_R, _DEMO_EPS, _DEMO_SPEED = 0.10, 0.05, 0.25
_DEMO_RADII = (0.14, 0.12)
_DEMO_LEADER = (2.0, 1.0)
#: Row 1 on the leader's right (-y), row 2 on its left.
_DEMO_SIGN = {1: -1.0, 2: 1.0}


class _DemoShift:
    """The fake run as it is made: the team's poses and states, and the frames and
    events so far. Every step appends its ticks to ``frames``."""

    def __init__(self, guiders: int, dt: float, kill: str | None) -> None:
        self.dt, self.kill = dt, kill
        r, eps = _DEMO_R, _DEMO_EPS
        self.s = s = 2 * r + eps
        self.step = _DEMO_SPEED * dt
        m = guiders // 2
        x0, y0 = _DEMO_LEADER
        self.rows = {1: [f"G{k + 1}" for k in range(m)], 2: [f"G{m + k + 1}" for k in range(m)]}
        self.ids = ("L", "P", *self.rows[1], *self.rows[2])
        self.roles = ("leader", "pusher", *(["guider"] * guiders))
        self.index = {rid: i for i, rid in enumerate(self.ids)}
        self.pose = np.zeros((len(self.ids), 3))
        self.pose[0] = (x0, y0, 0.0)
        self.pose[1] = (x0 - (m - 1) * s, y0, 0.0)
        for row in (1, 2):
            for k, g in enumerate(self.rows[row]):
                self.pose[self.index[g]] = (x0 - k * s, y0 + _DEMO_SIGN[row] * s, 0.0)
        self.gap = gap = eps / 2
        radii = _DEMO_RADII
        o1 = r + radii[0] + gap
        self.obj = np.array(
            [[x0 - o1, y0, 0.0], [x0 - o1 - radii[0] - radii[1] - gap, y0, 0.0]]
        )
        self.initial = (self.pose.copy(), self.obj.copy())
        self.states = ["stop"] * len(self.ids)
        self.frames: list[Any] = []
        self.events: list[tuple[int, float, str, dict[str, Any]]] = []
        self.dead: set[str] = set()

    def now(self) -> float:
        return round((len(self.frames) + 1) * self.dt, 9)

    def emit(self, cmds: np.ndarray, radio: list[tuple[str, dict[str, Any]]]) -> None:
        self.frames.append(
            TickFrame(
                tick=len(self.frames),
                time=self.now(),
                robot_poses=self.pose.copy(),
                object_poses=self.obj.copy(),
                states=tuple(self.states),
                commands=cmds,
                radio=tuple(radio),
            )
        )

    def order(self, tail: str, state: str) -> None:
        """The event of the leader ordering ``tail`` into ``state``."""
        self.events.append(
            (len(self.frames), self.now(), "order", {"from": "L", "to": tail, "state": state})
        )

    def leader_says(self) -> tuple[str, dict[str, Any]]:
        return ("L", {"kind": "leader", "gamma": 0.0, "phi": 0.0, "state": self.states[0]})

    def trip(self, g: int, row: int, target_x: float) -> tuple[list[np.ndarray], int]:
        """A tail guider's poses round its row to the slot beside the leader at
        ``target_x``, and the index where lining-up starts."""
        s, step, y0 = self.s, self.step, _DEMO_LEADER[1]
        xa, ya = self.pose[g][0], self.pose[g][1]
        sg = _DEMO_SIGN[row]
        lane, slot = y0 + sg * 2 * s, y0 + sg * s
        # out round the tail: a quarter circle onto the outer lane, heading +x at its end
        out = [
            (
                xa + s + s * math.cos(math.pi - sg * math.pi / 2 * u),
                ya + s * math.sin(math.pi - sg * math.pi / 2 * u),
            )
            for u in np.linspace(0.0, 1.0, 60)
        ]
        out.append((target_x - s, lane))
        follow = _resample(out, step)
        c = (
            (target_x - s, lane),
            (target_x - 0.45 * s, lane),
            (target_x - 0.5 * s, slot),
            (target_x, slot),
        )
        land = [
            tuple(
                (1 - u) ** 3 * c[0][d]
                + 3 * (1 - u) ** 2 * u * c[1][d]
                + 3 * (1 - u) * u**2 * c[2][d]
                + u**3 * c[3][d]
                for d in (0, 1)
            )
            for u in np.linspace(0.0, 1.0, 80)
        ]
        landing = _resample(land, step)  # a cubic landing, tangent to +x like the VEDF's
        poses = []
        prev = (xa, ya)
        for p in follow + landing:
            poses.append(np.array([p[0], p[1], math.atan2(p[1] - prev[1], p[0] - prev[0])]))
            prev = p
        poses[-1][2] = 0.0
        return poses, len(follow)

    def cycle(self, cyc: int) -> None:
        """One circular shift: the leader moves on, both tails go round to beside it
        while the pusher closes up, and the tails become their rows' heads."""
        target = self.leader_moves_on()
        tails = self.order_tails(target)
        self.shift(tails, cyc)
        for row, tail, _, _ in tails:
            self.states[self.index[tail]] = "stop"
            self.rows[row].remove(tail)
            self.rows[row].insert(0, tail)
        self.states[1] = "stop"

    def leader_moves_on(self) -> float:
        """The leader has guiders on both sides (E1^L): it moves on by one spacing;
        returns where it stops."""
        self.states[0] = "moving-to-the-goal"
        n = int(round(self.s / self.step))
        for _ in range(n):
            cmds = np.zeros((len(self.ids), 2))
            cmds[0] = (_DEMO_SPEED, 0.0)
            self.pose[0][0] += self.s / n
            self.emit(cmds, [self.leader_says()])
        self.states[0] = "stop"
        return float(self.pose[0][0])

    def order_tails(self, target: float) -> list[tuple[int, str, list[np.ndarray], int]]:
        """Nothing beside the leader now (E2^L): it orders both tails to follow their
        rows (E1^G). Per row: (row, tail, its trip, where its lining-up starts)."""
        tails = []
        for row in (1, 2):
            while self.rows[row][-1] in self.dead:
                self.rows[row].pop()
            tail = self.rows[row][-1]
            path, lining = self.trip(self.index[tail], row, target)
            tails.append((row, tail, path, lining))
            self.order(tail, "following-in-contact")
            self.states[self.index[tail]] = "following-in-contact"
        return tails

    def shift(self, tails: list[tuple[int, str, list[np.ndarray], int]], cyc: int) -> None:
        """The tails' trips, tick by tick, the pusher closing up behind the objects;
        in the second cycle ``kill`` dies on the way."""
        p_start = float(self.pose[1][0])
        for k in range(max(len(p) for _, _, p, _ in tails)):
            cmds = np.zeros((len(self.ids), 2))
            radio = [self.leader_says()]
            for _, tail, path, lining in tails:
                self.tail_step(tail, path, lining, k, cmds, radio)
            self.pusher_step(p_start, cmds)
            kill = self.kill
            if kill is not None and cyc == 1 and k == 10 and kill not in self.dead:
                self.dead.add(kill)
                self.states[self.index[kill]] = "dead"
                self.events.append((len(self.frames), self.now(), "kill", {"robot": kill}))
            self.emit(cmds, radio)

    def tail_step(
        self, tail: str, path: list[np.ndarray], lining: int, k: int, cmds: np.ndarray,
        radio: list[tuple[str, dict[str, Any]]],
    ) -> None:
        """Tick ``k`` of a tail's trip."""
        i = self.index[tail]
        if k == lining:  # near p1 / p2 (E2^G): the leader orders lining-up
            self.states[i] = "lining-up"
            self.order(tail, "lining-up")
            radio.append(("L", {"kind": "order", "to": tail, "state": "lining-up"}))
        if k < len(path):
            d = path[k] - self.pose[i]
            self.pose[i] = path[k]
            cmds[i] = (math.hypot(d[0], d[1]) / self.dt, math.remainder(d[2], math.tau) / self.dt)
        else:
            self.states[i] = "stop"

    def pusher_step(self, p_start: float, cmds: np.ndarray) -> None:
        """The pusher's sides opened when the tails left (E2^P): it pushes one spacing
        on from ``p_start``, a step a tick, the objects rolling ahead of it."""
        pose, obj, radii, gap = self.pose, self.obj, _DEMO_RADII, self.gap
        if pose[1][0] < p_start + self.s - 1e-9:
            self.states[1] = "pushing"
            dx = min(self.step, p_start + self.s - pose[1][0])
            pose[1][0] += dx
            cmds[1] = (dx / self.dt, 0.0)
            old = obj[:, 0].copy()
            obj[1, 0] = max(obj[1, 0], pose[1][0] + _DEMO_R + radii[1] + gap)
            obj[0, 0] = max(obj[0, 0], obj[1, 0] + radii[0] + radii[1] + gap)
            obj[:, 2] -= (obj[:, 0] - old) / np.array(radii)  # rolling
        else:
            self.states[1] = "stop"

    def finish(self) -> DemoRun:
        """The run's success and its summary, as the world loop would give them."""
        t_end = self.frames[-1].time
        self.events.append(
            (len(self.frames) - 1, t_end, "success", {"objects_in_goal": len(self.obj)})
        )
        # As the world loop does: the t = 0 poses the scenario resolves to, then every tick.
        h = TrajectoryHash()
        h.update(*(initial_poses(DEMO_SCENARIO, self.ids, ("O1", "O2")) or self.initial))
        for f in self.frames:
            h.update(f.robot_poses, f.object_poses)
        summary = {
            "success": True,
            "reason": "every object within the goal radius",
            "time": t_end,
            "ticks": len(self.frames),
            "trajectory_sha256": h.hexdigest(),
            "dropped_packets": {"malformed": 0, "stale": 3, "timeouts": 0},
        }
        return DemoRun(
            DEMO_SCENARIO,
            "demo-two-rows",
            self.ids,
            self.roles,
            ("O1", "O2"),
            tuple(self.frames),
            tuple(self.events),
            summary,
        )


def demo_run(
    cycles: int = 19, guiders: int = 10, dt: float = 0.05, kill: str | None = None
) -> DemoRun:
    """The fake run: ``cycles`` shifts of the formation. ``kill`` names a guider
    that dies (state ``dead``, its body stays put) during the second cycle; it
    must not be a row's tail then (G3 is safe)."""
    shift = _DemoShift(guiders, dt, kill)
    for cyc in range(cycles):
        shift.cycle(cyc)
    return shift.finish()


def feed(sink: Any, run: DemoRun, *, close: bool = True) -> None:
    """Hand ``run`` to a sink (a recorder, a live view) as the world loop would."""
    sink.start(run.scenario_text, run.name, run.robot_ids, run.roles, run.object_ids)
    pending = list(run.events)
    for f in run.frames:
        sink.tick(f)
        while pending and pending[0][0] <= f.tick:
            _, t, kind, fields = pending.pop(0)
            sink.event(t, kind, fields)
    for _, t, kind, fields in pending:
        sink.event(t, kind, fields)
    if close:
        sink.close(run.summary)


def write_demo_record(path: str | Path, **kwargs: Any) -> DemoRun:
    """Write :func:`demo_run` through the real recorder; returns the run written."""
    from world_server.recorder import McapRecorder

    run = demo_run(**kwargs)
    feed(McapRecorder(path), run)
    return run


def main(argv: list[str] | None = None) -> int:
    """``python -m swarm_tools.record demo OUT.mcap``: write the fake run, to look at."""
    import argparse

    p = argparse.ArgumentParser(prog="python -m swarm_tools.record")
    p.add_argument("what", choices=["demo"])
    p.add_argument("out")
    p.add_argument("--cycles", type=int, default=19)
    p.add_argument("--kill", default=None, metavar="GUIDER")
    a = p.parse_args(argv)
    run = write_demo_record(a.out, cycles=a.cycles, kill=a.kill)
    print(f"{a.out}: {len(run.frames)} ticks, {run.frames[-1].time:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

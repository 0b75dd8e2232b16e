"""The wire format: one msgpack map per robot per tick each way.

``sense`` (world to robot)::

    {"ver": 1, "tick": int, "time": float, "ranges": [float...],
     "nbrs": [[id, distance, bearing]...], "heading": float,
     "odom": [v, omega], "inbox": [[sender, payload]...],
     "pose": [x, y, theta] | nil,
     "beacon": float,                       # only for a method that has it
     "objs": [[id, distance, bearing]...]}  # likewise

``beacon`` (``SensePacket.goal_bearing``) and ``objs``
(``SensePacket.objects``) are a method's priors (``METHOD_PRIORS`` in
``robot_agent.interfaces``): a packet of a method without them leaves the
keys out, so the paper's method's packets are the same bytes as before they
existed.

``act`` (robot to world)::

    {"ver": 1, "id": str, "tick": int, "v": float, "omega": float,
     "outbox": [payload...], "state": str}

Every packet is validated on receipt. A bad one raises :class:`PacketError`
whose ``kind`` says why (``malformed``, ``version``, ``missing``,
``nonfinite``, ``unknown_id``, ``stale``); receivers drop it, count it by kind
and log each kind once. Nothing here raises anything else on bad input.

Two decoders, one judgement. The typed decoder (``msgspec`` structs, in C)
decodes and type-checks a packet in one pass. It refers to the reference
validator (``_judge_*``, the field-by-field Python checks) every packet it
refuses, so that a drop is named by the same kind as ever, and every packet
that may hold a non-finite number (:func:`_suspect`). A packet the typed
decoder accepts is one the reference validator accepts, with the same values,
except that maps nested inside a radio payload may have keys other than
strings (the reference refuses them as ``malformed``; nothing reads them).
Bad packets are rare, so they alone pay for the Python checks.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Annotated, Any, TypeVar

import msgpack
import msgspec

from robot_agent.interfaces import (
    DEFAULT_METHOD,
    METHODS,
    AgentConfig,
    Message,
    Neighbour,
    ObjectSighting,
    Payload,
    Pose,
    RobotParams,
    SensePacket,
    StaticMap,
    TeamMember,
)

VERSION = 1

#: Drop kinds, in the order summaries list them.
DROP_KINDS = ("malformed", "version", "missing", "nonfinite", "unknown_id", "stale")

#: Largest packet a receiver unpacks, bytes; a bigger one is malformed.
MAX_PACKET = 1 << 20

_isfinite = math.isfinite

_R = TypeVar("_R")


class PacketError(ValueError):
    """A received packet that must be dropped; ``kind`` is one of DROP_KINDS."""

    def __init__(self, kind: str, detail: str) -> None:
        super().__init__(f"{kind}: {detail}")
        self.kind = kind
        self.detail = detail


@dataclass(frozen=True, slots=True)
class ActPacket:
    """A robot's answer to one sense packet."""

    robot_id: str
    tick: int
    """The tick of the sense packet this answers."""
    v: float
    """m/s."""
    omega: float
    """rad/s."""
    outbox: tuple[Payload, ...]
    """Radio payloads to broadcast to robots within comm_range next tick."""
    state: str
    """FSM state name, for monitoring."""


_packer = msgpack.Packer(use_bin_type=True)


def _enc_hook(obj: Any) -> Any:
    """What msgpack-python packed and msgspec does not: subclasses of float
    (``numpy.float64``) and mappings that are not dicts."""
    if isinstance(obj, float):
        return float(obj)
    if isinstance(obj, Mapping):
        return dict(obj)
    raise TypeError(f"cannot encode an object of type {type(obj).__name__}")


def _no_ext_hook(code: int, data: memoryview) -> Any:
    raise ValueError(f"msgpack extension type {code}")


_encoder = msgspec.msgpack.Encoder(enc_hook=_enc_hook)

_Tick = Annotated[int, msgspec.Meta(ge=0)]


class _SenseWire(msgspec.Struct, omit_defaults=True):
    """A sense packet as the typed decoder reads it (the module docstring's map).
    The optional priors are left out of the encoding when ``None``."""

    ver: int
    tick: _Tick
    time: float
    ranges: tuple[float, ...]
    nbrs: tuple[Neighbour, ...]
    heading: float
    odom: tuple[float, float]
    inbox: tuple[Message, ...]
    pose: tuple[float, float, float] | None
    beacon: float | None = None
    objs: tuple[ObjectSighting, ...] | None = None


class _ActWire(msgspec.Struct):
    """An act packet as the typed decoder reads it."""

    ver: int
    id: str
    tick: _Tick
    v: float
    omega: float
    outbox: tuple[dict[str, Any], ...]
    state: str


_sense_decoder = msgspec.msgpack.Decoder(_SenseWire, ext_hook=_no_ext_hook)
_act_decoder = msgspec.msgpack.Decoder(_ActWire, ext_hook=_no_ext_hook)


#: Where a non-finite float could be in a msgpack packet: a float64 (0xcb) or
#: float32 (0xca) whose exponent bits are all ones (NaN, +inf, -inf). A packet
#: without a match holds no non-finite number anywhere, so the per-value walk
#: (:func:`_payload_ok`) runs only on packets that match; a match inside other
#: bytes is only a false alarm that costs the walk.
_NONFINITE_CANDIDATE = re.compile(rb"\xcb[\x7f\xff][\xf0-\xff]|\xca[\x7f\xff][\x80-\xff]")


#: Maps a float marker (0xca, 0xcb) to ``A``, a byte an all-ones exponent
#: starts with (0x7f, 0xff) to ``B``, any other byte to ``C``: a packet whose
#: translation holds no ``AB`` holds no non-finite float.
_MARKERS = bytes(65 if b in (0xCA, 0xCB) else 66 if b in (0x7F, 0xFF) else 67
                 for b in range(256))


def _suspect(data: bytes) -> bool:
    """Whether ``data`` may hold a non-finite float: a byte-level search first
    (:data:`_MARKERS`, a few microseconds), then :data:`_NONFINITE_CANDIDATE`
    only where that finds a candidate."""
    if b"AB" in data.translate(_MARKERS):
        return _NONFINITE_CANDIDATE.search(data) is not None
    return False


def _no_ext(code: int, data: bytes) -> Any:
    raise ValueError(f"msgpack extension type {code}")


def _unpack(data: bytes) -> Mapping[str, Any]:
    if len(data) > MAX_PACKET:
        raise PacketError("malformed", f"packet of {len(data)} bytes exceeds {MAX_PACKET}")
    try:
        obj = msgpack.unpackb(data, raw=False, strict_map_key=True, use_list=True,
                              ext_hook=_no_ext)
    except Exception as exc:  # msgpack raises a zoo of types on garbage
        raise PacketError("malformed", f"not msgpack ({type(exc).__name__})") from None
    if not isinstance(obj, dict):
        raise PacketError("malformed", "not a map")
    ver = obj.get("ver")
    if ver != VERSION:
        raise PacketError("version", f"version {ver!r}, expected {VERSION}")
    return obj


def _field(obj: Mapping[str, Any], name: str) -> Any:
    try:
        return obj[name]
    except KeyError:
        raise PacketError("missing", f"no field {name!r}") from None


def _num(obj: Mapping[str, Any], name: str) -> float:
    x = _field(obj, name)
    if type(x) is float:
        if not _isfinite(x):
            raise PacketError("nonfinite", f"{name} is {x}")
        return x
    if type(x) is int:
        return float(x)
    raise PacketError("malformed", f"{name} is not a number")


def _tick(obj: Mapping[str, Any]) -> int:
    t = _field(obj, "tick")
    if type(t) is not int or t < 0:
        raise PacketError("malformed", "tick is not a non-negative int")
    return t


def _floats(seq: Any, name: str) -> tuple[float, ...]:
    if type(seq) is not list:
        raise PacketError("malformed", f"{name} is not a list")
    t = tuple(seq)
    # Fast path: all floats and their sum finite (NaN and inf propagate into a sum).
    if all(type(x) is float for x in t) and _isfinite(sum(t)):
        return t
    out = []
    for x in t:
        if type(x) is float:
            if not _isfinite(x):
                raise PacketError("nonfinite", f"{name} holds {x}")
            out.append(x)
        elif type(x) is int:
            out.append(float(x))
        else:
            raise PacketError("malformed", f"{name} holds a non-number")
    return tuple(out)


def _payload_ok(p: Any) -> bool:
    """True if every float anywhere in ``p`` is finite.

    Payloads may hold any plain msgpack value (maps, lists, str, bytes, ints,
    floats, bools, nil); extension types are already refused by the decoder.
    Iterative, and only run on packets where :data:`_NONFINITE_CANDIDATE`
    matches, so a packet is judged the same whichever path it takes.
    """
    stack = [p]
    pop, push = stack.pop, stack.append
    while stack:
        x = pop()
        t = type(x)
        if t is dict:
            x = x.values()
        elif t is not list:
            if t is float and x - x != 0.0:  # nan - nan and inf - inf are nan
                return False
            continue
        for v in x:
            tv = type(v)
            if tv is float:
                if v - v != 0.0:
                    return False
            elif tv is dict or tv is list:
                push(v)
    return True


# ---------------------------------------------------------------- sense


def encode_sense(p: SensePacket) -> bytes:
    ranges = p.ranges if type(p.ranges) is tuple else tuple(p.ranges)
    nbrs = p.neighbours
    if not all(type(n) is Neighbour for n in nbrs):
        nbrs = tuple(Neighbour(n.id, n.distance, n.bearing) for n in nbrs)
    inbox = p.inbox
    if not all(type(m) is Message for m in inbox):
        inbox = tuple(Message(m.sender, m.payload) for m in inbox)
    pose = None if p.pose is None else (p.pose.x, p.pose.y, p.pose.theta)
    objs = p.objects
    if objs is not None and not all(type(o) is ObjectSighting for o in objs):
        objs = tuple(ObjectSighting(o.id, o.distance, o.bearing) for o in objs)
    return _encoder.encode(_SenseWire(VERSION, p.tick, p.time, ranges, nbrs, p.heading,
                                      (p.v, p.omega), inbox, pose, p.goal_bearing, objs))


def decode_sense(data: bytes) -> SensePacket:
    """Decode and validate a sense packet (typed, in C; see the module docstring)."""
    if len(data) > MAX_PACKET or _suspect(data):
        return _judge_sense(data)
    try:
        w = _sense_decoder.decode(data)
    except Exception:  # the reference validator names the kind
        return _judge_sense(data)
    if w.ver != VERSION:
        raise PacketError("version", f"version {w.ver!r}, expected {VERSION}")
    odom, pose = w.odom, w.pose
    return SensePacket(w.tick, w.time, w.ranges, w.nbrs, w.heading, odom[0], odom[1], w.inbox,
                       None if pose is None else Pose(*pose), w.beacon, w.objs)


def _judge_sense(data: bytes) -> SensePacket:
    """The reference validator of a sense packet: raises the kind of what is wrong."""
    obj = _unpack(data)
    suspect = _NONFINITE_CANDIDATE.search(data) is not None
    tick = _tick(obj)
    time = _num(obj, "time")
    ranges = _floats(_field(obj, "ranges"), "ranges")
    nbrs = _judge_ranged(_field(obj, "nbrs"), "nbrs", Neighbour)
    heading = _num(obj, "heading")
    odom = _floats(_field(obj, "odom"), "odom")
    if len(odom) != 2:
        raise PacketError("malformed", "odom is not [v, omega]")
    inbox_raw = _field(obj, "inbox")
    if not isinstance(inbox_raw, list):
        raise PacketError("malformed", "inbox is not a list")
    inbox = []
    for m in inbox_raw:
        if not (isinstance(m, list) and len(m) == 2 and type(m[0]) is str and type(m[1]) is dict):
            raise PacketError("malformed", "inbox entry is not [sender, payload]")
        if suspect and not _payload_ok(m[1]):
            raise PacketError("nonfinite", "inbox payload holds a non-finite number")
        inbox.append(Message(m[0], m[1]))
    pose_raw = _field(obj, "pose")
    pose = None
    if pose_raw is not None:
        xyz = _floats(pose_raw, "pose")
        if len(xyz) != 3:
            raise PacketError("malformed", "pose is not [x, y, theta]")
        pose = Pose(*xyz)
    beacon = _num(obj, "beacon") if obj.get("beacon") is not None else None
    return SensePacket(
        tick=tick,
        time=time,
        ranges=ranges,
        neighbours=nbrs,
        heading=heading,
        v=odom[0],
        omega=odom[1],
        inbox=tuple(inbox),
        pose=pose,
        goal_bearing=beacon,
        objects=_judge_sightings(obj.get("objs")),
    )


def _judge_sightings(raw: Any) -> tuple[ObjectSighting, ...] | None:
    """The ``objs`` field of a sense packet, checked as ``nbrs`` is (absent: ``None``)."""
    if raw is None:
        return None
    return _judge_ranged(raw, "objs", ObjectSighting)


def _judge_ranged(raw: Any, name: str, make: Callable[[str, float, float], _R]) -> tuple[_R, ...]:
    """A list of ``[id, distance, bearing]`` entries (``nbrs``, ``objs``), each made
    into ``make(id, distance, bearing)``; raises the kind of what is wrong."""
    if not isinstance(raw, list):
        raise PacketError("malformed", f"{name} is not a list")
    out = []
    for n in raw:
        if type(n) is not list or len(n) != 3 or type(n[0]) is not str:
            raise PacketError("malformed", f"{name} entry is not [id, distance, bearing]")
        rid, d, b = n
        if type(d) is not float or type(b) is not float or not _isfinite(d + b):
            d, b = _floats(n[1:], name)
        out.append(make(rid, d, b))
    return tuple(out)


# ---------------------------------------------------------------- act


def encode_act(a: ActPacket) -> bytes:
    # msgpack-python, not msgspec: it refuses what a payload may not hold (a set,
    # a dataclass), where msgspec would encode it.
    return _packer.pack(
        {
            "ver": VERSION,
            "id": a.robot_id,
            "tick": a.tick,
            "v": a.v,
            "omega": a.omega,
            "outbox": [dict(p) for p in a.outbox],
            "state": a.state,
        }
    )


def decode_act(
    data: bytes, known_ids: Mapping[str, Any] | frozenset[str] | None = None
) -> ActPacket:
    """Decode and validate an act packet (typed, in C). ``known_ids`` rejects unknown senders."""
    if len(data) > MAX_PACKET or _suspect(data):
        return _judge_act(data, known_ids)
    try:
        w = _act_decoder.decode(data)
    except Exception:  # the reference validator names the kind
        return _judge_act(data, known_ids)
    if w.ver != VERSION:
        raise PacketError("version", f"version {w.ver!r}, expected {VERSION}")
    rid = w.id
    if known_ids is not None and rid not in known_ids:
        raise PacketError("unknown_id", f"robot id {rid[:32]!r} is not in this run")
    return ActPacket(rid, w.tick, w.v, w.omega, w.outbox, w.state)


def _judge_act(data: bytes, known_ids: Mapping[str, Any] | frozenset[str] | None
               ) -> ActPacket:
    """The reference validator of an act packet: raises the kind of what is wrong."""
    obj = _unpack(data)
    rid = _field(obj, "id")
    if type(rid) is not str:
        raise PacketError("malformed", "id is not a string")
    if known_ids is not None and rid not in known_ids:
        raise PacketError("unknown_id", f"robot id {rid[:32]!r} is not in this run")
    tick = _tick(obj)
    v = _num(obj, "v")
    omega = _num(obj, "omega")
    outbox = _field(obj, "outbox")
    if not isinstance(outbox, list) or not all(type(p) is dict for p in outbox):
        raise PacketError("malformed", "outbox is not a list of maps")
    if _NONFINITE_CANDIDATE.search(data) is not None and not _payload_ok(outbox):
        raise PacketError("nonfinite", "outbox holds a non-finite number")
    state = _field(obj, "state")
    if type(state) is not str:
        raise PacketError("malformed", "state is not a string")
    return ActPacket(rid, tick, v, omega, tuple(outbox), state)


# ---------------------------------------------------------------- config


def encode_config(c: AgentConfig) -> bytes:
    d = asdict(c)
    d["ver"] = VERSION
    return _packer.pack(d)


def decode_config(data: bytes) -> AgentConfig:
    obj = _unpack(data)
    try:
        r = obj["robot"]
        robot = RobotParams(**{**r, "sensor_angles": tuple(r["sensor_angles"])})
        smap = obj.get("static_map")
        static_map = None
        if smap is not None:
            static_map = StaticMap(
                size=tuple(smap["size"]),  # type: ignore[arg-type]
                obstacles=tuple(tuple(tuple(v) for v in poly) for poly in smap["obstacles"]),  # type: ignore[misc]
                goal=tuple(smap["goal"]),  # type: ignore[arg-type]
                goal_radius=smap["goal_radius"],
            )
        return AgentConfig(
            run=obj["run"],
            robot_id=obj["robot_id"],
            role=obj["role"],
            dt=obj["dt"],
            robot=robot,
            team=tuple(TeamMember(**m) for m in obj["team"]),
            object_radii=tuple(obj["object_radii"]),
            static_map=static_map,
            gains=obj.get("gains"),
            method=_method(obj.get("method", DEFAULT_METHOD)),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise PacketError("malformed", f"config: {exc}") from None


def _method(m: Any) -> str:
    if not isinstance(m, str) or m not in METHODS:
        raise ValueError(f"method {m!r} is not one of {', '.join(METHODS)}")
    return m


def sequence_ok(outbox: Sequence[Payload]) -> bool:
    """True if an outbox is a sequence of valid payload maps."""
    return all(isinstance(p, Mapping) for p in outbox) and _payload_ok([dict(p) for p in outbox])

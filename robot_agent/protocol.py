"""The wire format: one msgpack map per robot per tick each way.

``sense`` (world to robot)::

    {"ver": 1, "tick": int, "time": float, "ranges": [float...],
     "nbrs": [[id, distance, bearing]...], "heading": float,
     "odom": [v, omega], "inbox": [[sender, payload]...],
     "pose": [x, y, theta] | nil}

``act`` (robot to world)::

    {"ver": 1, "id": str, "tick": int, "v": float, "omega": float,
     "outbox": [payload...], "state": str}

Every packet is validated on receipt. A bad one raises :class:`PacketError`
whose ``kind`` says why (``malformed``, ``version``, ``missing``,
``nonfinite``, ``unknown_id``, ``stale``); receivers drop it, count it by kind
and log each kind once. Nothing here raises anything else on bad input.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import msgpack

from robot_agent.interfaces import (
    AgentConfig,
    Message,
    Neighbour,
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


#: Where a non-finite float could be in a msgpack packet: a float64 (0xcb) or
#: float32 (0xca) whose exponent bits are all ones (NaN, +inf, -inf). A packet
#: without a match holds no non-finite number anywhere, so the per-value walk
#: (:func:`_payload_ok`) runs only on packets that match; a match inside other
#: bytes is only a false alarm that costs the walk.
_NONFINITE_CANDIDATE = re.compile(rb"\xcb[\x7f\xff][\xf0-\xff]|\xca[\x7f\xff][\x80-\xff]")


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
    return _packer.pack(
        {
            "ver": VERSION,
            "tick": p.tick,
            "time": p.time,
            "ranges": list(p.ranges),
            "nbrs": [[n.id, n.distance, n.bearing] for n in p.neighbours],
            "heading": p.heading,
            "odom": [p.v, p.omega],
            "inbox": [[m.sender, m.payload] for m in p.inbox],
            "pose": None if p.pose is None else [p.pose.x, p.pose.y, p.pose.theta],
        }
    )


def decode_sense(data: bytes) -> SensePacket:
    obj = _unpack(data)
    suspect = _NONFINITE_CANDIDATE.search(data) is not None
    tick = _tick(obj)
    time = _num(obj, "time")
    ranges = _floats(_field(obj, "ranges"), "ranges")
    nbrs_raw = _field(obj, "nbrs")
    if not isinstance(nbrs_raw, list):
        raise PacketError("malformed", "nbrs is not a list")
    nbrs = []
    for n in nbrs_raw:
        if type(n) is not list or len(n) != 3 or type(n[0]) is not str:
            raise PacketError("malformed", "nbrs entry is not [id, distance, bearing]")
        rid, d, b = n
        if type(d) is not float or type(b) is not float or not _isfinite(d + b):
            d, b = _floats(n[1:], "nbrs")
        nbrs.append(Neighbour(rid, d, b))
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
    return SensePacket(
        tick=tick,
        time=time,
        ranges=ranges,
        neighbours=tuple(nbrs),
        heading=heading,
        v=odom[0],
        omega=odom[1],
        inbox=tuple(inbox),
        pose=pose,
    )


# ---------------------------------------------------------------- act


def encode_act(a: ActPacket) -> bytes:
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
    """Decode and validate an act packet. ``known_ids`` rejects unknown senders."""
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
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise PacketError("malformed", f"config: {exc}") from None


def sequence_ok(outbox: Sequence[Payload]) -> bool:
    """True if an outbox is a sequence of valid payload maps."""
    return all(isinstance(p, Mapping) for p in outbox) and _payload_ok([dict(p) for p in outbox])

"""The monitoring packets a run publishes for viewers, and a replay republishes.

``state`` (on :func:`robot_agent.keys.state_key`, once per tick)::

    {"ver": 1, "tick": int, "time": float,
     "robots": [[x, y, theta]...], "objects": [[x, y, theta]...],
     "states": [str...], "commands": [[v, omega]...]}

Robots and objects are in scenario order, poses in the map frame (m, rad),
commands the (v, omega) applied that tick (m/s, rad/s). Floats are msgpack
float64, so poses arrive bit-exact.

``event`` (on :func:`robot_agent.keys.event_key`)::

    {"ver": 1, "time": float, "kind": str, ...fields}

``kind`` is for instance ``state`` (fields ``robot``, ``from``, ``to``),
``order``, ``kill``, ``drop`` or ``success``; the fields are the world's.

Decoders validate once, here, and raise :class:`MonitorPacketError` (a
``ValueError``) on anything malformed; they raise nothing else.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import msgpack
import numpy as np

from world_server.sink import TickFrame

VERSION = 1

#: Largest packet a decoder unpacks, bytes.
MAX_PACKET = 1 << 22

#: Field names an event's own fields may not use.
RESERVED = ("ver", "time", "kind")


class MonitorPacketError(ValueError):
    """A monitoring packet that cannot be decoded; ``str()`` says why."""


@dataclass(frozen=True, slots=True)
class EventPacket:
    time: float
    """Simulated seconds."""
    kind: str
    fields: Mapping[str, Any]
    """Everything else the event carried."""


def _poses(arr: np.ndarray, width: int) -> list[list[float]]:
    a = np.asarray(arr, dtype=np.float64).reshape(-1, width)
    return a.tolist()  # Python floats: msgpack packs them as float64


def encode_state(frame: TickFrame) -> bytes:
    """One tick's monitoring packet; the radio traffic is not included."""
    return msgpack.packb(
        {
            "ver": VERSION,
            "tick": int(frame.tick),
            "time": float(frame.time),
            "robots": _poses(frame.robot_poses, 3),
            "objects": _poses(frame.object_poses, 3),
            "states": list(frame.states),
            "commands": _poses(frame.commands, 2),
        },
        use_bin_type=True,
    )


def _unpack(data: bytes) -> dict[str, Any]:
    if len(data) > MAX_PACKET:
        raise MonitorPacketError(f"packet of {len(data)} bytes is larger than {MAX_PACKET}")
    try:
        obj = msgpack.unpackb(bytes(data), raw=False, strict_map_key=True)
    except (ValueError, msgpack.ExtraData, msgpack.FormatError, msgpack.StackError) as exc:
        raise MonitorPacketError(f"not msgpack: {exc}") from exc
    if not isinstance(obj, dict):
        raise MonitorPacketError("not a msgpack map")
    if obj.get("ver") != VERSION:
        raise MonitorPacketError(f"version {obj.get('ver')!r}, expected {VERSION}")
    return obj


def _array(obj: dict[str, Any], name: str, width: int) -> np.ndarray:
    rows = obj.get(name)
    if not isinstance(rows, list):
        raise MonitorPacketError(f"{name}: missing or not a list")
    try:
        arr = np.array(rows, dtype=np.float64).reshape(len(rows), width)
    except (TypeError, ValueError) as exc:
        raise MonitorPacketError(f"{name}: not a list of {width}-float rows") from exc
    return arr


def _time(obj: dict[str, Any]) -> float:
    t = obj.get("time")
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
        raise MonitorPacketError(f"time: {t!r} is not a finite number")
    return float(t)


def decode_state(data: bytes) -> TickFrame:
    """The :class:`TickFrame` a state packet carries (its ``radio`` is empty)."""
    obj = _unpack(data)
    tick = obj.get("tick")
    if isinstance(tick, bool) or not isinstance(tick, int):
        raise MonitorPacketError(f"tick: {tick!r} is not an int")
    robots = _array(obj, "robots", 3)
    commands = _array(obj, "commands", 2)
    states = obj.get("states")
    if not isinstance(states, list) or not all(isinstance(s, str) for s in states):
        raise MonitorPacketError("states: not a list of strings")
    if not len(states) == len(robots) == len(commands):
        raise MonitorPacketError(
            f"{len(robots)} robots, {len(states)} states, {len(commands)} commands"
        )
    return TickFrame(
        tick=tick,
        time=_time(obj),
        robot_poses=robots,
        object_poses=_array(obj, "objects", 3),
        states=tuple(states),
        commands=commands,
        radio=(),
    )


def encode_event(time: float, kind: str, fields: Mapping[str, Any]) -> bytes:
    """An event packet; ``fields`` must be msgpack-able and avoid :data:`RESERVED` names."""
    clash = [k for k in fields if k in RESERVED]
    if clash:
        raise ValueError(f"event fields may not be named {clash}")
    return msgpack.packb(
        {"ver": VERSION, "time": float(time), "kind": str(kind), **fields}, use_bin_type=True
    )


def decode_event(data: bytes) -> EventPacket:
    obj = _unpack(data)
    kind = obj.get("kind")
    if not isinstance(kind, str):
        raise MonitorPacketError(f"kind: {kind!r} is not a string")
    t = _time(obj)
    fields = {k: v for k, v in obj.items() if k not in RESERVED}
    return EventPacket(time=t, kind=kind, fields=fields)

"""The tracker contract: what an overhead tracking system publishes, and what
the gateway makes of it.

A tracking system (an overhead camera with ArUco tags, a motion-capture
system, or the world server standing in for one) publishes every robot's
pose on ``keys.tracker_key(run, id)`` = ``swarm/<run>/tracker/<id>/pose``,
one msgpack map per robot per frame::

    {"ver": 1, "id": str, "stamp": float, "x": float, "y": float, "theta": float}

``stamp`` is the tracker's clock when the frame was taken (s; any epoch, only
differences are used), ``x``, ``y`` m and ``theta`` rad in the map frame of
``robot_agent.interfaces`` (origin at the arena's lower-left corner, x right,
y up, theta counter-clockwise from +x). Publish at 10 Hz or more; the gateway
stops its robot when its own pose is older than its tracker timeout.

From the latest poses :class:`TrackerView` gives a robot its heading, a
virtual range-and-bearing reading of the robots within ``neighbour_range``,
the radio's reach (``comm_range``) and, for the leader only, its pose.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import msgpack

from robot_agent.interfaces import Neighbour, Pose

VERSION = 1


class TrackerError(ValueError):
    pass


@dataclass(frozen=True, slots=True)
class TrackedPose:
    id: str
    stamp: float
    """Tracker clock when the frame was taken, s."""
    pose: Pose


def encode_pose(robot_id: str, stamp: float, x: float, y: float, theta: float) -> bytes:
    return msgpack.packb({"ver": VERSION, "id": robot_id, "stamp": float(stamp), "x": float(x),
                          "y": float(y), "theta": float(theta)})


def decode_pose(data: bytes) -> TrackedPose:
    try:
        obj: Any = msgpack.unpackb(data, raw=False)
    except Exception:
        raise TrackerError("not msgpack") from None
    if not isinstance(obj, dict) or obj.get("ver") != VERSION:
        raise TrackerError("not a version-1 tracker pose")
    try:
        rid = obj["id"]
        vals = [float(obj[k]) for k in ("stamp", "x", "y", "theta")]
    except (KeyError, TypeError, ValueError):
        raise TrackerError("needs id, stamp, x, y, theta") from None
    if type(rid) is not str or not all(math.isfinite(v) for v in vals):
        raise TrackerError("bad id or a non-finite number")
    return TrackedPose(rid, vals[0], Pose(vals[1], vals[2], vals[3]))


#: Tracker frames averaged per robot. A camera's frame-to-frame jitter in
#: position reads, to a controller, as motion: at 20 Hz, 1 mm of jitter is
#: 2 cm/s. Measured on paper-epuck-experiment against emulators: with 1 mm
#: of noise and no averaging the first guider never finished following in
#: contact (G3, 40 s); averaging 5 frames halves the jitter for 0.1 s of lag.
SMOOTHING = 5


class TrackerView:
    """The latest tracked poses of every robot, as one robot's gateway sees them:
    each robot's pose is the mean of its last ``smoothing`` frames.

    ``update`` is called from the transport's thread with the receive time on
    the gateway's monotonic clock; the queries are called from the period.
    """

    def __init__(self, robot_id: str, neighbour_range: float, comm_range: float,
                 smoothing: int = SMOOTHING) -> None:
        self.robot_id = robot_id
        self.neighbour_range = neighbour_range
        self.comm_range = comm_range
        self.smoothing = max(1, smoothing)
        self._poses: dict[str, tuple[float, Pose]] = {}
        self._frames: dict[str, deque[Pose]] = {}
        self.received = 0

    def update(self, tp: TrackedPose, now: float) -> None:
        frames = self._frames.setdefault(tp.id, deque(maxlen=self.smoothing))
        frames.append(tp.pose)
        if len(frames) == 1:
            pose = tp.pose
        else:
            k = len(frames)
            pose = Pose(sum(p.x for p in frames) / k, sum(p.y for p in frames) / k,
                        math.atan2(sum(math.sin(p.theta) for p in frames),
                                   sum(math.cos(p.theta) for p in frames)))
        self._poses[tp.id] = (now, pose)
        self.received += 1

    def own(self, now: float, timeout: float) -> Pose | None:
        """This robot's pose, or None if none came in the last ``timeout`` s."""
        got = self._poses.get(self.robot_id)
        if got is None or now - got[0] > timeout:
            return None
        return got[1]

    def others(self, now: float, timeout: float) -> dict[str, Pose]:
        return {rid: p for rid, (t, p) in self._poses.items()
                if rid != self.robot_id and now - t <= timeout}

    def neighbours(self, me: Pose, others: dict[str, Pose]) -> tuple[Neighbour, ...]:
        """Virtual range and bearing: robots within ``neighbour_range``, id order."""
        out = []
        for rid in sorted(others):
            p = others[rid]
            dx, dy = p.x - me.x, p.y - me.y
            d = math.hypot(dx, dy)
            if d <= self.neighbour_range:
                out.append(Neighbour(rid, d, math.remainder(math.atan2(dy, dx) - me.theta,
                                                            math.tau)))
        return tuple(out)

    def in_reach(self, me: Pose, others: dict[str, Pose]) -> set[str]:
        """Robots whose radio this one hears: centres within ``comm_range``."""
        return {rid for rid, p in others.items()
                if math.hypot(p.x - me.x, p.y - me.y) <= self.comm_range}

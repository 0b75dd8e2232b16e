"""The hardware gateway's period: driver reading in, SensePacket to the
unchanged controller, wheel command and radio outbox out.

Per period (the wall clock; ``robot_agent.gateway_link`` paces it):

1. ``driver.read()``: raw proximity and step counters;
2. the range ring from the calibration, odometry (v, omega) from the step
   counters over the time between readings;
3. heading, neighbours, the radio's reach and the leader's pose from the
   tracker (:class:`~robot_agent.hardware.tracker.TrackerView`), or, without
   a tracker, heading and pose dead-reckoned from the steps (no neighbours,
   every radio message delivered);
4. the same :class:`~robot_agent.runtime.AgentRuntime` as a simulated robot
   steps the controller on the encoded packet;
5. ``driver.drive()`` with the command turned into wheel steps/s.

The robot is stopped (``driver.stop()``) whenever the gateway cannot vouch
for what the controller would see: its own tracker pose older than
``tracker_timeout``, a period without a reading, a controller error. A
:class:`~robot_agent.hardware.link.LinkError` goes up to the caller, which
stops and exits.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass

from robot_agent.hardware.calibration import Calibration
from robot_agent.hardware.link import Driver, Reading
from robot_agent.hardware.models import step_delta
from robot_agent.hardware.tracker import TrackedPose, TrackerView
from robot_agent.interfaces import Message, Payload, Pose, SensePacket
from robot_agent.protocol import PacketError, decode_act, encode_sense
from robot_agent.runtime import AgentRuntime, Clock

log = logging.getLogger("robot_agent")

#: Seconds without an own tracker pose before the robot is stopped: a camera
#: at 20 Hz drops a frame now and then; 0.25 s (5 periods) rides that out and
#: stops a robot at 0.12 m/s within 3 cm.
TRACKER_TIMEOUT = 0.25


@dataclass(frozen=True, slots=True)
class GatewayOptions:
    tracker: bool = True
    """Use tracker poses; False: dead-reckon from the step counters."""
    tracker_timeout: float = TRACKER_TIMEOUT
    start_pose: Pose = Pose(0.0, 0.0, 0.0)
    """Without a tracker: the pose the robot starts at (map frame)."""


class Gateway:
    def __init__(self, runtime: AgentRuntime, driver: Driver, calibration: Calibration,
                 clock: Clock, options: GatewayOptions | None = None) -> None:
        self.runtime = runtime
        self.driver = driver
        self.cal = calibration
        self.clock = clock
        self.opt = options or GatewayOptions()
        cfg = runtime.config
        self.robot_id = cfg.robot_id
        self.is_leader = cfg.role == "leader"
        self.tracker = TrackerView(cfg.robot_id, cfg.robot.neighbour_range, cfg.robot.comm_range)
        self._lock = threading.Lock()
        self._radio: list[tuple[str, Payload]] = []
        self._last: Reading | None = None
        self._dead_pose = self.opt.start_pose
        self._t0: float | None = None
        self.tick = 0
        self.stopped_for: str | None = "starting"
        self.stops = 0
        self.state = ""

    # ------------------------------------------------------------ from the transport
    def on_tracker(self, tp: TrackedPose) -> None:
        now = self.clock.now()
        with self._lock:
            self.tracker.update(tp, now)

    def on_radio(self, sender: str, outbox: Sequence[Payload]) -> None:
        if sender == self.robot_id:
            return
        with self._lock:
            self._radio.extend((sender, p) for p in outbox)

    # ------------------------------------------------------------ the period
    def _stop(self, why: str) -> None:
        if self.stopped_for != why:
            if why != "starting":
                log.warning("%s: stopping the robot: %s", self.robot_id, why)
            self.stopped_for = why
            self.stops += 1
        self.driver.stop()

    def _odometry(self, r: Reading) -> tuple[float, float, float, float]:
        """(v, omega, d_centre, d_theta) since the last reading."""
        last, self._last = self._last, r
        if last is None or r.at <= last.at:
            return 0.0, 0.0, 0.0, 0.0
        m = self.driver.model
        dl = step_delta(r.steps[0], last.steps[0]) * m.metres_per_step
        dr = step_delta(r.steps[1], last.steps[1]) * m.metres_per_step
        dt = r.at - last.at
        dc, dth = 0.5 * (dl + dr), (dr - dl) / m.axle
        return dc / dt, dth / dt, dc, dth

    def period(self) -> list[Payload] | None:
        """One period. Returns the outbox to broadcast, or None when the
        controller did not step (robot stopped)."""
        reading = self.driver.read()
        now = self.clock.now()
        if self._t0 is None:
            self._t0 = now
        if reading is None:
            self._stop("no reading this period")
            return None
        v, omega, dc, dth = self._odometry(reading)
        with self._lock:
            radio, self._radio = self._radio, []
            if self.opt.tracker:
                me = self.tracker.own(now, self.opt.tracker_timeout)
                others = self.tracker.others(now, self.opt.tracker_timeout) if me else {}
            else:
                p = self._dead_pose
                mid = p.theta + 0.5 * dth
                me = Pose(p.x + dc * math.cos(mid), p.y + dc * math.sin(mid),
                          math.remainder(p.theta + dth, math.tau))
                self._dead_pose = me
                others = {}
        if me is None:
            self._stop("no tracker pose for this robot in "
                       f"{self.opt.tracker_timeout:.2f} s (is the tracking system running?)")
            return None
        if self.opt.tracker:
            nbrs = self.tracker.neighbours(me, others)
            reach = self.tracker.in_reach(me, others)
            inbox = tuple(Message(s, p) for s, p in sorted(radio, key=lambda m: m[0])
                          if s in reach)
        else:
            nbrs = ()
            inbox = tuple(Message(s, p) for s, p in sorted(radio, key=lambda m: m[0]))
        heading = me.theta if me.theta > -math.pi else math.pi
        packet = SensePacket(
            tick=self.tick, time=now - self._t0, ranges=self.cal.ranges(reading.prox),
            neighbours=nbrs, heading=heading, v=v, omega=omega, inbox=inbox,
            pose=me if self.is_leader else None,
        )
        self.tick += 1
        out = self.runtime.on_sense(encode_sense(packet))
        try:
            act = decode_act(out) if out is not None else None
        except PacketError:
            act = None
        if act is None or act.state == "error":
            self._stop("the controller gave no usable command")
            return None
        left, right = self.driver.model.wheel_steps(act.v, act.omega)
        self.driver.drive(left, right)
        self.driver.stats.latencies.append(self.clock.now() - reading.at)
        self.stopped_for = None
        if act.state != self.state:
            log.info("%s: t=%.2f s %s -> %s", self.robot_id, packet.time, self.state, act.state)
            self.state = act.state
        return [dict(p) for p in act.outbox]

    def stats_dict(self) -> dict[str, object]:
        d = dict(self.runtime.stats_dict())
        d["link"] = self.driver.stats.as_dict()
        d["stops"] = self.stops
        d["tracker_poses"] = self.tracker.received
        return d


# ---------------------------------------------------------------- the radio between gateways
#: ``keys.radio_key(run, id)``: one msgpack map per period, ``{"ver": 1, "id": str,
#: "outbox": [payload...]}``; receivers keep only senders within ``comm_range``.
RADIO_VERSION = 1


def encode_radio(robot_id: str, outbox: Sequence[Payload]) -> bytes:
    import msgpack

    return msgpack.packb({"ver": RADIO_VERSION, "id": robot_id,
                          "outbox": [dict(p) for p in outbox]}, use_bin_type=True)


def decode_radio(data: bytes) -> tuple[str, list[Payload]] | None:
    """(sender, outbox), or None for a packet to drop."""
    import msgpack

    try:
        obj = msgpack.unpackb(data, raw=False, strict_map_key=True)
    except Exception:
        return None
    if not isinstance(obj, dict) or obj.get("ver") != RADIO_VERSION:
        return None
    rid, box = obj.get("id"), obj.get("outbox")
    if type(rid) is not str or not isinstance(box, list) or not all(type(p) is dict for p in box):
        return None
    from robot_agent.protocol import sequence_ok

    return (rid, box) if sequence_ok(box) else None

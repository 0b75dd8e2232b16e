"""Live view: a Foxglove WebSocket server streaming the scene while a run goes.

:class:`FoxgloveLive` is a :class:`~world_server.sink.Sink`. At ``start`` it
opens a foxglove-sdk WebSocket server (subprotocol ``foxglove.sdk.v1``; the SDK
refuses the older ``foxglove.websocket.v1``) on
``host:port`` and advertises ``/scene`` (foxglove.SceneUpdate), ``/tf``
(foxglove.FrameTransforms) and ``/log`` (foxglove.Log), the same messages the
record holds (``world_server.recorder``), including the FSM state changes it
derives tick by tick. Ticks are throttled to ``rate_hz`` of wall time (state
changes are not); the last tick is always sent at ``close``. Open Foxglove,
choose "Open connection", ``ws://localhost:8765``; ``deploy/foxglove-layout.json``
is a layout with the scene, the log and the distances to goal.

It uses a :class:`foxglove.Context` of its own, so its channels never leak
into another sink of the SDK's global context.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import foxglove
import foxglove.channels as fc

from world_server.recorder import (
    TOPIC_LOG,
    TOPIC_SCENE,
    TOPIC_TF,
    SceneBuilder,
    event_log,
    scene_geometry,
    state_changes,
)
from world_server.sink import TickFrame

log = logging.getLogger(__name__)

#: JSON per sent tick: {"time", "distance_to_goal": {object: m}, "state": {robot: FSM state}},
#: for Foxglove's Plot and State Transitions panels (``deploy/foxglove-layout.json``).
TOPIC_STATUS = "/swarm/status"

DEFAULT_PORT = 8765
#: Scene updates per wall second at most: smooth to the eye, light on the link.
DEFAULT_RATE_HZ = 20.0


#: Wall seconds the server stays up after the end message while a client listens,
#: so that the message leaves before the socket closes.
CLOSE_LINGER = 0.3


def _ns(t: float) -> int:
    return max(0, int(round(t * 1e9)))


def _status_schema(robot_ids: Sequence[str], object_ids: Sequence[str]) -> dict[str, Any]:
    return {
        "type": "object",
        "properties": {
            "time": {"type": "number", "description": "simulated time, s"},
            "distance_to_goal": {
                "type": "object",
                "description": "each object's centre to the goal's centre, m",
                "properties": {o: {"type": "number"} for o in object_ids},
            },
            "state": {
                "type": "object",
                "description": "each robot's FSM state",
                "properties": {r: {"type": "string"} for r in robot_ids},
            },
        },
    }


class _Listener(foxglove.ServerListener):
    """Counts subscribers of ``/log``; a new one is greeted with every robot's state."""

    def __init__(self) -> None:
        self.log_subscribers = 0
        self.greet = False

    def on_subscribe(self, client: Any, channel: Any) -> None:
        if channel.topic == TOPIC_LOG:
            self.log_subscribers += 1
            self.greet = True

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        if channel.topic == TOPIC_LOG:
            self.log_subscribers = max(0, self.log_subscribers - 1)


class FoxgloveLive:
    """Streams the run to Foxglove over WebSocket. ``port=0`` picks a free port
    (read :attr:`port` after :meth:`start`)."""

    def __init__(
        self,
        port: int = DEFAULT_PORT,
        host: str = "127.0.0.1",
        rate_hz: float = DEFAULT_RATE_HZ,
        clock: Any = time.monotonic,
        derive_states: bool = True,
    ) -> None:
        self._want_port = port
        #: Derive FSM state-change events from the ticks, as the recorder does (a
        #: replay passes False: its record's events hold them already).
        self._derive_states = derive_states
        self.host = host
        self._period = 1.0 / rate_hz if rate_hz > 0 else 0.0
        self._clock = clock
        self._server: foxglove.WebSocketServer | None = None
        self._scene: SceneBuilder | None = None
        self._last_sent = -float("inf")
        self._pending: TickFrame | None = None
        self._failed = False
        self.port: int | None = None
        self.sent = 0
        self._robot_ids: list[str] = []
        self._prev_states: tuple[str, ...] | None = None
        self._last_time: float | None = None
        self._listener = _Listener()

    def start(
        self,
        scenario_text: str,
        scenario_name: str,
        robot_ids: Sequence[str],
        roles: Sequence[str],
        object_ids: Sequence[str],
    ) -> None:
        try:
            self._ctx = foxglove.Context()
            self._server = foxglove.start_server(
                name=f"swarm {scenario_name}",
                host=self.host,
                port=self._want_port,
                context=self._ctx,
                server_listener=self._listener,
            )
            self.port = self._server.port
            self._ch_scene = fc.SceneUpdateChannel(TOPIC_SCENE, context=self._ctx)
            self._ch_tf = fc.FrameTransformsChannel(TOPIC_TF, context=self._ctx)
            self._ch_log = fc.LogChannel(TOPIC_LOG, context=self._ctx)
            self._ch_status = foxglove.Channel(
                TOPIC_STATUS, schema=_status_schema(robot_ids, object_ids),
                message_encoding="json", context=self._ctx)
            self._robot_ids = list(robot_ids)
            self._object_ids = list(object_ids)
            geometry = scene_geometry(scenario_text, robot_ids, roles)
            self._goal = geometry.goal
            self._scene = SceneBuilder(geometry, robot_ids, roles, object_ids)
            log.info("Foxglove live view on ws://%s:%d", self.host, self.port)
        except Exception as exc:  # a sink never raises into the world loop
            self._failed = True
            log.error(
                "Foxglove live view could not start on %s:%s: %s", self.host, self._want_port, exc
            )

    def tick(self, frame: TickFrame) -> None:
        if self._failed or self._scene is None:
            return
        self._last_time = frame.time
        if self._listener.greet:
            # A viewer who joins late still learns where every robot's FSM is.
            self._listener.greet = False
            self.event(frame.time, "states", dict(zip(self._robot_ids, frame.states,
                                                      strict=False)))
        if self._derive_states:
            for fields in state_changes(self._robot_ids, self._prev_states, frame.states):
                self.event(frame.time, "state", fields)
            self._prev_states = tuple(frame.states)
        now = self._clock()
        if now - self._last_sent < self._period:
            self._pending = frame
            return
        self._last_sent = now
        self._send(frame)

    def _send(self, frame: TickFrame) -> None:
        assert self._scene is not None
        self._pending = None
        try:
            ns = _ns(frame.time)
            self._ch_scene.log(self._scene.scene(frame), log_time=ns)
            self._ch_tf.log(self._scene.transforms(frame), log_time=ns)
            self._ch_status.log(self._status(frame), log_time=ns)
            self.sent += 1
        except Exception as exc:
            self._failed = True
            log.error("Foxglove live view stopped: %s", exc)

    def _status(self, frame: TickFrame) -> dict[str, Any]:
        dist: dict[str, float] = {}
        if self._goal is not None:
            gx, gy = self._goal
            for oid, pose in zip(self._object_ids, frame.object_poses, strict=False):
                dist[oid] = round(math.hypot(float(pose[0]) - gx, float(pose[1]) - gy), 4)
        return {"time": float(frame.time), "distance_to_goal": dist,
                "state": dict(zip(self._robot_ids, frame.states, strict=False))}

    def event(self, time: float, kind: str, fields: Mapping[str, Any]) -> None:
        if self._failed or self._scene is None:
            return
        try:
            self._ch_log.log(event_log(time, kind, fields), log_time=_ns(time))
        except Exception as exc:
            self._failed = True
            log.error("Foxglove live view stopped: %s", exc)

    def close(self, summary: Mapping[str, Any]) -> None:
        if self._pending is not None and not self._failed:
            self._send(self._pending)
        if summary and self._last_time is not None:
            self.event(self._last_time, "end", {"success": summary.get("success"),
                                                "reason": summary.get("reason")})
            if self._listener.log_subscribers and not self._failed:
                time.sleep(CLOSE_LINGER)
        if self._server is not None:
            try:
                self._server.stop()
            except Exception as exc:
                log.error("Foxglove live view: stopping the server failed: %s", exc)
            self._server = None

"""Live view: a Foxglove WebSocket server streaming the scene while a run goes.

:class:`FoxgloveLive` is a :class:`~world_server.sink.Sink`. At ``start`` it
opens a foxglove-sdk WebSocket server (subprotocol ``foxglove.sdk.v1``; the SDK
refuses the older ``foxglove.websocket.v1``) on
``host:port`` and advertises ``/scene`` (foxglove.SceneUpdate), ``/tf``
(foxglove.FrameTransforms) and ``/log`` (foxglove.Log), the same messages the
record holds (``world_server.recorder``). Ticks are throttled to ``rate_hz``
of wall time; the last tick is always sent at ``close``. Open Foxglove, choose
"Open connection", ``ws://localhost:8765``.

It uses a :class:`foxglove.Context` of its own, so its channels never leak
into another sink of the SDK's global context.
"""

from __future__ import annotations

import logging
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
)
from world_server.sink import TickFrame

log = logging.getLogger(__name__)

DEFAULT_PORT = 8765
#: Scene updates per wall second at most: smooth to the eye, light on the link.
DEFAULT_RATE_HZ = 20.0


def _ns(t: float) -> int:
    return max(0, int(round(t * 1e9)))


class FoxgloveLive:
    """Streams the run to Foxglove over WebSocket. ``port=0`` picks a free port
    (read :attr:`port` after :meth:`start`)."""

    def __init__(
        self,
        port: int = DEFAULT_PORT,
        host: str = "127.0.0.1",
        rate_hz: float = DEFAULT_RATE_HZ,
        clock: Any = time.monotonic,
    ) -> None:
        self._want_port = port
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
            )
            self.port = self._server.port
            self._ch_scene = fc.SceneUpdateChannel(TOPIC_SCENE, context=self._ctx)
            self._ch_tf = fc.FrameTransformsChannel(TOPIC_TF, context=self._ctx)
            self._ch_log = fc.LogChannel(TOPIC_LOG, context=self._ctx)
            geometry = scene_geometry(scenario_text, robot_ids, roles)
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
            self.sent += 1
        except Exception as exc:
            self._failed = True
            log.error("Foxglove live view stopped: %s", exc)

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
        if self._server is not None:
            try:
                self._server.stop()
            except Exception as exc:
                log.error("Foxglove live view: stopping the server failed: %s", exc)
            self._server = None

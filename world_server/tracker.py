"""The world as an overhead tracking system: every robot's true pose on the tracker topic.

For hardware runs against emulators (and off by default): after each tick
the world publishes each robot's pose on ``keys.tracker_key(run, id)`` in the
contract of ``robot_agent.hardware.tracker``, as a camera system would, with
Gaussian noise (``noise_xy`` m, ``noise_theta`` rad) from its own generator
(seeded from the scenario's seed, so the world's own draws, and with them
simulated trajectories, are untouched) and a latency of ``latency`` s,
rounded to whole ticks. ``stamp`` is the simulated time the frame shows.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
import zenoh

from robot_agent import keys
from robot_agent.hardware.tracker import encode_pose
from world_server.sink import TickFrame

#: Added to the scenario's seed for the tracker's generator.
SEED_OFFSET = 0x7AC4


@dataclass(frozen=True, slots=True)
class TrackerOptions:
    noise_xy: float = 0.001
    """m: an overhead camera with ArUco tags on a tabletop, about a millimetre."""
    noise_theta: float = 0.01
    """rad."""
    latency: float = 0.05
    """s: one camera frame at 20 Hz."""


class TrackerPublisher:
    def __init__(self, session: zenoh.Session, run: str, robot_ids: list[str], seed: int,
                 dt: float, options: TrackerOptions) -> None:
        self.ids = robot_ids
        self.opt = options
        self.rng = np.random.default_rng(seed + SEED_OFFSET)
        self.delay = max(0, int(round(options.latency / dt)))
        self._queue: deque[tuple[float, np.ndarray]] = deque()
        self._pubs = [session.declare_publisher(keys.tracker_key(run, rid), express=True)
                      for rid in robot_ids]

    def tick(self, frame: TickFrame) -> None:
        poses = frame.robot_poses.copy()
        n = len(self.ids)
        if self.opt.noise_xy > 0:
            poses[:, :2] += self.rng.normal(0.0, self.opt.noise_xy, (n, 2))
        if self.opt.noise_theta > 0:
            poses[:, 2] += self.rng.normal(0.0, self.opt.noise_theta, n)
        self._queue.append((frame.time, poses))
        if len(self._queue) <= self.delay:
            return
        stamp, shown = self._queue.popleft()
        for i, rid in enumerate(self.ids):
            x, y, th = shown[i].tolist()
            self._pubs[i].put(encode_pose(rid, stamp, x, y, math.remainder(th, math.tau)))

    def close(self) -> None:
        for p in self._pubs:
            try:
                p.undeclare()
            except Exception:
                pass

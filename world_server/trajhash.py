"""The run's fingerprint: ``trajectory_sha256`` over every tick's poses.

Per tick, in tick order, after that tick's physics (so the poses at t = 0
are not in it: they follow from the scenario), the hash takes the float64 little-endian bytes of the
robots' poses (N x 3: x, y, theta, robots in scenario order) followed by the
objects' poses (M x 3). Recomputing it from a record gives the same digest.
"""

from __future__ import annotations

import hashlib

import numpy as np


class TrajectoryHash:
    def __init__(self) -> None:
        self._h = hashlib.sha256()

    def update(self, robot_poses: np.ndarray, object_poses: np.ndarray) -> None:
        self._h.update(np.ascontiguousarray(robot_poses, dtype="<f8").tobytes())
        self._h.update(np.ascontiguousarray(object_poses, dtype="<f8").tobytes())

    def hexdigest(self) -> str:
        return self._h.hexdigest()

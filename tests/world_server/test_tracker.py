"""The world as a tracking system: the tracker contract's messages, delayed and noisy."""

from __future__ import annotations

from typing import Any

import numpy as np

from robot_agent import keys
from robot_agent.hardware.tracker import decode_pose
from world_server.sink import TickFrame
from world_server.tracker import TrackerOptions, TrackerPublisher


class Pub:
    def __init__(self, key: str, out: list[tuple[str, bytes]]) -> None:
        self.key, self.out = key, out

    def put(self, data: bytes) -> None:
        self.out.append((self.key, data))

    def undeclare(self) -> None:
        pass


class Session:
    def __init__(self) -> None:
        self.out: list[tuple[str, bytes]] = []

    def declare_publisher(self, key: str, **kw: Any) -> Pub:
        return Pub(key, self.out)


def frame(tick: int, x: float) -> TickFrame:
    poses = np.array([[x, 0.3, 0.1], [x + 0.1, 0.3, -0.2]])
    return TickFrame(tick, 0.05 * (tick + 1), poses, np.zeros((0, 3)), ("a", "b"),
                     np.zeros((2, 2)), ())


def test_poses_leave_one_frame_late_on_each_robots_key() -> None:
    s = Session()
    opt = TrackerOptions(0.0, 0.0, 0.05)
    tp = TrackerPublisher(s, "run", ["L", "G1"], 7, 0.05, opt)  # type: ignore[arg-type]
    tp.tick(frame(0, 0.4))
    assert s.out == []
    tp.tick(frame(1, 0.5))
    assert [k for k, _ in s.out] == [keys.tracker_key("run", "L"), keys.tracker_key("run", "G1")]
    first = decode_pose(s.out[0][1])
    assert first.id == "L" and first.stamp == 0.05 and first.pose.x == 0.4
    assert first.pose.theta == 0.1


def test_noise_is_seeded_and_its_own() -> None:
    def run() -> list[float]:
        s = Session()
        opt = TrackerOptions(0.001, 0.01, 0.0)
        tp = TrackerPublisher(s, "run", ["L", "G1"], 7, 0.05, opt)  # type: ignore[arg-type]
        tp.tick(frame(0, 0.4))
        return [decode_pose(d).pose.x for _, d in s.out]

    a, b = run(), run()
    assert a == b and a[0] != 0.4 and abs(a[0] - 0.4) < 0.01

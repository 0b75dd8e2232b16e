"""Test controllers: not the product, just enough to drive the backbone."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from robot_agent.interfaces import AgentConfig, Command, Payload, SensePacket


@dataclass(frozen=True, slots=True)
class Constant:
    """Drives a constant (v, omega) and broadcasts its tick."""

    v: float = 0.1
    omega: float = 0.0

    def initial_state(self, config: AgentConfig) -> int:
        return 0

    def step(self, state: int, percept: SensePacket, config: AgentConfig
             ) -> tuple[int, Command, Sequence[Payload]]:
        return state + 1, Command(self.v, self.omega), ({"kind": "hello", "n": state},)

    def state_name(self, state: int) -> str:
        return "driving"


@dataclass(frozen=True, slots=True)
class Wander:
    """Turns away from whatever its front sensors see; deterministic."""

    def initial_state(self, config: AgentConfig) -> int:
        return 0

    def step(self, state: int, percept: SensePacket, config: AgentConfig
             ) -> tuple[int, Command, Sequence[Payload]]:
        front = min(percept.ranges[config.robot.sensor_index(a)] for a in (-0.5, 0.0, 0.5))
        heard = len(percept.inbox)
        if front < config.robot.sensing_range:
            return state + 1, Command(0.0, 1.5), ({"heard": heard},)
        return state + 1, Command(0.15, 0.3 * ((state // 40) % 2 * 2 - 1)), ({"heard": heard},)

    def state_name(self, state: int) -> str:
        return "wander"


def constant(config: AgentConfig) -> Constant:
    return Constant()


def wander(config: AgentConfig) -> Wander:
    return Wander()


@dataclass(frozen=True, slots=True)
class Stuck:
    """Wanders, then at tick 3 never returns (a minute's sleep): a tick that does not end.

    Touches the file named by ``$SWARM_TEST_STUCK_MARK`` (if set) on entering it,
    so a test can wait for the event instead of sleeping."""

    def initial_state(self, config: AgentConfig) -> int:
        return 0

    def step(self, state: int, percept: SensePacket, config: AgentConfig
             ) -> tuple[int, Command, Sequence[Payload]]:
        if percept.tick == 3:
            import os
            import time

            mark = os.environ.get("SWARM_TEST_STUCK_MARK")
            if mark:
                with open(mark, "a") as f:
                    f.write(f"{config.robot_id}\n")
            time.sleep(60.0)
        return state + 1, Command(0.0, 0.0), ()

    def state_name(self, state: int) -> str:
        return "stuck"


def stuck(config: AgentConfig) -> Stuck:
    return Stuck()

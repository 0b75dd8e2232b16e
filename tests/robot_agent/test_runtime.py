"""The firmware loop: drops, staleness, the watchdog, a failing controller."""

from __future__ import annotations

import gc
from collections.abc import Sequence
from dataclasses import replace

from robot_agent.interfaces import (
    AgentConfig,
    Command,
    Payload,
    RobotParams,
    SensePacket,
    TeamMember,
)
from robot_agent.protocol import decode_act, encode_sense
from robot_agent.runtime import MAX_TICK_LEAD, AgentRuntime

PARAMS = RobotParams(0.1, 0.25, 2.5, 0.5, 5.0, 0.15, (0.0, 1.57), 1.0, 0.6, 0.05)
CONFIG = AgentConfig("t", "G1", "guider", 0.05, PARAMS, (TeamMember("G1", "guider", 1, 0),), ())
PACKET = SensePacket(0, 0.0, (0.15, 0.15), (), 0.0, 0.0, 0.0, ())


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def now(self) -> float:
        return self.t


class Counter:
    def initial_state(self, config: AgentConfig) -> int:
        return 0

    def step(self, state: int, percept: SensePacket, config: AgentConfig
             ) -> tuple[int, Command, Sequence[Payload]]:
        return state + 1, Command(0.1 * (state + 1), 0.0), ({"n": state},)

    def state_name(self, state: int) -> str:
        return f"s{state}"


class Broken(Counter):
    def step(self, state: int, percept: SensePacket, config: AgentConfig
             ) -> tuple[int, Command, Sequence[Payload]]:
        raise ZeroDivisionError("bug")


def sense(tick: int) -> bytes:
    return encode_sense(replace(PACKET, tick=tick, time=tick * 0.05))


def test_steps_the_controller_and_answers_the_tick() -> None:
    rt = AgentRuntime(CONFIG, Counter())
    act = decode_act(rt.on_sense(sense(0)) or b"")
    assert (act.robot_id, act.tick, act.v, act.state, act.outbox) == ("G1", 0, 0.1, "s1",
                                                                       ({"n": 0},))
    assert decode_act(rt.on_sense(sense(1)) or b"").v == 0.2


def test_garbage_duplicates_and_far_future_ticks_are_dropped_and_counted() -> None:
    rt = AgentRuntime(CONFIG, Counter())
    assert rt.on_sense(b"\xffnot msgpack") is None
    assert rt.on_sense(sense(3)) is not None
    assert rt.on_sense(sense(3)) is None
    assert rt.on_sense(sense(2)) is None
    assert rt.on_sense(sense(3 + MAX_TICK_LEAD + 1)) is None
    assert rt.on_sense(sense(4)) is not None
    assert rt.drops == {"malformed": 1, "stale": 3}
    assert rt.state == 2


def test_watchdog_stops_the_robot_once_after_silence() -> None:
    clock = FakeClock()
    rt = AgentRuntime(CONFIG, Counter(), clock=clock, watchdog_periods=4)
    assert rt.watchdog() is None  # nothing heard yet: nothing to stop
    rt.on_sense(sense(0))
    clock.t += 3 * 0.05
    assert rt.watchdog() is None
    clock.t += 1.5 * 0.05
    act = decode_act(rt.watchdog() or b"")
    assert (act.v, act.omega, act.state) == (0.0, 0.0, "watchdog")
    assert rt.watchdog() is None
    rt.on_sense(sense(1))
    clock.t += 10 * 0.05
    assert rt.watchdog() is not None
    assert rt.stats.watchdog_trips == 2


def test_a_failing_controller_commands_a_stop_and_keeps_running() -> None:
    rt = AgentRuntime(CONFIG, Broken())
    act = decode_act(rt.on_sense(sense(0)) or b"")
    assert (act.v, act.omega, act.state) == (0.0, 0.0, "error")
    assert rt.on_sense(sense(1)) is not None


def test_overruns_are_counted_with_the_injected_clock() -> None:
    clock = FakeClock()

    class Slow(Counter):
        def step(self, state: int, percept: SensePacket, config: AgentConfig
                 ) -> tuple[int, Command, Sequence[Payload]]:
            clock.t += 0.08  # longer than the 50 ms period
            return super().step(state, percept, config)

    rt = AgentRuntime(CONFIG, Slow(), clock=clock)
    rt.on_sense(sense(0))
    assert rt.stats.overruns == 1 and rt.stats.worst_step_s > 0.05


def test_without_a_deadline_overruns_are_counted_but_not_warned_of(caplog) -> None:
    clock = FakeClock()

    class Slow(Counter):
        def step(self, state: int, percept: SensePacket, config: AgentConfig
                 ) -> tuple[int, Command, Sequence[Payload]]:
            clock.t += 0.08
            return super().step(state, percept, config)

    for deadline, warned in ((True, True), (False, False)):
        caplog.clear()
        rt = AgentRuntime(CONFIG, Slow(), clock=clock, deadline=deadline)
        with caplog.at_level("WARNING", logger="robot_agent"):
            rt.on_sense(sense(0))
        assert rt.stats.overruns == 1
        assert ("over the 50 ms period" in caplog.text) is warned


def test_an_outbox_that_cannot_be_packed_commands_a_stop() -> None:
    class Odd(Counter):
        def step(self, state: int, percept: SensePacket, config: AgentConfig
                 ) -> tuple[int, Command, Sequence[Payload]]:
            return state + 1, Command(0.2, 0.0), ({"set": {1, 2}},)

    rt = AgentRuntime(CONFIG, Odd())
    act = decode_act(rt.on_sense(sense(0)) or b"")
    assert (act.v, act.state) == (0.0, "error")


def test_a_runtime_that_owns_its_process_settles_its_heap_after_its_first_step() -> None:
    """An agent process's runtime freezes what setup left on the heap, so that a
    full collection inside a later step walks only the loop's own objects; the
    tick of the worst step is reported beside its cost."""
    gc.unfreeze()
    try:
        AgentRuntime(CONFIG, Counter()).on_sense(sense(0))
        assert gc.get_freeze_count() == 0
        rt = AgentRuntime(CONFIG, Counter(), settle=True)
        rt.on_sense(sense(0))
        assert gc.get_freeze_count() > 0
        assert rt.stats_dict()["worst_step_cpu_tick"] == 0
    finally:
        gc.unfreeze()


class Littering(Counter):
    """A step that leaves cyclic garbage, enough to call for young collections."""

    def __init__(self) -> None:
        self.inside = False

    def step(self, state: int, percept: SensePacket, config: AgentConfig
             ) -> tuple[int, Command, Sequence[Payload]]:
        self.inside = True
        for _ in range(3 * gc.get_threshold()[0]):
            a: list[object] = []
            a.append(a)
        self.inside = False
        return super().step(state, percept, config)


def test_the_collector_runs_between_steps_never_inside_one() -> None:
    """A collection the step's garbage calls for waits until the step is over
    (and so is never charged to it); the collector is on again after a step,
    and after a step that failed."""
    ctl = Littering()
    seen: list[bool] = []

    def watch(phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            seen.append(ctl.inside)

    gc.callbacks.append(watch)
    try:
        rt = AgentRuntime(CONFIG, ctl)
        for tick in range(3):
            rt.on_sense(sense(tick))
            [[] for _ in range(gc.get_threshold()[0] + 1)]  # the allocations after a step
        assert gc.isenabled()
        AgentRuntime(CONFIG, Broken()).on_sense(sense(0))
        assert gc.isenabled()
    finally:
        gc.callbacks.remove(watch)
    assert seen and not any(seen)

"""A forged future tick cannot make an agent drop the real stream for more than a few packets."""

from __future__ import annotations

from robot_agent.protocol import decode_act
from robot_agent.runtime import MAX_TICK_LEAD, RESYNC_PACKETS, AgentRuntime
from tests.robot_agent.test_runtime import CONFIG, Counter, FakeClock, sense

DT = CONFIG.dt


def answered(rt: AgentRuntime, tick: int) -> bool:
    out = rt.on_sense(sense(tick))
    return out is not None and decode_act(out).tick == tick


def test_a_forged_tick_150_ahead_among_real_ones_is_dropped() -> None:
    clock = FakeClock()
    rt = AgentRuntime(CONFIG, Counter(), clock=clock)
    for tick in range(10):
        assert answered(rt, tick)
        clock.t += DT
    assert not answered(rt, 9 + 150)  # the forgery, a moment after tick 9
    for tick in range(10, 20):
        assert answered(rt, tick)  # not one real packet lost
        clock.t += DT
    assert rt.drops == {"stale": 1}


def test_a_jump_after_a_silence_is_followed() -> None:
    """A cut link: the world went on for 3 s; its next packet is 60 ticks on."""
    clock = FakeClock()
    rt = AgentRuntime(CONFIG, Counter(), clock=clock)
    assert answered(rt, 0)
    clock.t += 3.0
    assert answered(rt, 60)
    assert answered(rt, 61)


def test_a_forged_tick_that_got_through_costs_at_most_a_few_packets() -> None:
    """A forgery after a silence is accepted; the real stream below it wins it back."""
    clock = FakeClock()
    rt = AgentRuntime(CONFIG, Counter(), clock=clock)
    assert answered(rt, 0)
    clock.t += 10.0
    assert answered(rt, 150)  # forged, after 10 s of silence: cannot be told apart
    lost = 0
    for tick in range(1, 11):
        clock.t += DT
        lost += not answered(rt, tick)
    assert lost == RESYNC_PACKETS - 1
    assert rt.last_tick == 10


def test_a_world_restarted_at_tick_0_is_followed() -> None:
    clock = FakeClock()
    rt = AgentRuntime(CONFIG, Counter(), clock=clock)
    for tick in range(100):
        answered(rt, tick)
        clock.t += DT
    results = [answered(rt, tick) for tick in range(5)]
    assert results == [False] * (RESYNC_PACKETS - 1) + [True] * (5 - RESYNC_PACKETS + 1)


def test_duplicates_and_small_leads_as_before() -> None:
    clock = FakeClock()
    rt = AgentRuntime(CONFIG, Counter(), clock=clock)
    assert answered(rt, 0)
    assert not answered(rt, 0)
    assert answered(rt, MAX_TICK_LEAD)  # a few lost packets
    assert not answered(rt, 2 * MAX_TICK_LEAD + 1)

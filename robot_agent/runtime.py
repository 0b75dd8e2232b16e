"""The firmware-style loop: sense, step, act, whatever carries the packets.

:class:`AgentRuntime` turns one received sense packet (bytes) into one act
packet (bytes) by running the controller's pure step function. It knows
nothing of Zenoh: the Zenoh transport (``robot_agent.zenoh_link``), the
world server's in-process mode and a hardware gateway all call
:meth:`AgentRuntime.on_sense` with the same bytes, so a run is the same run
whichever carries it.

Time comes from an injected :class:`Clock`; controllers see only the
packet's ``time``. The runtime uses its clock for two things: reporting a step
that overruns its period, and the watchdog, which commands zero velocity after
``watchdog_periods`` periods without a sense packet.
"""

from __future__ import annotations

import gc
import logging
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from robot_agent.interfaces import AgentConfig, Controller
from robot_agent.protocol import ActPacket, PacketError, decode_sense, encode_act

log = logging.getLogger("robot_agent")

#: Default watchdog: periods without a sense packet before commanding a stop.
#: Five periods (250 ms at dt = 0.05 s) rides out a lost packet or two, and
#: stops a robot well inside a body length at max speed.
WATCHDOG_PERIODS = 5

#: A sense packet may run ahead of the last one by this many ticks, plus one
#: per period of wall time since that one. The world sends every tick, so a
#: real stream only jumps after a silence (a cut link, a lockstep timeout), and
#: the silence pays for the jump; a forged far-future tick that arrives among
#: the real ones does not (it would make the agent drop every real packet).
MAX_TICK_LEAD = 5
#: After this many packets in a row, each below the last accepted tick and
#: above the one before, the agent follows them: the stream it answered
#: last was not the world's (a forged future tick that got through after a
#: silence) or the world restarted. A forged tick costs at most this many acts.
RESYNC_PACKETS = 2


class Clock(Protocol):
    def now(self) -> float:
        """Seconds, monotonic."""
        ...


class MonotonicClock:
    """Wall-clock time for the runtime's own bookkeeping (never for controllers)."""

    def now(self) -> float:
        return time.monotonic()


#: The runtime settles its heap (see :func:`settle_heap`) after its first step,
#: which builds the controller's plan, and then once every this many steps.
SETTLE_EVERY = 100


def settles_after(step: int) -> bool:
    """Whether the heap is settled after ``step`` (counted from 1; the world
    loop counts its ticks the same way)."""
    return step % SETTLE_EVERY == 1


def settle_heap() -> None:
    """Move every object alive now into the collector's permanent generation
    (``gc.freeze``), so that a full collection, which the interpreter starts
    inside whatever step allocates at the time, walks only what was allocated
    since. Without it a full collection walks the imports', the scenario's,
    the plan's and (in the world) the record's objects: measured inside a
    step, 10-35 ms in an agent process and 100-500 ms in the world's, against
    a 50 ms period. Cheap (no collection is run); cyclic garbage it freezes
    stays until the run's end (``gc.unfreeze``) or the process's."""
    gc.freeze()


@dataclass(slots=True)
class RuntimeStats:
    steps: int = 0
    overruns: int = 0
    watchdog_trips: int = 0
    worst_step_s: float = 0.0
    """Wall-clock: includes whatever else the computer ran meanwhile."""
    worst_step_cpu_s: float = 0.0
    """The step's own CPU time (its thread's): what it costs, however busy the computer."""
    worst_step_cpu_tick: int = -1
    """The tick of that step."""


class AgentRuntime:
    """One robot's controller behind its packets.

    ``on_sense(data)`` returns the encoded act packet to send, or ``None`` when
    the packet was dropped (malformed, wrong version, stale...). Drops are
    counted in ``drops`` by kind and logged once per kind.
    """

    def __init__(
        self,
        config: AgentConfig,
        controller: Controller[Any],
        clock: Clock | None = None,
        watchdog_periods: int = WATCHDOG_PERIODS,
        deadline: bool = True,
        settle: bool = False,
    ) -> None:
        self.config = config
        #: Whether a step longer than the period misses a deadline and is worth a
        #: warning. In-process the world waits for every step: overruns are only counted.
        self.deadline = deadline
        self.controller = controller
        #: Whether this runtime owns its process's heap and settles it after its
        #: first step and periodically (:func:`settles_after`); in-process the world does.
        self.settle = settle
        self.clock: Clock = clock or MonotonicClock()
        self.watchdog_periods = watchdog_periods
        self.state = controller.initial_state(config)
        self.last_tick = -1
        self.drops: Counter[str] = Counter()
        self.stats = RuntimeStats()
        self._last_sense_at: float | None = None
        self._tripped = False
        self._behind: int | None = None
        self._behind_run = 0

    def _drop(self, kind: str, detail: str) -> None:
        self.drops[kind] += 1
        if self.drops[kind] == 1:
            log.warning("%s: dropped a sense packet (%s: %s); further ones counted silently",
                        self.config.robot_id, kind, detail)

    def on_sense(self, data: bytes) -> bytes | None:
        try:
            percept = decode_sense(data)
        except PacketError as exc:
            self._drop(exc.kind, exc.detail)
            return None
        start = self.clock.now()
        if not self._accept_tick(percept.tick, start):
            return None
        # The collector never runs inside a step: off for the step and on after
        # it, a collection the step's allocations call for runs at the next
        # allocation outside it, in the idle time between act and sense, as a
        # firmware loop collects in the idle part of its period. Otherwise a
        # young collection that falls in a step, over whatever the process
        # allocated since the last (in-process: the world's and the other
        # robots' too), is charged to that step.
        collecting = gc.isenabled()
        if collecting:
            gc.disable()
        cpu = time.thread_time()
        try:
            state, cmd, outbox = self.controller.step(self.state, percept, self.config)
        except Exception:
            # A controller bug must not take the robot down silently, nor keep it driving.
            log.exception("%s: controller step failed at tick %d; commanding stop",
                          self.config.robot_id, percept.tick)
            self.last_tick = percept.tick
            return encode_act(ActPacket(self.config.robot_id, percept.tick, 0.0, 0.0, (), "error"))
        finally:
            elapsed = self.clock.now() - start
            cpu = time.thread_time() - cpu
            if collecting:
                gc.enable()
        self.state = state
        self.last_tick = percept.tick
        self._last_sense_at = start
        self._tripped = False
        st = self.stats
        st.steps += 1
        if elapsed > st.worst_step_s:
            st.worst_step_s = elapsed
        if cpu > st.worst_step_cpu_s:
            st.worst_step_cpu_s = cpu
            st.worst_step_cpu_tick = percept.tick
        if self.settle and settles_after(st.steps):
            settle_heap()
        if elapsed > self.config.dt:
            st.overruns += 1
            if self.deadline and (st.overruns == 1 or st.overruns % 100 == 0):
                log.warning("%s: step took %.1f ms, over the %.0f ms period (%d overruns)",
                            self.config.robot_id, elapsed * 1e3, self.config.dt * 1e3, st.overruns)
        try:
            return encode_act(
                ActPacket(
                    robot_id=self.config.robot_id,
                    tick=percept.tick,
                    v=float(cmd.v),
                    omega=float(cmd.omega),
                    outbox=tuple(outbox),
                    state=self.controller.state_name(state),
                )
            )
        except (TypeError, ValueError, OverflowError):
            log.exception("%s: controller's answer cannot be sent at tick %d; commanding stop",
                          self.config.robot_id, percept.tick)
            return encode_act(ActPacket(self.config.robot_id, percept.tick, 0.0, 0.0, (), "error"))

    def _accept_tick(self, tick: int, now: float) -> bool:
        """Whether a packet of ``tick`` is the world's next one (see :data:`MAX_TICK_LEAD`
        and :data:`RESYNC_PACKETS`); counts and drops it as ``stale`` if not."""
        last = self.last_tick
        if last < 0:
            return True
        if tick > last:
            since = 0.0 if self._last_sense_at is None else max(0.0, now - self._last_sense_at)
            if tick - last <= MAX_TICK_LEAD + since / self.config.dt:
                self._behind = None
                return True
            self._drop("stale", f"tick {tick} after {last}, too far ahead for "
                                f"{since * 1e3:.0f} ms of silence")
            return False
        run = self._behind_run + 1 if self._behind is not None and tick > self._behind else 1
        self._behind, self._behind_run = tick, run
        if run >= RESYNC_PACKETS:
            log.warning("%s: the sense stream went back from tick %d to %d; following it",
                        self.config.robot_id, last, tick)
            self._behind = None
            return True
        self._drop("stale", f"tick {tick} after {last}")
        return False

    def watchdog(self) -> bytes | None:
        """Call periodically. Returns a zero-velocity act packet once when the
        sense stream has been silent for ``watchdog_periods`` periods."""
        if self._last_sense_at is None or self._tripped:
            return None
        if self.clock.now() - self._last_sense_at < self.watchdog_periods * self.config.dt:
            return None
        self._tripped = True
        self.stats.watchdog_trips += 1
        log.warning("%s: no sense packet for %d periods; commanding stop",
                    self.config.robot_id, self.watchdog_periods)
        return encode_act(ActPacket(self.config.robot_id, max(self.last_tick, 0), 0.0, 0.0, (),
                                    "watchdog"))

    def stats_dict(self) -> dict[str, Any]:
        return {
            "id": self.config.robot_id,
            "steps": self.stats.steps,
            "last_tick": self.last_tick,
            "overruns": self.stats.overruns,
            "watchdog_trips": self.stats.watchdog_trips,
            "worst_step_ms": self.stats.worst_step_s * 1e3,
            "worst_step_cpu_ms": self.stats.worst_step_cpu_s * 1e3,
            "worst_step_cpu_tick": self.stats.worst_step_cpu_tick,
            "drops": dict(self.drops),
        }


ControllerFactory = Callable[[str], Controller[Any]]

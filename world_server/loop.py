"""The world server's tick: sense, exchange, act, physics, radio.

One tick k, in this fixed order (as ARGoS: act, physics, media, sense, control):

1. kill faults due at the current simulated time take effect;
2. the world computes every live robot's sense packet for tick k (its inbox is
   what neighbours sent at tick k-1) and encodes it;
3. the :class:`RobotLink` carries the packets to the controllers and brings
   back their act packets for tick k;
4. the world applies the commands (zero for a dead or silent robot) and steps
   physics by dt;
5. the radio delivers the outboxes for tick k+1;
6. the trajectory hash, the sinks and the monitors see the poses after physics.

Links: :class:`InprocLink` runs every controller's :class:`AgentRuntime` in
this process through the same encoded packets; ``world_server.zenoh_world``
carries them over Zenoh. The loop is the same, so a lockstep process run and
an inproc run give the same ``trajectory_sha256``.
"""

from __future__ import annotations

import gc
import logging
import math
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from robot_agent.protocol import ActPacket, PacketError, decode_act, encode_sense
from robot_agent.runtime import WATCHDOG_PERIODS, AgentRuntime, settle_heap, settles_after
from world_server.cage import GapLog
from world_server.scenario import Scenario
from world_server.sink import Sink, TickFrame
from world_server.trajhash import TrajectoryHash
from world_server.world import World

log = logging.getLogger("world_server")

#: An object has escaped when its centre is farther than this many robot
#: diameters from every robot: about the width of the corridor plus a row,
#: so an object still between the rows never counts, one left behind does.
ESCAPE_DIAMETERS = 3.0

#: Lockstep: seconds the world waits for a robot's act before it counts a
#: timeout and applies a zero command. Generous: a timeout means a robot is
#: broken, not slow, and the world never waits for a robot known dead.
ACT_TIMEOUT = 2.0

#: Realtime: periods a robot's act may come after the tick's deadline and
#: still count. Without it a world that runs behind (a loaded machine) collects
#: right after sending, finds no act and keeps every robot's previous command:
#: a robot told to stop drives on. Half a period costs nothing when every act
#: is in (collect returns at once) and bounds the slip when one is missing.
REALTIME_GRACE = 0.5


class DropCounter:
    """Dropped packets by kind, logged once per kind."""

    def __init__(self, who: str) -> None:
        self.who = who
        self.counts: Counter[str] = Counter()

    def drop(self, kind: str, detail: str) -> None:
        self.counts[kind] += 1
        if self.counts[kind] == 1:
            log.warning("%s: dropped a packet (%s: %s); further ones counted silently",
                        self.who, kind, detail)

    def summary(self, timeouts: int) -> dict[str, int]:
        c = self.counts
        return {
            "malformed": sum(v for k, v in c.items() if k not in ("stale", "timeout")),
            "stale": c["stale"],
            "timeouts": timeouts,
        }


class RobotLink(Protocol):
    """Carries one tick's sense packets out and its act packets back."""

    def send(self, tick: int, packets: Sequence[bytes | None]) -> None:
        """Deliver tick ``tick``'s packets; ``None`` for a robot that gets none."""
        ...

    def collect(self, tick: int, wait_until: float | None) -> list[ActPacket | None]:
        """The act packets of tick ``tick`` per robot, ``None`` where none came.
        ``wait_until`` (monotonic s): wait for every expected act up to then
        (lockstep: ``act_timeout``; realtime: :data:`REALTIME_GRACE` past the
        tick's deadline); ``None``: take what has arrived."""
        ...

    def kill(self, index: int) -> None:
        """Robot ``index``'s controller dies (a fault); expect nothing more from it."""
        ...

    def lost(self) -> set[int]:
        """Robots whose controller went away on its own (lost liveliness) and
        did not come back in time; a link may wait here for one that may."""
        ...


def validate_act(data: bytes, robot_id: str, tick: int, drops: DropCounter) -> ActPacket | None:
    """Decode an act packet from ``robot_id`` for ``tick``; count and drop a bad one."""
    try:
        act = decode_act(data)
    except PacketError as exc:
        drops.drop(exc.kind, f"from {robot_id}: {exc.detail}")
        return None
    if act.robot_id != robot_id:
        drops.drop("unknown_id", f"packet on {robot_id}'s key claims to be {act.robot_id[:32]!r}")
        return None
    if act.tick != tick:
        drops.drop("stale", f"{robot_id} answered tick {act.tick} during tick {tick}")
        return None
    return act


class InprocLink:
    """Every controller in this process, behind the same encoded packets."""

    def __init__(self, runtimes: Sequence[AgentRuntime], drops: DropCounter) -> None:
        self.runtimes: list[AgentRuntime | None] = list(runtimes)
        self._all = list(runtimes)
        self.ids = [rt.config.robot_id for rt in runtimes]
        self.drops = drops
        self._acts: list[ActPacket | None] = [None] * len(runtimes)

    def send(self, tick: int, packets: Sequence[bytes | None]) -> None:
        acts = self._acts
        for i, data in enumerate(packets):
            rt = self.runtimes[i]
            if data is None or rt is None:
                acts[i] = None
                continue
            out = rt.on_sense(data)
            acts[i] = None if out is None else validate_act(out, self.ids[i], tick, self.drops)

    def collect(self, tick: int, wait_until: float | None) -> list[ActPacket | None]:
        return list(self._acts)

    def kill(self, index: int) -> None:
        self.runtimes[index] = None

    def lost(self) -> set[int]:
        return set()

    def step_stats(self) -> dict[str, dict[str, Any]]:
        """Each runtime's :meth:`AgentRuntime.stats_dict`, by robot id (a
        killed robot's too: its runtime counted up to the kill)."""
        return {rt.config.robot_id: rt.stats_dict() for rt in self._all}


@dataclass
class Progress:
    tick: int
    sim_time: float
    wall_time: float
    distances: list[float]


@dataclass
class LoopOptions:
    clock: str = "lockstep"
    """``lockstep`` or ``realtime``."""
    act_timeout: float = ACT_TIMEOUT
    sinks: Sequence[Sink] = ()
    progress: Callable[[Progress], None] | None = None
    progress_every: float = 0.5
    """Wall seconds between progress callbacks."""
    on_kill: Callable[[str], None] | None = None
    """Called when a kill fault fires (the launcher SIGKILLs the process)."""
    monitor: Callable[[TickFrame], None] | None = None
    """Called with every frame (the Zenoh monitor publisher)."""
    should_stop: Callable[[], bool] = field(default=lambda: False)
    connected: Callable[[int, int], None] | None = None
    """Called while the world waits for its robots: (alive, total), on each change."""


class Simulation:
    """One run of one scenario over one link."""

    def __init__(self, scenario: Scenario, link: RobotLink, drops: DropCounter,
                 options: LoopOptions | None = None) -> None:
        self.scenario = scenario
        self.world = World(scenario)
        self.link = link
        self.drops = drops
        self.opt = options or LoopOptions()
        self.ids = self.world.robot_ids
        n = len(self.ids)
        self.alive = [True] * n
        self.states = ["silent"] * n
        self.timeouts = 0
        self.tick = 0
        self.hash = TrajectoryHash()
        self.escaped = np.zeros(len(self.world.object_ids), dtype=bool)
        self.escape_distance = ESCAPE_DIAMETERS * 2.0 * scenario.robot.radius
        self._kills = sorted(scenario.faults.kill, key=lambda k: (k.at, k.robot))
        self._index = {rid: i for i, rid in enumerate(self.ids)}
        self._commands = np.zeros((n, 2))
        self.gaps = GapLog(self.world.object_ids, np.array([o.radius for o in scenario.objects]),
                           scenario.robot.radius, scenario.dt)
        self.escape_times: dict[str, float] = {}
        #: Each object's travelled distance, m (summed per tick): the path
        #: efficiency's denominator (``swarm compare``).
        self.path_length = np.zeros(len(self.world.object_ids))
        self._object_xy = self.world.object_poses()[:, :2].copy()

    # ------------------------------------------------------------ events
    def _event(self, kind: str, **fields: Any) -> None:
        for s in self.opt.sinks:
            s.event(self.world.time, kind, fields)

    def _apply_kills(self) -> None:
        while self._kills and self._kills[0].at <= self.world.time + 1e-9:
            k = self._kills.pop(0)
            i = self._index[k.robot]
            if self.alive[i]:
                self._mark_dead(i, "kill")
                self.link.kill(i)
                if self.opt.on_kill:
                    self.opt.on_kill(k.robot)

    def _mark_dead(self, i: int, why: str) -> None:
        self.alive[i] = False
        self.states[i] = "dead"
        self._event(why, robot=self.ids[i], tick=self.tick)
        log.info("t=%.2f s: %s is dead (%s)", self.world.time, self.ids[i], why)

    # ------------------------------------------------------------ loop
    def run(self) -> dict[str, Any]:
        sc, world, opt = self.scenario, self.world, self.opt
        n = len(self.ids)
        dt = sc.dt
        max_ticks = int(math.ceil(sc.max_time / dt - 1e-9))
        inboxes: list[tuple[Any, ...]] = [()] * n
        outboxes: list[Sequence[Any]] = [()] * n
        commands = self._commands
        realtime = opt.clock == "realtime"
        silent = [0] * n  # periods since each robot's last act
        wall0 = time.monotonic()
        cpu0 = time.process_time()
        next_progress = wall0
        next_deadline = wall0
        reason = "max_time"
        success = False
        ticks_run = 0
        settle_heap()
        try:
            for tick in range(max_ticks):
                self.tick = tick
                if settles_after(tick):
                    settle_heap()
                if opt.should_stop():
                    reason = "interrupted"
                    break
                if not self._robots_left():
                    reason = "no_robot_left"
                    log.error("t=%.2f s: no robot is left alive; ending the run", world.time)
                    break
                if realtime:
                    next_deadline += dt
                acts = self._exchange(tick, inboxes, next_deadline if realtime else None)
                self._apply_acts(tick, acts, outboxes, silent, realtime)
                world.step(commands)
                inboxes = world.deliver(outboxes)
                rposes = world.robot_poses()
                oposes = world.object_poses()
                if not (np.isfinite(rposes).all() and np.isfinite(oposes).all()):
                    # The loader's ranges should make this unreachable; if physics
                    # still blows up, end the run rather than carry NaN into the summary.
                    reason = "diverged"
                    log.error("t=%.2f s: the physics diverged (non-finite poses)", world.time)
                    break
                self.hash.update(rposes, oposes)
                ticks_run = tick + 1
                self._check_escape(rposes, oposes)
                self._measure(tick, rposes, oposes)
                if opt.sinks or opt.monitor:
                    self._emit(tick, rposes, oposes, outboxes)
                dist = world.object_distances_to_goal()
                if bool(np.all(dist <= sc.goal_radius)):
                    success, reason = True, "success"
                    self._event("success", tick=tick)
                    break
                if opt.progress is not None:
                    now = time.monotonic()
                    if now >= next_progress:
                        next_progress = now + opt.progress_every
                        opt.progress(Progress(tick, world.time, now - wall0, dist.tolist()))
        except KeyboardInterrupt:
            reason = "interrupted"
        finally:
            # What the run froze may be collected again: a battery's worker runs many.
            gc.unfreeze()
        wall = time.monotonic() - wall0
        summary = self.summary(success, reason, wall, ticks_run)
        # This process's CPU time in the loop (inproc: the controllers' too):
        # a figure other load on the machine leaves nearly alone.
        summary["world_cpu_s"] = round(time.process_time() - cpu0, 3)
        return summary

    def _exchange(self, tick: int, inboxes: list[tuple[Any, ...]], deadline: float | None
                  ) -> list[ActPacket | None]:
        """The tick's sense packets out to the live robots and their acts
        back: in lockstep within ``act_timeout``; in realtime (``deadline``:
        the period's end, monotonic clock) those in by the period's end and
        up to ``REALTIME_GRACE`` periods after it."""
        packets = self.world.sense(tick, inboxes)
        alive = self.alive
        self.link.send(tick, [encode_sense(p) if alive[i] else None
                              for i, p in enumerate(packets)])
        if deadline is None:
            return self.link.collect(tick, time.monotonic() + self.opt.act_timeout)
        pause = deadline - time.monotonic()
        if pause > 0:
            time.sleep(pause)
        return self.link.collect(tick, time.monotonic() + REALTIME_GRACE * self.scenario.dt)

    def _robots_left(self) -> bool:
        """This tick's kills and lost robots marked dead; whether any robot is
        left. With none (a router that died and did not come back took every
        liveliness token with it) nothing can move the objects any more."""
        self._apply_kills()
        for i in self.link.lost():
            if self.alive[i]:
                self._mark_dead(i, "lost")
        return any(self.alive)

    def _apply_acts(self, tick: int, acts: Sequence[Any], outboxes: list[Sequence[Any]],
                    silent: list[int], realtime: bool) -> None:
        """Each robot's act of this tick into its command and outbox. Lockstep:
        a silent robot stops. Realtime: it keeps its last command, as a real
        robot's motors would, until its firmware's watchdog stops it."""
        n = len(self.ids)
        for i in range(n):
            act = acts[i]
            if not self.alive[i]:
                self._commands[i] = 0.0
                outboxes[i] = ()
            elif act is None:  # (a cut link: the agent's own stop cannot get through)
                self.timeouts += 1
                silent[i] += 1
                if not realtime or silent[i] >= WATCHDOG_PERIODS:
                    self._commands[i] = 0.0
                if realtime and silent[i] == WATCHDOG_PERIODS:
                    self._event("watchdog", robot=self.ids[i], tick=tick)
                outboxes[i] = ()
            else:
                if realtime and silent[i] >= WATCHDOG_PERIODS:
                    self._event("heard", robot=self.ids[i], tick=tick,
                                silent_ticks=silent[i])
                silent[i] = 0
                self._commands[i, 0] = act.v
                self._commands[i, 1] = act.omega
                outboxes[i] = act.outbox
                self.states[i] = act.state

    def _emit(self, tick: int, rposes: np.ndarray, oposes: np.ndarray,
              outboxes: list[Sequence[Any]]) -> None:
        """The tick's frame to the sinks and the monitor."""
        frame = TickFrame(
            tick=tick, time=self.world.time, robot_poses=rposes, object_poses=oposes,
            states=tuple(self.states), commands=self.world.applied_commands(),
            radio=tuple((self.ids[i], p) for i in range(len(self.ids)) for p in outboxes[i]),
        )
        for s in self.opt.sinks:
            s.tick(frame)
        if self.opt.monitor:
            self.opt.monitor(frame)

    def _check_escape(self, rposes: np.ndarray, oposes: np.ndarray) -> None:
        if not len(oposes):
            return
        d = rposes[:, None, :2] - oposes[None, :, :2]
        nearest = np.sqrt((d * d).sum(axis=2)).min(axis=0)
        newly = (nearest > self.escape_distance) & ~self.escaped
        if newly.any():
            for j in np.flatnonzero(newly):
                self._event("escape", object=self.world.object_ids[j], tick=self.tick)
                self.escape_times[self.world.object_ids[j]] = round(self.world.time, 3)
            self.escaped |= newly

    def _measure(self, tick: int, rposes: np.ndarray, oposes: np.ndarray) -> None:
        """The observer's measures of the tick: each object's travelled
        distance and, in a caging run, the ring gap round each object."""
        xy = oposes[:, :2]
        if self.scenario.method == "caging":
            self.gaps.update(tick, self.world.time, rposes[:, :2], xy)
        self.path_length += np.hypot(*(xy - self._object_xy).T)
        self._object_xy = xy.copy()

    def summary(self, success: bool, reason: str, wall: float, ticks: int) -> dict[str, Any]:
        w = self.world
        dist = w.object_distances_to_goal()
        out: dict[str, Any] = {
            "scenario": self.scenario.name,
            "method": self.scenario.method,
            "success": success,
            "reason": reason,
            "sim_time_s": round(w.time, 9),
            "wall_time_s": round(wall, 3),
            "ticks": ticks,
            "robots": len(self.ids),
            "objects": [
                {"id": oid, "distance_to_goal": _finite(round(float(dist[j]), 4)),
                 "escaped": bool(self.escaped[j])}
                for j, oid in enumerate(w.object_ids)
            ],
            # when each object escaped (None: never) and how far it travelled:
            # the comparison's measures (swarm compare), beside the schema's entries
            "object_measures": [
                {"id": oid, "escape_time_s": self.escape_times.get(oid),
                 "path_length_m": _finite(round(float(self.path_length[j]), 4))}
                for j, oid in enumerate(w.object_ids)
            ],
            "escaped": bool(self.escaped.any()),
            "robot_obstacle_contacts": int(w.robot_obstacle_contacts),
            "robot_wall_contacts": int(w.robot_wall_contacts),
            "dropped_packets": self.drops.summary(self.timeouts),
            "trajectory_sha256": self.hash.hexdigest(),
            "escape_distance_m": self.escape_distance,
            "final_states": dict(zip(self.ids, self.states, strict=True)),
        }
        if self.scenario.method == "caging":
            # the observer's largest ring gap round each object (world_server.cage):
            # the enclosing formation's measure, so caging's alone
            out["ring_gap"] = self.gaps.summary(series=True)
        return out


def _finite(x: float) -> float | None:
    """``x``, or ``None`` (JSON null) where it is NaN or infinite: a summary is always JSON."""
    return x if math.isfinite(x) else None


def step_report(scenario: Scenario, stats: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """The summary's controller timing: ``worst_step_ms`` per role (the
    slowest single controller step of any robot of that role, wall-clock ms,
    ``None`` for a role no robot reported), ``worst_step_cpu_ms`` likewise in
    the step's own CPU time (what it costs however busy the computer is), and
    ``worst_step_cpu_tick`` the tick of that step per role, and
    ``overruns``, the steps that took longer than the period ``dt`` (every
    robot, and per role), from the runtimes' own counts
    (:class:`robot_agent.runtime.RuntimeStats`). Timing only: it has no part
    in the trajectory."""
    roles = {r.id: r.role for r in scenario.robots}
    names = ("leader", "pusher", "guider")
    worst: dict[str, dict[str, float | None]] = {
        key: {role: None for role in names} for key in ("worst_step_ms", "worst_step_cpu_ms")}
    at: dict[str, int | None] = {role: None for role in names}
    over: dict[str, int] = {role: 0 for role in names}
    for rid, st in sorted(stats.items()):
        role = roles.get(rid)
        if role is None:
            continue
        for key, by_role in worst.items():
            ms = float(st.get(key, 0.0))
            prev = by_role.get(role)
            if prev is None or ms > prev:
                by_role[role] = ms
                if key == "worst_step_cpu_ms":
                    at[role] = st.get("worst_step_cpu_tick")
        over[role] = over.get(role, 0) + int(st.get("overruns", 0))
    return {**{key: {k: None if v is None else round(v, 3) for k, v in by_role.items()}
               for key, by_role in worst.items()},
            "worst_step_cpu_tick": at,
            "overruns": sum(over.values()), "overruns_by_role": over,
            "step_stats_robots": len([r for r in stats if r in roles])}


def make_runtimes(scenario: Scenario, controllers: Mapping[str, Any] | None = None,
                  deadline: bool = False) -> list[AgentRuntime]:
    """One AgentRuntime per robot, as the agent processes would build them; in-process
    no step has a deadline (the world waits for it), so overruns are not warned of."""
    from world_server.agentconfig import agent_configs

    configs = agent_configs(scenario)
    given = controllers or {}
    out = []
    for r in scenario.robots:
        ctrl = given.get(r.id) or given.get(r.role)
        if ctrl is None:
            from robot_agent.controllers import controller_for

            ctrl = controller_for(r.role, scenario.method)
        out.append(AgentRuntime(configs[r.id], ctrl, deadline=deadline))
    return out


def run_inproc(scenario: Scenario, options: LoopOptions | None = None,
               controllers: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Run a scenario with every controller in this process."""
    drops = DropCounter("world")
    realtime = options is not None and options.clock == "realtime"
    link = InprocLink(make_runtimes(scenario, controllers, deadline=realtime), drops)
    summary = Simulation(scenario, link, drops, options).run()
    summary.update(step_report(scenario, link.step_stats()))
    summary.update(mode="inproc", clock=(options or LoopOptions()).clock, processes=0)
    return summary

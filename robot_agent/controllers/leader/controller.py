"""The leader's step: build the tick, run its phases, write the outbox."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from robot_agent.controllers import radio
from robot_agent.controllers._common import cached_gains, detected
from robot_agent.controllers.leader import health, orders, rules
from robot_agent.controllers.leader.path import drive, plan, prepare_grid
from robot_agent.controllers.leader.state import MOVE, STOP_S, LeaderState, Pick
from robot_agent.controllers.leader.tick import (
    Tick,
    follow_path,
    pusher_word,
    radio_alone,
    sense_sides,
)
from robot_agent.interfaces import AgentConfig, Command, Payload, SensePacket


class LeaderController:
    """The leader's FSM (Fig. 4, Table I, Algorithm 4); see ``docs/leader.md``."""

    def initial_state(self, config: AgentConfig) -> LeaderState:
        rows: list[list[tuple[int, str]]] = [[], []]
        for m in config.team:
            if m.role == "guider" and m.row in (1, 2):
                rows[m.row - 1].append((m.rank, m.id))
        r1 = tuple(i for _, i in sorted(rows[0]))
        r2 = tuple(i for _, i in sorted(rows[1]))
        table = tuple(sorted(radio.Entry(m.id, 0, m.row, -1, 0)
                             for m in config.team if m.role == "guider"))
        return LeaderState(
            mode=STOP_S, path=(), seg=0, done=False, gamma=0.0, rows=(r1, r2), est=(),
            travellers=(), gossip=table, dead=(), next_n=0, phis=(0.0, 0.0), ticks=0,
        )

    def state_name(self, state: LeaderState) -> str:
        return state.mode

    def step(self, state: LeaderState, percept: SensePacket, config: AgentConfig
             ) -> tuple[LeaderState, Command, Sequence[Payload]]:
        g = cached_gains(config)
        percept = detected(percept, g)
        pose = percept.pose
        if pose is None:  # no localisation: stand still, say so
            return state, Command(0.0, 0.0), [orders.beacon(state)]
        x, y, th = pose.x, pose.y, pose.theta
        s = state if state.path else plan(state, x, y, th, config, g)
        if not s.path:  # its lead-in is still being planned: stand
            return s, Command(0.0, 0.0), [orders.beacon(s)]
        if state.path and not state.grid_ready:
            s = prepare_grid(s, config, g)
        t = self.sense(s, percept, config, x, y, th)
        pick = rules.choose(t)
        creep = s.creep
        if pick is not None and pick.kind == "creep":
            creep = int(pick.side)
        elif pick is None and rules.creep_applies(t) and not any(tr.ahead
                                                                 for tr in t.travellers):
            creep = 0
        if orders.e1l(t, pick, creep):
            t.mode = MOVE
        return self.act(t, pick, creep)

    @staticmethod
    def sense(s: LeaderState, percept: SensePacket, config: AgentConfig, x: float, y: float,
              th: float) -> Tick:
        """The tick's context: gossip, health and arrivals, the path, the side
        guards, the pusher's word, and the mode after E2L and the leader's
        own stops."""
        g = cached_gains(config)
        table = radio.merge_gossip(s.gossip, percept.inbox, None, g.dead_ticks)
        h = health.assess(s, table, percept.tick, x, y, config.robot.comm_range, g)
        health.arrivals(h, table, x, y, s.gamma, g, (th, percept.neighbours))
        seg, remaining, done, gamma = follow_path(s, x, y, g)
        t = Tick(s, percept, config, g, x, y, th, table, h, seg, remaining, done, gamma, s.mode,
                 scans=list(s.scans))
        sense_sides(t)
        pusher_word(t)
        t.alone = radio_alone(t)
        t.mode = orders.e2l(t)
        return t

    @staticmethod
    def act(t: Tick, pick: Pick | None, creep: int
            ) -> tuple[LeaderState, Command, Sequence[Payload]]:
        """Orders (Alg. 4, only in stop), the motion and the outbox."""
        s, g = t.s, t.g
        n = s.next_n
        wall, n = orders.wall_order(t, pick, n)
        phis = list(s.phis)
        stands = t.mode == STOP_S and not t.travellers and t.all_stop
        if stands and pick is not None and pick.ready:
            t.travellers.append(pick.traveller(n, t.percept.tick))
            health.drop(t.health, pick.drops)
            n += 1
        if t.mode == STOP_S and not t.done:
            if not t.travellers and t.all_stop:
                n = orders.shift_orders(t, phis, n)
            n = orders.lineup_orders(t, phis, n)
        if t.mode == MOVE:
            cmd = drive(s.path, t.seg, t.x, t.y, t.th, t.percept.v, t.remaining, t.rem,
                        t.robot_in, g)
        else:
            cmd = Command(0.0, 0.0)
        out = orders.pending(t)
        new = replace(
            s, mode=t.mode, seg=t.seg, done=t.done, gamma=t.gamma, rows=t.rows,
            est=tuple(sorted((i, p[0], p[1]) for i, p in t.est.items())),
            travellers=tuple(t.travellers), gossip=t.table, dead=t.health.dead, next_n=n,
            phis=(phis[0], phis[1]), ticks=s.ticks + 1 if t.mode == s.mode else 0,
            push_last=t.push_last, pusher_heard=s.pusher_heard or t.report is not None,
            wall=wall, creep=creep, scans=(t.scans[0], t.scans[1]), rear_scan=t.rear_scan,
            rear_route=t.rear_route, ahead_scan=t.ahead_scan,
            tactic="" if pick is None else f"{pick.kind}: {pick.why}",
        )
        wire: list[Payload] = [orders.beacon(new), *out]
        if wall is not None:
            wire.append(wall.encode())
        return new, cmd, wire

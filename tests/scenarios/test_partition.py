"""A robot host's link cut for 3 s mid-run (network-namespace hosts).

The world (its router embedded) on one host, the agents on another. A watcher
on the world's host prints every tick of the run's state with its monotonic
time (one clock for every namespace), so the test knows the tick the world
is at when the link goes down and when it comes back up.

Realtime: every cut-off robot stops within 5 silent periods (the firmware
watchdog the world models: its last command until then, zero after), the world
counts the missed acts, and after the link returns every robot is heard again;
with the product controllers the transport then succeeds.

Lockstep: the world waits ``ACT_TIMEOUT`` (2 s) per tick for the silent robots
and gives them a zero command, so a 3 s cut costs a tick or two of 2 s, never a
hang; the run goes on to its end with every robot (the Zenoh lease, 10 s,
outlives the cut).

The figures are printed (``pytest -s``).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pytest
from swarm_tools.record import Event, read_record

from robot_agent.runtime import WATCHDOG_PERIODS
from tests.scenarios.test_deploy import Hosts, can_make_netns
from tests.support.procs import REPO, TEST_CONTROLLERS, env
from world_server.loop import ACT_TIMEOUT

WATCHER = """
import sys, time, msgpack
from robot_agent import keys
from robot_agent.zenoh_link import make_config, open_session
s = open_session(make_config("client", connect=[sys.argv[1]]), timeout=60.0)
def on(sample):
    print(msgpack.unpackb(sample.payload.to_bytes())["tick"], time.monotonic(), flush=True)
sub = s.declare_subscriber(keys.state_key(sys.argv[2]), on)
sys.stdin.read()
"""

CUT_S = 3.0
CUT_AT_TICK = 30

needs_netns = pytest.mark.skipif(not can_make_netns(), reason="needs root and ip netns")


def scenario_ids(path: Path) -> list[str]:
    from world_server.scenario import load_scenario

    return list(load_scenario(path).robot_ids())


class CutRun:
    """The world on one host, the agents on the other, the watcher's ticks, the cut."""

    def __init__(self, hosts: Hosts, tmp: Path, scenario: Path, clock: str,
                 controller: Sequence[str]) -> None:
        self.hosts, self.tmp, self.run = hosts, tmp, "partition"
        endpoint = f"tcp/{hosts.world_ip}:7447"
        self.record = tmp / "record.mcap"
        self.world = subprocess.Popen(
            ["ip", "netns", "exec", hosts.world, sys.executable, "-m", "world_server.main",
             str(scenario), "--listen", endpoint, "--json", "--run", self.run,
             "--clock", clock, "--record", str(self.record)],
            stdout=subprocess.PIPE, stderr=open(tmp / "world.log", "w"),  # noqa: SIM115
            text=True, cwd=REPO, env=env())
        self.ids = scenario_ids(scenario)
        self.agents = [subprocess.Popen(
            ["ip", "netns", "exec", hosts.robots, sys.executable, "-m", "robot_agent.main",
             "--run", self.run, "--id", rid, "--connect", endpoint, *controller],
            stdout=subprocess.DEVNULL, stderr=open(tmp / f"{rid}.log", "w"),  # noqa: SIM115
            cwd=REPO, env=env()) for rid in self.ids]
        self.watcher = subprocess.Popen(
            ["ip", "netns", "exec", hosts.world, sys.executable, "-c", WATCHER, endpoint,
             self.run], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=REPO,
            env=env())
        self.ticks: list[tuple[int, float]] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.watcher.stdout is not None
        for line in self.watcher.stdout:
            tick, at = line.split()
            self.ticks.append((int(tick), float(at)))

    def wait_tick(self, tick: int, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not self.ticks or self.ticks[-1][0] < tick:
            assert time.monotonic() < deadline, f"the run never reached tick {tick}"
            assert self.world.poll() is None, "the world ended early"
            time.sleep(0.01)

    def link(self, state: str) -> tuple[int, float]:
        """Set the robots' link ``up`` or ``down``; the world's tick then, and the time."""
        subprocess.run(["ip", "netns", "exec", self.hosts.robots, "ip", "link", "set",
                        f"{self.hosts.robots[:10]}b", state], check=True)
        at = time.monotonic()
        return (self.ticks[-1][0] if self.ticks else -1), at

    def cut(self, at_tick: int, seconds: float) -> tuple[int, float, int, float]:
        """Cut the link once the world reaches ``at_tick``, for ``seconds``."""
        self.wait_tick(at_tick, 180)
        cut_tick, cut_at = self.link("down")
        time.sleep(seconds)  # the cut itself: its length is the experiment
        up_tick, up_at = self.link("up")
        return cut_tick, cut_at, up_tick, up_at

    def summary(self, timeout: float) -> dict[str, Any]:
        out, _ = self.world.communicate(timeout=timeout)
        assert out.strip(), (self.tmp / "world.log").read_text()[-3000:]
        result: dict[str, Any] = json.loads(out.strip().splitlines()[-1])
        return result

    def close(self) -> None:
        procs = (self.watcher, self.world, *self.agents)
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def stopped_at(events: Sequence[Event], ids: Sequence[str], tick: int) -> dict[str, int]:
    """Each robot the world's watchdog model holds stopped at ``tick``: the tick
    of the ``watchdog`` event that stopped it (not undone by a ``heard`` since)."""
    out: dict[str, int] = {}
    for e in events:
        robot, at = e.fields.get("robot"), e.fields.get("tick", -1)
        if robot not in ids or at > tick:
            continue
        if e.kind == "watchdog":
            out[robot] = at
        elif e.kind == "heard":
            out.pop(robot, None)
    return out


def heard_after(events: Sequence[Event], tick: int) -> dict[str, int]:
    """Each robot's first ``heard`` event after ``tick``: when the world heard it again."""
    out: dict[str, int] = {}
    for e in events:
        if e.kind == "heard" and e.fields["tick"] > tick:
            out.setdefault(e.fields["robot"], e.fields["tick"])
    return out


def realtime_cut(tmp: Path, scenario: Path, controller: Sequence[str], at_tick: int,
                 run_after: float | None) -> tuple[dict[str, Any], dict[str, float]]:
    """A realtime run with a 3 s cut at ``at_tick``; ``run_after`` s later the world is
    interrupted (None: it runs to its end). The summary and the cut's figures."""
    with Hosts(str(os.getpid() % 100000 + 1)) as hosts:
        run = CutRun(hosts, tmp, scenario, "realtime", controller)
        try:
            cut_tick, _, up_tick, _ = run.cut(at_tick, CUT_S)
            if run_after is not None:
                time.sleep(run_after)
                run.world.send_signal(signal.SIGINT)
            summary = run.summary(timeout=900)
        finally:
            run.close()
    dt = summary["sim_time_s"] / summary["ticks"]
    events = read_record(run.record).events
    # Each robot stopped by the watchdog 5 silent periods into the cut (or already before it,
    # when the loaded machine had it silent then), and heard again once the link was back.
    stops = stopped_at(events, run.ids, cut_tick + WATCHDOG_PERIODS + 1)
    heard = heard_after(events, cut_tick + WATCHDOG_PERIODS)
    assert set(stops) == set(run.ids), stops
    assert set(heard) == set(run.ids), heard
    for rid in run.ids:  # and each agent's own watchdog commanded its robot to stop
        assert "no sense packet for" in (tmp / f"{rid}.log").read_text(), rid
    figures = {
        "cut_tick": cut_tick, "up_tick": up_tick, "dt": dt,
        "stop_periods": max(max(stops.values()) - cut_tick, 0),
        "missed": summary["dropped_packets"]["timeouts"],
        "recover_s": (max(heard.values()) - up_tick) * dt,
    }
    print(f"\ncut at tick {cut_tick}: every robot stopped by the watchdog within "
          f"{figures['stop_periods']} periods ({figures['stop_periods'] * dt:.2f} s); "
          f"{figures['missed']} missed acts in the run; link up at tick {up_tick}, every robot "
          f"heard again within {figures['recover_s']:.2f} s; {summary['reason']} at "
          f"{summary['sim_time_s']:.2f} s")
    return summary, figures


@pytest.mark.slow  # minutes of real-time processes: `pytest -m slow`
@needs_netns
def test_a_3_s_cut_in_realtime_stops_the_robots_and_they_are_heard_again(
        tmp_path: Path) -> None:
    scenario = REPO / "world_server/scenarios/paper-one-obstacle.toml"  # dt = 0.05 s
    summary, f = realtime_cut(tmp_path, scenario, ["--controller",
                                                   f"{TEST_CONTROLLERS}:wander"],
                               CUT_AT_TICK, 5.0)
    n = summary["robots"]
    assert f["stop_periods"] <= WATCHDOG_PERIODS + 1  # the tick the link went down in, + 5
    assert f["missed"] >= n * (CUT_S / f["dt"] - WATCHDOG_PERIODS)
    assert f["recover_s"] < 5.0
    assert "dead" not in summary["final_states"].values()


@pytest.mark.slow  # minutes of real-time processes: `pytest -m slow`
@needs_netns
def test_after_a_3_s_cut_in_realtime_the_transport_succeeds(tmp_path: Path) -> None:
    # The e-puck team: 8 robots, the product's controllers, 119 s of real time without
    # a cut; cut 20 s in, while the formation travels.
    scenario = tmp_path / "epuck.toml"
    scenario.write_text((REPO / "world_server/scenarios/paper-epuck-experiment.toml")
                        .read_text().replace("max_time = 900.0", "max_time = 240.0"))
    summary, f = realtime_cut(tmp_path, scenario, [], 400, None)
    assert summary["success"], summary["reason"]
    assert f["stop_periods"] <= WATCHDOG_PERIODS + 1
    assert f["recover_s"] < 5.0


#: The Zenoh lease (s): a cut longer than this also loses the liveliness tokens.
LEASE = 10.0


@needs_netns
@pytest.mark.parametrize("cut_s", [
    CUT_S,  # about 20 s: in the default suite
    # longer than the lease: the tokens go, the world waits for the sessions to come back
    pytest.param(15.0, marks=pytest.mark.slow)])
def test_a_cut_in_lockstep_costs_a_few_timeouts_and_never_hangs(tmp_path: Path,
                                                                 cut_s: float) -> None:
    scenario = tmp_path / "short.toml"
    scenario.write_text((REPO / "world_server/scenarios/paper-one-obstacle.toml").read_text()
                        .replace("max_time = 600.0", "max_time = 10.0"))
    with Hosts(str(os.getpid() % 100000 + 2)) as hosts:
        run = CutRun(hosts, tmp_path, scenario, "lockstep",
                     ["--controller", f"{TEST_CONTROLLERS}:wander"])
        try:
            cut_tick, _, up_tick, up_at = run.cut(CUT_AT_TICK, cut_s)
            run.wait_tick(up_tick + 2, 60)  # bounded: the run goes on after the link is back
            recover_s = next(at for tick, at in run.ticks if tick >= up_tick + 2) - up_at
            summary = run.summary(timeout=300)
        finally:
            run.close()
    missed = summary["dropped_packets"]["timeouts"]
    cut_ticks = len({t for t, _ in run.ticks if cut_tick <= t <= up_tick})
    print(f"\nlockstep, cut at tick {cut_tick} for {cut_s:.0f} s: the cut lasted "
          f"{cut_ticks} ticks; {missed} missed acts (each a {ACT_TIMEOUT:.0f} s wait); the "
          f"run went on {recover_s:.2f} s after the link came back; {summary['reason']} "
          f"after {summary['ticks']} ticks")
    n = summary["robots"]
    assert summary["reason"] == "max_time" and summary["ticks"] == 200  # to its end
    assert "dead" not in summary["final_states"].values()
    # a few 2 s ticks; past the lease the world waits for the sessions instead.
    # At least one: a cut that falls between ticks blocks the next sense
    # packets (every robot misses that act), but one that falls mid-tick,
    # with most acts in, times out only the few still outstanding, and the
    # next tick's packets, sent while the link is down, arrive once it is up
    # within that tick's wait (seen under load: "the cut lasted 2 ticks; 2
    # missed acts").
    assert 1 <= missed <= n * (min(cut_s, LEASE) / ACT_TIMEOUT + 3)
    assert recover_s < 3 * ACT_TIMEOUT + 5
    if cut_s > LEASE:
        assert "every robot is back" in (tmp_path / "world.log").read_text()

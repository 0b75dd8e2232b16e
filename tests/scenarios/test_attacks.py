"""The hostile tester's attacks on a run's bus, open and with ``--secure``.

Without ``--secure`` the first test documents what any client on the network
can do: read every robot's sense stream (and the leader's config, until the
leader holds its id), steer G3 with forged acts, kill G5. A far-future forged
sense packet no longer stalls the run (the agent refuses a jump no silence
paid for). With ``--secure`` the router refuses all of it: a client without a
certificate of the run's CA cannot connect, and one holding robot G3's
credentials receives nothing of G4's and reaches no one with what it publishes
on G4's, L's or G5's keys; the router's trace log names each denial, and the
run's trajectory is a clean run's.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import msgpack
import pytest
import zenoh

from robot_agent import keys
from robot_agent.zenoh_link import make_config
from tests.support.procs import REPO, WANDER, env, free_port, swarm, wait_for

SHORT = ["--set", "max_time=10"]
ACL_LOG = "zenoh::net::routing::interceptor::access_control=trace"


@pytest.fixture(scope="module")
def clean_hash() -> str:
    out = swarm("run", "paper-one-obstacle", *WANDER, *SHORT, "--no-record", "--json",
                "--quiet", "--mode", "inproc")
    return str(out["trajectory_sha256"])


def launch(run: str, listen: str, err: Path, *extra: str, log: bool = False
           ) -> subprocess.Popen[str]:
    """``swarm run`` in the background; its stderr (the router's log) goes to ``err``,
    a file: a pipe nobody reads while the run goes on would fill and block it."""
    with open(err, "w") as f:
        return subprocess.Popen(
            [sys.executable, "-m", "swarm_tools.cli", "run", "paper-one-obstacle", *WANDER,
             *SHORT, "--no-record", "--json", "--quiet", "--run", run, "--listen", listen,
             *extra],
            stdout=subprocess.PIPE, stderr=f, text=True, cwd=REPO,
            env={**env(), **({"RUST_LOG": ACL_LOG} if log else {})})


def open_session(conf: zenoh.Config, timeout: float = 60.0) -> zenoh.Session:
    deadline = time.monotonic() + timeout
    while True:
        try:
            return zenoh.open(conf)
        except zenoh.ZError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def finish(launcher: subprocess.Popen[str], err: Path) -> tuple[dict[str, Any], str]:
    out, _ = launcher.communicate(timeout=300)
    log = err.read_text()
    assert out.strip(), log[-3000:]
    return json.loads(out.strip().splitlines()[-1]), log


def sense_packet(tick: int) -> bytes:
    return msgpack.packb({"ver": 1, "tick": tick, "time": tick * 0.05, "ranges": [0.01] * 24,
                          "nbrs": [], "heading": 0.0, "odom": [0.0, 0.0], "inbox": [],
                          "pose": None})


def act_packet(rid: str, tick: int) -> bytes:
    return msgpack.packb({"ver": 1, "id": rid, "tick": tick, "v": -0.25, "omega": 2.5,
                          "outbox": [], "state": "forged"})


class Attacker:
    """Everything the tester tried, from one session, against one run."""

    def __init__(self, session: zenoh.Session, run: str, steer: str) -> None:
        self.session, self.run, self.steer = session, run, steer
        self.sniffed = 0
        self.forged = 0
        self._subs: list[Any] = []

    def start(self, tick: int) -> None:
        s, run = self.session, self.run

        def sniff(sample: zenoh.Sample) -> None:
            # Not the forgery below, which the session delivers to itself.
            if msgpack.unpackb(sample.payload.to_bytes())["tick"] != tick + 150:
                self.sniffed += 1

        def steer(sample: zenoh.Sample) -> None:
            # Answer the steered robot's sense packet before it can.
            t = msgpack.unpackb(sample.payload.to_bytes())["tick"]
            if t == tick + 150:
                return  # the forgery below, delivered by the session to itself
            s.put(keys.act_key(run, self.steer), act_packet(self.steer, t))
            self.forged += 1

        self._subs.append(s.declare_subscriber(keys.sense_key(run, "G4"), sniff))
        self._subs.append(s.declare_subscriber(keys.sense_key(run, self.steer), steer))
        s.put(keys.sense_key(run, "G4"), sense_packet(tick + 150))
        s.put(keys.fault_key(run, "G5"), msgpack.packb({"kill": True}))
        # Blind forged acts for G4 (a secured G3 cannot see G4's ticks): a spread of ticks.
        for t in range(tick, tick + 40):
            s.put(keys.act_key(run, "G4"), act_packet("G4", t))

    def leader_config(self) -> str | None:
        """What a query for L's config gets: ``"config"``, the world's refusal, or None."""
        for r in self.session.get(keys.config_key(self.run, "L"), timeout=3.0):
            if r.ok is not None:
                return "config"
            return r.err.payload.to_string()
        return None

    def stop(self) -> None:
        for sub in self._subs:
            sub.undeclare()


def watch_ticks(session: zenoh.Session, run: str) -> tuple[list[int], Any]:
    ticks: list[int] = []
    sub = session.declare_subscriber(
        keys.state_key(run), lambda s: ticks.append(msgpack.unpackb(s.payload.to_bytes())["tick"]))
    return ticks, sub


def test_an_open_bus_lets_any_client_read_steer_and_kill(clean_hash: str,
                                                         tmp_path: Path) -> None:
    run, port = "attack-open", free_port()
    launcher = launch(run, f"tcp/127.0.0.1:{port}", tmp_path / "err")
    session = open_session(make_config("client", connect=[f"tcp/127.0.0.1:{port}"]))
    try:
        ticks, sub = watch_ticks(session, run)
        wait_for(lambda: len(ticks) > 5, 120, "the run to tick")
        attacker = Attacker(session, run, steer="G3")
        attacker.start(ticks[-1])
        got_config = attacker.leader_config()
        wait_for(lambda: attacker.forged > 20, 60, "forged acts")
        attacker.stop()
        sub.undeclare()
    finally:
        session.close()
    summary, _ = finish(launcher, tmp_path / "err")
    assert attacker.sniffed > 0  # G4's sense stream
    # L's config (map, team, gains) is refused only because L holds its id by then:
    # a client that asks before L starts gets it.
    assert got_config is not None and "already" in got_config, got_config
    assert summary["agent_exit_codes"]["G5"] == -9  # it SIGKILLed itself on order
    assert summary["trajectory_sha256"] != clean_hash  # G3 (and G4) were steered
    # One forged sense packet 150 ticks ahead cost G4 nothing: no stalled lockstep.
    assert summary["dropped_packets"]["timeouts"] <= 5, summary["dropped_packets"]


def test_secure_refuses_every_attack_and_keeps_the_clean_trajectory(
    clean_hash: str, tmp_path: Path
) -> None:
    run, port = "attack-secure", free_port()
    creds = tmp_path / "creds"
    assert swarm("secure", "paper-one-obstacle", "--out", str(creds), "--run", run,
                 "--observer", "monitor", check_json=False)["_returncode"] == 0
    launcher = launch(run, f"tls/127.0.0.1:{port}", tmp_path / "err", "--secure",
                      "--credentials", str(creds), log=True)
    endpoint = f"tls/127.0.0.1:{port}"
    monitor = open_session(make_config("client", connect=[endpoint],
                                       config_file=str(creds / "monitor.json5")))
    try:
        ticks, sub = watch_ticks(monitor, run)
        wait_for(lambda: len(ticks) > 5, 120, "the run to tick")
        # No certificate, or no TLS: no session at all.
        with pytest.raises(zenoh.ZError):
            zenoh.open(make_config("client", connect=[f"tcp/127.0.0.1:{port}"]))
        no_cert = make_config("client", connect=[endpoint])
        no_cert.insert_json5("transport/link/tls/root_ca_certificate",
                             json.dumps(str(creds / "ca.pem")))
        with pytest.raises(zenoh.ZError):
            zenoh.open(no_cert)
        # Robot G3's own credentials, used against the others.
        g3 = zenoh.open(make_config("client", connect=[endpoint],
                                    config_file=str(creds / "G3.json5")))
        try:
            attacker = Attacker(g3, run, steer="G4")
            attacker.start(ticks[-1])
            got_config = attacker.leader_config()
            seen = len(ticks)
            wait_for(lambda: len(ticks) > seen + 40, 120, "40 more ticks")
            attacker.stop()
        finally:
            g3.close()
        sub.undeclare()
    finally:
        monitor.close()
    summary, err = finish(launcher, tmp_path / "err")
    assert attacker.sniffed == 0 and attacker.forged == 0 and got_config is None
    assert summary["agent_exit_codes"]["G5"] == 0
    assert summary["dropped_packets"]["timeouts"] == 0
    assert summary["trajectory_sha256"] == clean_hash
    prefix = keys.run_prefix(run) + "/robot/"
    for denial in (f"Declare/Undeclare Subscriber (ingress) on {prefix}G4/sense",
                   f"Put (ingress) on {prefix}G4/act",
                   f"Put (ingress) on {prefix}G5/fault",
                   f"Put (ingress) on {prefix}G4/sense",
                   f"Query (ingress) on {prefix}L/config"):
        assert any("CertCommonName(G3)" in line and f"unauthorized to {denial}" in line
                   for line in err.splitlines()), denial



"""Every Zenoh key expression the project uses, built here and nowhere else.

Each robot's keys live under its own prefix ``swarm/<run>/robot/<id>/`` so that
an access-control rule per robot can allow it exactly its own keys.
"""

from __future__ import annotations

import re

_ID = re.compile(r"^[A-Za-z0-9_-]+$")


def _check(part: str, what: str) -> str:
    if not _ID.match(part):
        raise ValueError(f"{what} {part!r} may only hold letters, digits, '-' and '_'")
    return part


def run_prefix(run: str) -> str:
    return f"swarm/{_check(run, 'run name')}"


def robot_prefix(run: str, robot_id: str) -> str:
    return f"{run_prefix(run)}/robot/{_check(robot_id, 'robot id')}"


def sense_key(run: str, robot_id: str) -> str:
    """World (or gateway) to robot: one sense packet per tick."""
    return f"{robot_prefix(run, robot_id)}/sense"


def act_key(run: str, robot_id: str) -> str:
    """Robot to world: one act packet per tick."""
    return f"{robot_prefix(run, robot_id)}/act"


def alive_key(run: str, robot_id: str) -> str:
    """Liveliness token an agent holds while its controller runs."""
    return f"{robot_prefix(run, robot_id)}/alive"


def config_key(run: str, robot_id: str) -> str:
    """Queryable on the world server that answers a robot's AgentConfig."""
    return f"{robot_prefix(run, robot_id)}/config"


def all_configs(run: str) -> str:
    return f"{run_prefix(run)}/robot/*/config"


def fault_key(run: str, robot_id: str) -> str:
    """World to robot: fault injection (``{"kill": true}`` makes the agent SIGKILL itself)."""
    return f"{robot_prefix(run, robot_id)}/fault"


def radio_key(run: str, robot_id: str) -> str:
    """Hardware gateway to gateways: a robot's radio outbox, once per period.

    In simulation the world carries the radio; on real robots the gateways do,
    and each receiver keeps only senders within ``comm_range`` by tracker poses."""
    return f"{robot_prefix(run, robot_id)}/radio"


def all_radio(run: str) -> str:
    return f"{run_prefix(run)}/robot/*/radio"


def stats_key(run: str, robot_id: str) -> str:
    """Queryable on an agent or gateway: its runtime and link statistics (JSON)."""
    return f"{robot_prefix(run, robot_id)}/stats"


def all_stats(run: str) -> str:
    return f"{run_prefix(run)}/robot/*/stats"


def tracker_key(run: str, robot_id: str) -> str:
    """Tracking system to gateways: one robot's pose (``robot_agent.hardware.tracker``).

    Outside the robot's own prefix: the tracker, not the robot, publishes it."""
    return f"{run_prefix(run)}/tracker/{_check(robot_id, 'robot id')}/pose"


def all_tracker(run: str) -> str:
    return f"{run_prefix(run)}/tracker/*/pose"


def tracker_id_of(key: str) -> str | None:
    """The robot id in a ``swarm/<run>/tracker/<id>/pose`` key, or None."""
    parts = key.split("/")
    if len(parts) == 5 and parts[0] == "swarm" and parts[2] == "tracker" and parts[4] == "pose":
        return parts[3]
    return None


def all_acts(run: str) -> str:
    return f"{run_prefix(run)}/robot/*/act"


def all_alive(run: str) -> str:
    return f"{run_prefix(run)}/robot/*/alive"


def robot_id_of(key: str) -> str | None:
    """The robot id in a ``swarm/<run>/robot/<id>/...`` key, or None."""
    parts = key.split("/")
    if len(parts) >= 4 and parts[0] == "swarm" and parts[2] == "robot":
        return parts[3]
    return None


def world_alive_key(run: str) -> str:
    """Liveliness token the world server (or gateway) holds while its run is on."""
    return f"{run_prefix(run)}/world/alive"


def world_end_key(run: str) -> str:
    """World to agents: the run is over (msgpack ``{"reason": str, "success": bool}``)."""
    return f"{run_prefix(run)}/world/end"


def status_key(run: str) -> str:
    """World to monitors: progress once per tick (sim time, objects' distances)."""
    return f"{run_prefix(run)}/status"


def state_key(run: str) -> str:
    """World to monitors and recorders: every robot's and object's pose each tick."""
    return f"{run_prefix(run)}/state"


def event_key(run: str) -> str:
    """World to monitors: events (state changes, kills, drops, success)."""
    return f"{run_prefix(run)}/event"


def control_key(run: str) -> str:
    """Launcher and world: run control (start, stop, kill requests)."""
    return f"{run_prefix(run)}/control"


def monitor_keys(run: str) -> tuple[str, ...]:
    """What a monitor (recorder, Foxglove bridge, ``swarm replay``) may subscribe to."""
    return (status_key(run), state_key(run), event_key(run))

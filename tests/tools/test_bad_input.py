"""What a hostile tester fed the loader: each one exits 2 with one line, no traceback.

Every numeric scenario field has a physical range (``world_server.scenario.LIMITS``);
the summary is JSON even if physics diverged.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from swarm_tools.cli import main

from world_server.loop import DropCounter, InprocLink, Simulation, make_runtimes
from world_server.scenario import LIMITS, MAX_SENSOR_ANGLES, load_scenario

REPO = Path(__file__).resolve().parents[2]
BASE = (REPO / "world_server/scenarios/paper-one-obstacle.toml").read_text()

#: (--set item, the field the one line must name)
OVERRIDES = [
    ("max_time=1e308", "max_time"),
    ("world.dt=1e-300", "world.dt"),
    ("world.physics_substeps=1000000000", "world.physics_substeps"),
    ("objects[0].mass=1e308", "objects[0].mass"),
    ("robot.max_speed=1e308", "robot.max_speed"),
    ("robot.sensing_range=1e308", "robot.sensing_range"),
    ("robot.comm_range=1e308", "robot.comm_range"),
    ("robot.radius=1e-9", "robot.radius"),
    ("world.size=[1e308, 2.0]", "world.size"),
    ("formation.heading=1e300", "formation.heading"),
    ("formation.guiders=100000", "formation.guiders"),
    ("faults.sensor_noise=1e300", "faults.sensor_noise"),
    ("obstacles[0].box.angle_deg=1e300", "obstacles[0].box.angle_deg"),
    ("robot.sensor_angles_deg=[1e300]", "robot.sensor_angles_deg[0]"),
    # within every range, but 10^7 s at 0.1 ms per tick is 10^11 ticks
    ("max_time=1e6", "max_time"),
]


def one_line_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    assert main(argv) == 2
    out = capsys.readouterr()
    lines = out.err.strip().splitlines()
    assert len(lines) == 1, out.err
    assert out.out == ""
    return lines[0]


@pytest.mark.parametrize(("item", "field"), OVERRIDES, ids=[o[0] for o in OVERRIDES])
def test_an_absurd_value_exits_2_with_one_line(
    item: str, field: str, capsys: pytest.CaptureFixture[str]
) -> None:
    extra = ["--set", "world.dt=1e-4"] if item == "max_time=1e6" else []
    line = one_line_exit_2(["run", "paper-one-obstacle", "--mode", "inproc", "--no-record",
                            "--set", item, *extra], capsys)
    assert f": {field}: " in line


def test_200000_sensor_angles_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "many.toml"
    angles = ", ".join(str(i % 360 - 180) for i in range(200_000))
    path.write_text(BASE + f"\n[robot]\nsensor_angles_deg = [{angles}]\n")
    line = one_line_exit_2(["run", str(path), "--mode", "inproc", "--no-record"], capsys)
    assert "robot.sensor_angles_deg" in line and str(MAX_SENSOR_ANGLES) in line


def test_a_toml_array_nested_5000_deep_exits_2(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "deep.toml"
    path.write_text(BASE + "\nx = " + "[" * 5000 + "]" * 5000 + "\n")
    line = one_line_exit_2(["run", str(path), "--mode", "inproc", "--no-record"], capsys)
    assert ": toml: " in line and "nested" in line
    deep = "[" * 5000 + "]" * 5000
    line = one_line_exit_2(["run", "paper-one-obstacle", "--mode", "inproc", "--no-record",
                            "--set", f"robot.sensor_angles_deg={deep}"], capsys)
    assert "nested" in line


def test_the_real_process_refuses_max_time_1e308_without_a_traceback() -> None:
    out = subprocess.run([sys.executable, "-m", "swarm_tools.cli", "run", "paper-one-obstacle",
                          "--set", "max_time=1e308", "--no-record"],
                         capture_output=True, text=True, timeout=60, cwd=REPO)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_every_range_holds_its_default() -> None:
    s = load_scenario("paper-one-obstacle")
    for value, key in ((s.max_time, "max_time"), (s.dt, "world.dt"),
                       (s.physics_substeps, "world.physics_substeps"),
                       (s.robot.max_speed, "robot.max_speed"),
                       (s.robot.sensing_range, "robot.sensing_range"),
                       (s.objects[0].mass, "objects[].mass")):
        lo, hi, _ = LIMITS[key]
        assert lo <= value <= hi, key


def test_a_diverged_run_ends_with_a_json_summary(monkeypatch: pytest.MonkeyPatch) -> None:
    scenario = load_scenario("paper-one-obstacle", overrides={"max_time": 1.0})
    drops = DropCounter("world")
    sim = Simulation(scenario, InprocLink(make_runtimes(scenario), drops), drops)
    poses = sim.world.object_poses

    def nan_poses() -> np.ndarray:
        return poses() * math.nan

    monkeypatch.setattr(sim.world, "object_poses", nan_poses)
    summary = sim.run()
    assert summary["reason"] == "diverged" and not summary["success"]
    json.dumps(summary, allow_nan=False)

"""A bad scenario ends every command with exit status 2 and one line naming file and field."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from swarm_tools.cli import main

from tests.world_server.test_scenario import BAD_CASES

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(("text", "field", "words"), [c[1:] for c in BAD_CASES],
                         ids=[c[0] for c in BAD_CASES])
def test_swarm_run_refuses_each_bad_file_with_one_line(
    text: str, field: str, words: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["run", str(path), "--mode", "inproc", "--no-record"]) == 2
    out = capsys.readouterr()
    lines = out.err.strip().splitlines()
    assert len(lines) == 1, out.err
    assert str(path) in lines[0] and field in lines[0]
    assert out.out == ""


@pytest.mark.parametrize("command", [["run"], ["bench"], ["run", "--mode", "inproc"]])
def test_the_real_process_exits_2_without_a_traceback(command: list[str], tmp_path: Path) -> None:
    bad = tmp_path / "concave.toml"
    bad.write_text((REPO / "world_server/scenarios/paper-one-obstacle.toml").read_text()
                   + "\n[[obstacles]]\nvertices = [[4, 0.2], [5, 0.2], [4.5, 0.5], [5, 0.8],"
                     " [4, 0.8]]\n")
    out = subprocess.run([sys.executable, "-m", "swarm_tools.cli", *command[:1], str(bad),
                          *command[1:]], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert "obstacles[1]" in out.stderr and "concave" in out.stderr


def test_unknown_scenario_name_lists_the_builtins(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "paper-no-such-thing", "--mode", "inproc", "--no-record"]) == 2
    err = capsys.readouterr().err
    assert "paper-one-obstacle" in err and "Traceback" not in err


def test_a_bad_override_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "paper-one-obstacle", "--mode", "inproc", "--no-record",
                 "--set", "formation.guiders=7"]) == 2
    assert "formation.guiders" in capsys.readouterr().err

"""The small things a newcomer trips over, one test each (issue 21)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from swarm_tools.cli import build_parser, main
from swarm_tools.record import write_demo_record

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("run")
    write_demo_record(d / "record.mcap", cycles=1)
    return d


def test_inspect_takes_the_run_directory(run_dir: Path, capsys: pytest.CaptureFixture[str]
                                         ) -> None:
    assert main(["inspect", str(run_dir)]) == 0
    assert "record.mcap" in capsys.readouterr().out
    empty = run_dir / "empty"
    empty.mkdir()
    assert main(["inspect", str(empty)]) == 2
    assert "no record.mcap" in capsys.readouterr().err


def test_a_closed_pipe_ends_quietly(run_dir: Path) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "swarm_tools.cli", "inspect", str(run_dir)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=REPO)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # as `| head` does once it has its lines
    err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert "Traceback" not in err and "BrokenPipeError" not in err


def test_help_texts_show_no_rest_markup() -> None:
    parser = build_parser()
    texts = [parser.format_help()]
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    texts += [p.format_help() for p in sub.choices.values()]  # type: ignore[attr-defined]
    assert not [t for t in texts if "``" in t]


def test_scenarios_says_1_obstacle(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    assert "1 obstacles" not in out and "1 obstacle " in out


@pytest.mark.parametrize("flag", [["--mode", "inproc"], ["--out", "x"], ["--live"],
                                  ["--clock", "realtime"], ["--no-record"]])
def test_bench_refuses_the_flags_it_would_ignore(flag: list[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["bench", "paper-one-obstacle", *flag])
    assert exc.value.code == 2


def test_robot_agent_help_calls_run_and_id_required() -> None:
    out = subprocess.run([sys.executable, "-m", "robot_agent.main", "--help"],
                         capture_output=True, text=True, cwd=REPO, timeout=60).stdout
    required = out[out.index("required arguments:"):]
    assert "--run RUN" in required and "--id ROBOT_ID" in required
    assert "``" not in out

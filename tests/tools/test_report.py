"""``swarm report``: battery files, Wilson intervals, the page, resuming, a real cluster."""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

import pytest
from swarm_tools.batteryfile import KILL_PARAM, BatteryError, load_battery
from swarm_tools.cli import main
from swarm_tools.results import TIMING_HEADING, wilson

from tests.support.procs import REPO, free_port

HEAD = "format = 1\nname = 'x'\n"
BLOCK = "[[block]]\nname = 'a'\nscenarios = ['paper-no-obstacle']\n"

TINY = """
format = 1
name = "tiny"
seeds = [0, 1]
set = { max_time = 1.0 }

[[block]]
name = "noise"
scenarios = ["paper-epuck-experiment"]
sweep = { faults.sensor_noise = [0.005] }

[[block]]
name = "layouts"
layouts = { seed = 3, count = 2, kinds = ["epuck", "one"] }
seeds = [0]
set = { max_time = 0.5 }
"""


def test_wilson_intervals_match_the_formula_and_scipy() -> None:
    from scipy.stats import binomtest

    assert wilson(5, 10) == pytest.approx((0.236593, 0.763407), abs=1e-6)
    assert wilson(0, 10) == (0.0, pytest.approx(0.277533, abs=1e-6))
    assert wilson(10, 10) == (pytest.approx(0.722467, abs=1e-6), 1.0)
    for k, n in [(1, 1), (0, 1), (7, 40), (300, 342), (3, 7)]:
        ci = binomtest(k, n).proportion_ci(method="wilson")
        assert wilson(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)
    with pytest.raises(ValueError):
        wilson(0, 0)
    with pytest.raises(ValueError):
        wilson(3, 2)


def test_the_project_battery_holds_what_the_issue_asks() -> None:
    battery = load_battery(REPO / "docs" / "battery.toml")
    assert len(battery.runs) >= 300
    by_block = Counter(r.block for r in battery.runs)
    assert by_block["built-ins"] == 4
    scenarios = {r.scenario for r in battery.runs if r.block == "built-ins"}
    assert scenarios == {"paper-no-obstacle", "paper-one-obstacle", "paper-two-obstacles",
                         "paper-epuck-experiment"}
    kills = {(r.spec.overrides["faults.kill"][0]["robot"], dict(r.params)[KILL_PARAM])  # type: ignore[index]
             for r in battery.runs if r.block == "guider kills"}
    assert kills == {(f"G{i}", t) for i in range(1, 7) for t in (30.0, 60.0, 90.0)}
    swept = {(name, v) for r in battery.runs for name, v in r.params}
    assert {v for n, v in swept if n == "faults.sensor_noise"} == {0.0, 0.005, 0.01}
    assert {v for n, v in swept if n == "faults.radio_loss"} == {0.0, 0.1, 0.3}
    kinds = {r.scenario for r in battery.runs if r.block == "random layouts"}
    assert len(kinds) == 8 and all(k.startswith("random ") for k in kinds)
    assert {r.spec.method for r in battery.runs if r.block != "methods"} == {"eoh2022"}
    assert {r.spec.method for r in battery.runs if r.block == "methods"} == {
        "eoh2022", "caging", "occlusion", "cyclic-shift"}


@pytest.mark.parametrize(("text", "says"), [
    ("format = 1\nname = 'x'\n[[block]\n", "toml"),
    (HEAD + "seed = [1]\n" + BLOCK, "seed: unknown field; did you mean 'seeds'?"),
    ("format = 1\nname = 'x'\n[[block]]\nname = 'a'\nscenarios = ['paper-nope']\n",
     "block[0].scenarios[0]: 'paper-nope' is no file"),
    ("format = 1\nname = 'x'\n[[block]]\nname = 'a'\nscenarios = ['paper-no-obstacle']\n"
     "sweep = { 'formation.guiders' = 8 }\n", "block[0].sweep.formation.guiders: expected a"),
    ("format = 1\nname = 'x'\n[[block]]\nname = 'a'\nlayouts = { count = 2, kinds = ['spiral'] }\n",
     "unknown kind 'spiral'"),
    ("format = 2\nname = 'x'\n", "format: expected format = 1"),
    (HEAD + "seeds = [-1]\n" + BLOCK, "seeds: a seed is an integer >= 0"),
    ("format = 1\nname = 'x'\n[[block]]\nname = 'a'\n", "give either scenarios"),
    # loads, but no run of the block does: a mistake, not a result
    ("format = 1\nname = 'x'\n[[block]]\nname = 'a'\nscenarios = ['paper-no-obstacle']\n"
     "sweep = { 'faults.sensor_nose' = [0.0] }\n", "block 'a': no run loads"),
    ("format = 1\nname = 'x'\nmethods = ['cagin']\n[[block]]\nname = 'a'\n"
     "scenarios = ['paper-no-obstacle']\n", "method cagin not available"),
])
def test_a_bad_battery_is_one_line_and_exit_status_2(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, says: str) -> None:
    path = tmp_path / "b.toml"
    path.write_text(text)
    assert main(["report", str(path), "--cache", str(tmp_path / "c"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"swarm report: {path}") and says in err and err.count("\n") == 1
    assert not (tmp_path / "results.md").exists()


def test_a_missing_battery_and_an_unreachable_scheduler_are_usage_errors(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    assert main(["report", str(tmp_path / "none.toml")]) == 2
    assert "cannot read it" in capsys.readouterr().err
    with pytest.raises(BatteryError):
        load_battery(tmp_path / "none.toml")
    path = tmp_path / "b.toml"
    path.write_text(TINY)
    monkeypatch.setattr("swarm_tools.engine.CONNECT_TIMEOUT", 1.0)
    code = main(["report", str(path), "--scheduler", f"tcp://127.0.0.1:{free_port()}",
                 "--cache", str(tmp_path / "c"), "--quiet"])
    assert code == 2
    assert "cannot reach the scheduler" in capsys.readouterr().err


def _page(out: Path) -> str:
    return (out / "results.md").read_text().split(TIMING_HEADING)[0]


@pytest.fixture(scope="module")
def local_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, str]:
    """The tiny battery run once on a local cluster: (battery, cache, the run's stdout)."""
    root = tmp_path_factory.mktemp("local")
    path = root / "tiny.toml"
    path.write_text(TINY)
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = main(["report", str(path), "--cache", str(root / "c"), "--jobs", "2", "--quiet",
                     "--out", str(root / "a")])
    assert code == 0
    return path, root / "c", stdout.getvalue()


def test_a_rerun_takes_every_run_from_the_cache_and_writes_the_same_page(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        local_run: tuple[Path, Path, str]) -> None:
    path, cache, stdout = local_run
    assert "4 runs: 4 run now, 0 from the cache, 0 invalid; 0 failed" in stdout
    args = ["report", str(path), "--cache", str(cache), "--jobs", "2", "--quiet"]
    assert main([*args, "--dry-run"]) == 0
    assert "noise: 2 runs, 0 invalid, 2 cached" in capsys.readouterr().out
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    assert "4 runs: 0 run now, 4 from the cache" in capsys.readouterr().out
    first = path.parent / "a"
    assert (first / "results.md").read_text() == (tmp_path / "b" / "results.md").read_text()
    page = _page(first)
    assert "| paper-epuck-experiment | 0.005 | eoh2022 | 2 | 0 | 0 % | 0-66 % |" in page
    assert "| random epuck | eoh2022 | 1 |" in page and "| random one | eoh2022 | 1 |" in page
    assert (first / "results" / "success-faults.sensor_noise.png").stat().st_size > 0


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[str]:
    """A ``dask scheduler`` and two ``dask worker`` processes on loopback."""
    port = free_port()
    addr = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "dask"]
    commands = [[*dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                 "--no-dashboard"]]
    commands += [[*dask, "worker", addr, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                  "--host", "127.0.0.1", "--name", f"w{i}"] for i in range(2)]
    logs = [open(tmp_path / f"dask-{i}.log", "w") for i in range(3)]  # noqa: SIM115
    procs = [subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=log)
             for cmd, log in zip(commands, logs, strict=True)]
    try:
        from distributed import Client

        deadline = time.monotonic() + 60
        while True:  # the scheduler listens once it has started: wait for that, then the workers
            try:
                with Client(addr, timeout=5) as client:
                    client.wait_for_workers(2, timeout=max(1.0, deadline - time.monotonic()))
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
        yield addr
    finally:  # the workers first: a worker whose scheduler is gone waits to reconnect
        for group in (procs[1:], procs[:1]):
            for p in group:
                p.terminate()
            for p in group:
                try:
                    p.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        for log in logs:
            log.close()


def test_a_separate_scheduler_and_workers_give_the_local_clusters_table(
        tmp_path: Path, cluster: str, local_run: tuple[Path, Path, str]) -> None:
    path, _, _ = local_run
    assert main(["report", str(path), "--quiet", "--scheduler", cluster,
                 "--cache", str(tmp_path / "c"), "--out", str(tmp_path / "remote")]) == 0
    from distributed import Client

    with Client(cluster, timeout=10) as client:  # the runs ran there, on its two workers
        executed = client.run(lambda dask_worker: dask_worker.state.executed_count)
    assert len(executed) == 2 and sum(executed.values()) == 4
    local = path.parent / "a"
    assert _page(tmp_path / "remote") == _page(local)
    rows = [json.loads((where / "results" / "rows.json").read_text())
            for where in (tmp_path / "remote", local)]
    hashes = [r["trajectory_sha256"] for r in rows[0]]
    assert hashes == [r["trajectory_sha256"] for r in rows[1]]  # to the bit
    assert len(set(hashes)) == 4  # seeds 0 and 1 drew different noise


def test_the_page_groups_replicates_and_keeps_failed_runs_apart() -> None:
    from swarm_tools.batteryfile import Battery
    from swarm_tools.results import results_markdown

    def row(seed: int, ok: bool, t: float, h: str, **more: object) -> dict[str, object]:
        return {"block": "b", "scenario": "s", "case": "s", "method": "eoh2022", "seed": seed,
                "params": {"faults.radio_loss": 0.1}, "key": h, "status": "ran",
                "success": ok, "outcome": "success" if ok else "max_time", "time_s": t,
                "escaped": not ok, "contacts": 2, "distances": [0.1 if ok else 1.5],
                "trajectory_sha256": h, "worst_step_cpu_ms": 1.5 + seed,
                "worst_step_ms": 3.0, **more}

    rows = [row(0, True, 10.0, "a"), row(1, True, 20.0, "b"), row(2, False, 99.0, "b"),
            {**row(3, False, 0.0, "c"), "status": "lost", "reason": "its worker died"}]
    battery = Battery(name="t", description="", source="t.toml", blocks=("b",),
                      fixed={"b": {"max_time": 99.0}}, runs=())
    page = results_markdown(battery, rows, "swarm report t.toml", "code", {})
    line = "| s | 0.1 | eoh2022 | 3 | 2 | 67 % | 21-94 % | 15.0 | 20.0 | 1 | 6 | 2 | 1 |"
    assert line in page
    overview = page.split("## By block")[1].split("\n## ")[0]
    assert "| b | eoh2022 | 3 | 2 | 67 % | 21-94 % | 15.0 | 20.0 | 1 | 6 | 2 | 1 |" in overview
    assert "With `max_time = 99`." in page
    assert "- s, seed 2, eoh2022, faults.radio_loss = 0.1: max_time (to goal: 1.50 m)" in page
    assert "- b: s, seed 3, eoh2022: lost: its worker died" in page
    before, timing = page.split(TIMING_HEADING)
    assert "3.50" not in before  # timing stays in its own section
    assert "| b | s | eoh2022 | 3.50 | 3.00 |" in timing

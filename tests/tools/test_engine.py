"""The run engine: cache keys, the cache, resuming, failed runs as rows."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from swarm_tools.engine import (
    Engine,
    Job,
    RunCache,
    RunSpec,
    cache_key,
    code_version,
    plan,
    run_task,
)

from world_server.scenario import builtin_dir, load_scenario

SHORT = {"max_time": 0.5, "faults.sensor_noise": 0.005}


@pytest.fixture(scope="module")
def engine() -> Iterator[Engine]:
    with Engine(jobs=2, quiet=True) as e:
        yield e


def _specs(seeds: range) -> list[RunSpec]:
    return [RunSpec("paper-epuck-experiment", SHORT, seed=s) for s in seeds]


def test_the_key_follows_the_resolved_scenario_overrides_seed_method_and_code(
        tmp_path: Path) -> None:
    base = load_scenario("paper-epuck-experiment")
    key = cache_key(base, {}, 0, "eoh2022", "c1")
    # the same content under another name and with other comments: the same key
    text = (builtin_dir() / "paper-epuck-experiment.toml").read_text()
    copy = tmp_path / "elsewhere.toml"
    copy.write_text("# a copy\n" + text.replace("# the paper's count", ""))
    assert cache_key(load_scenario(str(copy)), {}, 0, "eoh2022", "c1") == key
    assert cache_key(load_scenario("paper-epuck-experiment"), {}, 0, "eoh2022", "c1") == key
    # anything that shapes the run: another key
    moved = load_scenario(str(copy), overrides={"goal.radius": 0.11})
    changed = [
        cache_key(moved, {}, 0, "eoh2022", "c1"),
        cache_key(base, {"max_time": 900.0}, 0, "eoh2022", "c1"),
        cache_key(base, {}, 1, "eoh2022", "c1"),
        cache_key(base, {}, 0, "caging", "c1"),
        cache_key(base, {}, 0, "eoh2022", "c2"),
    ]
    assert len(set(changed)) == len(changed) and key not in changed


def test_the_code_version_follows_the_source_files_only(tmp_path: Path) -> None:
    (tmp_path / "pkg").mkdir()
    src = tmp_path / "pkg" / "ctrl.py"
    src.write_text("GAIN = 1.0\n")
    first = code_version([tmp_path / "pkg"])
    (tmp_path / "pkg" / "notes.txt").write_text("not code")
    assert code_version([tmp_path / "pkg"]) == first
    src.write_text("GAIN = 1.5\n")
    assert code_version([tmp_path / "pkg"]) != first
    assert code_version() == code_version()  # the checkout's: stable


def test_planning_makes_invalid_rows_and_names_an_unknown_method() -> None:
    planned = plan([RunSpec("paper-epuck-experiment", {"formation.guiders": 7}),
                    RunSpec("no-such-scenario"),
                    RunSpec("paper-epuck-experiment", SHORT, method="cagin"),
                    RunSpec("paper-epuck-experiment", SHORT, seed=3),
                    RunSpec("paper-epuck-experiment", SHORT, method="caging")], code="c")
    bad = planned[:3]
    assert all(isinstance(p, dict) and p["status"] == "invalid" for p in bad)
    assert "even" in bad[0]["reason"] and "no-such-scenario" in bad[1]["reason"]
    assert bad[2]["reason"].startswith("method cagin not available: unknown method")
    assert "did you mean 'caging'" in bad[2]["reason"]
    job = planned[3]
    assert isinstance(job, Job) and job.payload["overrides"]["seed"] == 3
    caging = planned[4]
    assert isinstance(caging, Job) and caging.payload["overrides"]["method"] == "caging"


def test_a_worker_with_other_code_refuses_the_run() -> None:
    job = plan(_specs(range(1)))[0]
    assert isinstance(job, Job)
    out = run_task({**job.payload, "code": "not-this-checkout"})
    assert out["status"] == "lost" and "same checkout" in out["reason"]
    assert run_task(job.payload)["status"] == "ran"


def test_the_cache_writes_whole_files_and_ignores_a_damaged_one(tmp_path: Path) -> None:
    cache = RunCache(tmp_path / "c")
    row = {"key": "ab" + "0" * 62, "status": "ran", "summary": {"x": 1}, "cached": False}
    cache.put(row)
    assert cache.get(row["key"]) == {k: v for k, v in row.items() if k != "cached"}
    assert not list(cache.path(row["key"]).parent.glob(".tmp-*"))
    cache.path(row["key"]).write_text('{"key": "ab')  # cut short by a crash elsewhere
    assert cache.get(row["key"]) is None


def test_an_interrupted_run_resumes_with_only_the_missing_runs(
        engine: Engine, tmp_path: Path) -> None:
    cache = RunCache(tmp_path / "cache")
    planned = plan(_specs(range(4)))
    seen: list[dict[str, Any]] = []

    def interrupt_after_two(row: dict[str, Any]) -> None:
        seen.append(row)
        if len(seen) == 2:
            raise KeyboardInterrupt  # Ctrl-C, as the client sees it

    with pytest.raises(KeyboardInterrupt):
        engine.run(planned, cache=cache, on_row=interrupt_after_two)
    stored = sorted(cache.root.rglob("*.json"))
    assert len(stored) == 2
    before = {p: p.stat().st_mtime_ns for p in stored}
    rows = engine.run(planned, cache=cache)
    assert [r["cached"] for r in rows].count(True) == 2
    assert all(r["status"] == "ran" for r in rows)
    assert {p: p.stat().st_mtime_ns for p in stored} == before  # not redone
    assert len(list(cache.root.rglob("*.json"))) == 4
    again = engine.run(planned, cache=cache)
    assert all(r["cached"] for r in again)
    hashes = [r["summary"]["trajectory_sha256"] for r in rows]
    assert [r["summary"]["trajectory_sha256"] for r in again] == hashes
    assert len(set(hashes)) == 4  # the seeds draw different noise


def test_a_run_that_raises_or_kills_its_worker_is_a_failed_row(
        engine: Engine, tmp_path: Path) -> None:
    from tests.support import tasks

    cache = RunCache(tmp_path / "cache")
    planned = plan(_specs(range(2)))
    rows = engine.run(planned, cache=cache, task=tasks.raises)
    assert [r["status"] for r in rows] == ["error", "error"]
    assert "RuntimeError: boom in builtin:paper-epuck-experiment" in rows[0]["reason"]
    odd = engine.run(plan(_specs(range(5, 6))), task=tasks.not_a_row)
    assert odd[0]["status"] == "error" and "not a row" in odd[0]["reason"]
    lost = engine.run(plan(_specs(range(2, 3))), cache=cache, task=tasks.dies)
    assert lost[0]["status"] == "lost" and "died" in lost[0]["reason"]
    assert not cache.path(lost[0]["key"]).exists()  # a lost run is tried again next time
    stored = json.loads(cache.path(rows[0]["key"]).read_text())
    assert stored["status"] == "error"
    # and the engine goes on: the next runs run
    assert engine.run(plan(_specs(range(2, 3))))[0]["status"] == "ran"
    assert os.getpid()  # (this process survived it all)

"""The run engine: many inproc runs on Dask distributed, cached by their inputs.

What ``swarm report``, ``swarm sweep`` and ``swarm battery`` share. A
:class:`RunSpec` names one run (a scenario, overrides, a seed, a method);
:func:`plan` loads and validates each on this machine (the client), so a
scenario that does not load is an ``invalid`` row at once and every job
carries its scenario's TOML text (a worker on another machine needs no
files); :class:`Engine` runs the jobs on an embedded ``LocalCluster`` (worker
processes, one per core, one thread each) or on the cluster of
``--scheduler tcp://HOST:8786``, with a progress bar and an ETA.

Every spec ends as one row, in the order given (a dict, JSON as it stands):

* ``status``: ``ran`` (the run ended: success or not, ``summary`` holds
  :func:`world_server.loop.run_inproc`'s summary), ``invalid`` (the scenario
  with its overrides does not load), ``error`` (the run raised), or ``lost``
  (the worker died, the cluster went away, or the worker's code is not this
  checkout's); ``reason`` says why for all but ``ran``;
* ``spec``: the run's scenario, overrides, seed and method;
* ``key``: the cache key (:func:`cache_key`), ``None`` for an invalid run;
* ``cached``: whether the row came from the cache.

The cache (:class:`RunCache`) keeps one JSON file per key, written atomically
as each run ends: an interrupted battery keeps what it ran, and a rerun runs
only what is missing. ``ran`` and ``error`` rows are cached (they follow from
the inputs); ``lost`` rows are not (the next try may well succeed).
"""

from __future__ import annotations

import asyncio
import dataclasses
import hashlib
import json
import logging
import os
import signal
import sys
import tempfile
import traceback
import uuid
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, TextIO

from world_server.scenario import Scenario, ScenarioError, load_scenario, load_scenario_text

#: The method a spec runs when it names none: the paper's (Eoh 2022).
DEFAULT_METHOD = "eoh2022"
#: Bumped when a row's or a key's layout changes: older cache files are not read.
ENGINE_FORMAT = 1
#: Seconds to wait for ``--scheduler`` to answer before giving up.
CONNECT_TIMEOUT = 15.0
#: A run whose worker dies this many times is ``lost`` (Dask's retries on a
#: local cluster; a deterministic crash should not restart every worker).
LOCAL_ALLOWED_FAILURES = 1

Row = dict[str, Any]
Task = Callable[[dict[str, Any]], dict[str, Any]]


class EngineError(Exception):
    """The engine cannot run at all (no scheduler, no cache directory): one line for a user."""


@dataclass(frozen=True)
class RunSpec:
    """One run to make."""

    scenario: str
    """A built-in scenario's name or a path (the name of ``text`` when given)."""
    overrides: Mapping[str, object] = field(default_factory=dict)
    """Dotted-path overrides (:func:`world_server.scenario.apply_overrides`)."""
    seed: int | None = None
    """The seed (an override of ``seed``); ``None``: the scenario's or the overrides'."""
    method: str = DEFAULT_METHOD
    """The transport method; a non-default one is passed as the ``method`` field."""
    text: str | None = None
    """The scenario's TOML when it is no file (a drawn layout); ``scenario`` names it."""

    def effective_overrides(self) -> dict[str, object]:
        ov = dict(self.overrides)
        if self.seed is not None:
            ov["seed"] = self.seed
        if self.method != DEFAULT_METHOD:
            ov["method"] = self.method
        return ov

    def describe(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "overrides": dict(self.overrides),
                "seed": self.seed, "method": self.method}


@dataclass(frozen=True)
class Job:
    """A spec that loads: what a worker needs, and its cache key."""

    spec: RunSpec
    key: str
    payload: dict[str, Any]


# ---------------------------------------------------------------------------
# Keys


def code_version(roots: Iterable[Path] | None = None) -> str:
    """A hash of every ``.py`` file under ``robot_agent/`` and ``world_server/``
    (or ``roots``) and of the physics and numerics libraries' versions: a
    changed controller or world is a changed result."""
    if roots is None:
        import robot_agent
        import world_server

        roots = [Path(robot_agent.__file__).parent, Path(world_server.__file__).parent]
    import numpy
    import pymunk

    h = hashlib.sha256()
    for root in roots:
        for path in sorted(root.rglob("*.py")):
            h.update(f"{root.name}/{path.relative_to(root).as_posix()}\0".encode())
            h.update(path.read_bytes())
            h.update(b"\0")
    h.update(f"pymunk {pymunk.version} numpy {numpy.__version__}".encode())
    return h.hexdigest()[:20]


@lru_cache(maxsize=1)
def _worker_code_version() -> str:
    return code_version()


#: Fields of :class:`Scenario` that do not shape a run: where it came from, its
#: text (comments, layout), its description and warnings. The overrides are
#: keyed on their own.
_NOT_CONTENT = ("source", "text", "description", "overrides", "warnings")


def scenario_identity(scenario: Scenario) -> dict[str, Any]:
    """The loaded, validated scenario as plain data: what the run depends on."""
    data = dataclasses.asdict(scenario)
    for name in _NOT_CONTENT:
        data.pop(name, None)
    return data


def cache_key(scenario: Scenario, overrides: Mapping[str, object], seed: int | None,
              method: str, code: str) -> str:
    """The SHA-256 of the resolved scenario, the overrides, the seed, the
    method and the code version, as canonical JSON."""
    doc = {"engine": ENGINE_FORMAT, "scenario": scenario_identity(scenario),
           "overrides": sorted((k, v) for k, v in overrides.items()),
           "seed": seed, "method": method, "code": code}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


# ---------------------------------------------------------------------------
# Planning (on the client)


def _invalid(spec: RunSpec, reason: str) -> Row:
    return {"spec": spec.describe(), "key": None, "status": "invalid", "reason": reason,
            "cached": False}


def _load(spec: RunSpec) -> Scenario:
    ov = spec.effective_overrides()
    if spec.text is not None:
        return load_scenario_text(spec.text, spec.scenario, ov)
    return load_scenario(spec.scenario, overrides=ov)


def plan_one(spec: RunSpec, code: str) -> Job | Row:
    """The job of ``spec``, or its ``invalid`` row."""
    try:
        scenario = _load(spec)
    except ScenarioError as exc:
        if spec.method != DEFAULT_METHOD and exc.field == "method":
            return _invalid(spec, f"method {spec.method} not available: {exc.problem}")
        return _invalid(spec, str(exc))
    except OSError as exc:
        return _invalid(spec, f"{spec.scenario}: {exc.strerror or exc}")
    ov = spec.effective_overrides()
    key = cache_key(scenario, ov, scenario.seed, spec.method, code)
    payload = {"text": scenario.text, "source": scenario.source, "overrides": ov,
               "code": code}
    return Job(spec=spec, key=key, payload=payload)


def plan(specs: Sequence[RunSpec], code: str | None = None) -> list[Job | Row]:
    """Each spec's job or ``invalid`` row, in order."""
    code = code or code_version()
    return [plan_one(s, code) for s in specs]


# ---------------------------------------------------------------------------
# The work (on a worker)


def run_task(payload: dict[str, Any]) -> dict[str, Any]:
    """One run on a worker: ``{"status": "ran", "summary": ...}`` or the failure."""
    mine = _worker_code_version()
    if mine != payload["code"]:
        return {"status": "lost", "reason": f"the worker's code ({mine}) is not the client's "
                f"({payload['code']}): install the same checkout on every worker"}
    from world_server.loop import run_inproc

    try:
        scenario = load_scenario_text(payload["text"], payload["source"], payload["overrides"])
        summary = run_inproc(scenario)
    except Exception as exc:  # a bug in a run is its row, not the battery's end
        return {"status": "error", "reason": f"{type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc(limit=-8)}
    return {"status": "ran", "summary": summary}


# ---------------------------------------------------------------------------
# The cache


class RunCache:
    """One JSON file per key under ``root`` (``root/ab/abcd....json``)."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise EngineError(f"cache directory {self.root}: {exc.strerror or exc}") from None

    def path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}.json"

    def get(self, key: str) -> Row | None:
        try:
            row = json.loads(self.path(key).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None  # missing, or unreadable: run it again
        if not isinstance(row, dict) or row.get("key") != key:
            return None
        return row

    def put(self, row: Row) -> None:
        """Write ``row`` under its key atomically: a reader sees all of it or nothing."""
        path = self.path(row["key"])
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump({k: v for k, v in row.items() if k != "cached"}, f)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise


def default_cache_dir() -> Path:
    """``$SWARM_CACHE``, else ``$XDG_CACHE_HOME/swarm-transport/runs`` (``~/.cache``)."""
    if os.environ.get("SWARM_CACHE"):
        return Path(os.environ["SWARM_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "swarm-transport" / "runs"


# ---------------------------------------------------------------------------
# The engine (on the client)

#: Statuses whose rows follow from the inputs, and so are cached.
CACHED_STATUSES = ("ran", "error")


def _outcome(future: Any) -> dict[str, Any]:
    """A finished future's ``status``/``summary``/``reason``: never raises."""
    import concurrent.futures

    from distributed import KilledWorker

    try:
        out = future.result()
    except KilledWorker as exc:
        return {"status": "lost", "reason": f"its worker died while running it ({exc})"}
    except (asyncio.CancelledError, concurrent.futures.CancelledError):
        return {"status": "lost", "reason": "cancelled: the cluster lost it"}
    except Exception as exc:
        if future.status == "error":  # the task itself raised
            return {"status": "error", "reason": f"{type(exc).__name__}: {exc}"}
        return {"status": "lost", "reason": f"{type(exc).__name__}: {exc}"}
    if not isinstance(out, dict) or out.get("status") not in ("ran", "error", "lost"):
        return {"status": "error", "reason": f"the task returned {type(out).__name__}, not a row"}
    return out


def dask_setup(worker: Any) -> None:
    """The local cluster's workers load this module first (Dask's ``preload``): a
    Ctrl-C in the terminal reaches them too, and it is the client's to handle
    (it stops, keeps what ended, and closes the cluster); a worker that took it
    would die mid-run with a traceback per process."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class Engine:
    """Runs planned jobs on Dask: an embedded ``LocalCluster`` (``jobs`` worker
    processes, default one per core, one thread each) or the cluster of
    ``scheduler``. Connects on first use (a battery with nothing to run starts
    nothing); a context manager that closes what it started."""

    def __init__(self, scheduler: str | None = None, jobs: int | None = None, *,
                 quiet: bool = False, stream: TextIO | None = None) -> None:
        self.scheduler = scheduler
        self.jobs = jobs
        self.quiet = quiet
        self.stream = stream
        self._cluster: Any = None
        self._client: Any = None

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def _say(self, text: str) -> None:
        if not self.quiet:
            print(text, file=self.stream or sys.stderr, flush=True)

    def client(self, want: int = 1) -> Any:
        """The Dask client, connecting (or starting ``min(jobs, want)`` local workers)."""
        if self._client is not None:
            return self._client
        import dask
        from distributed import Client, LocalCluster

        if self.scheduler:
            try:
                self._client = Client(self.scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as exc:
                raise EngineError(f"cannot reach the scheduler {self.scheduler}: {exc}") from None
            if not self._client.scheduler_info().get("workers"):
                self._say(f"waiting for a worker to join {self.scheduler}")
            return self._client
        n = max(1, min(self.jobs or os.cpu_count() or 1, want))
        config = {"distributed.scheduler.allowed-failures": LOCAL_ALLOWED_FAILURES}
        try:
            with dask.config.set(config):
                # No dashboard; the scheduler's health endpoint on any free loopback
                # port, not on 8787, which another cluster may hold.
                self._cluster = LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                    scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
                    preload=[__name__], silence_logs=logging.ERROR)
        except (OSError, RuntimeError, TimeoutError) as exc:
            raise EngineError(f"cannot start a local cluster of {n} workers: {exc}") from None
        self._client = Client(self._cluster)
        return self._client

    def workers(self) -> int:
        return len(self.client().scheduler_info().get("workers", {}))

    def run(self, planned: Sequence[Job | Row], *, cache: RunCache | None = None,
            on_row: Callable[[Row], None] | None = None, what: str = "runs",
            task: Task = run_task) -> list[Row]:
        """Every planned item's row, in order: invalid ones as they are, cached
        ones from ``cache``, the rest run (each key once) and stored as they end.
        ``on_row`` sees each row as it is known."""
        emit = on_row or (lambda row: None)
        rows: list[Row | None] = [None] * len(planned)
        pending: dict[str, list[int]] = {}
        jobs: dict[str, Job] = {}
        for i, item in enumerate(planned):
            if isinstance(item, Job):
                hit = cache.get(item.key) if cache is not None else None
                if hit is None:
                    pending.setdefault(item.key, []).append(i)
                    jobs.setdefault(item.key, item)
                    continue
                rows[i] = {**hit, "spec": item.spec.describe(), "cached": True}
            else:
                rows[i] = item
            emit(rows[i])  # type: ignore[arg-type]
        if jobs:
            done = len(planned) - sum(len(v) for v in pending.values())
            self._execute(jobs, pending, planned, rows, cache, emit, what, done, task)
        return [r for r in rows if r is not None]

    def _execute(self, jobs: dict[str, Job], pending: dict[str, list[int]],
                 planned: Sequence[Job | Row], rows: list[Row | None],
                 cache: RunCache | None, emit: Callable[[Row], None], what: str,
                 known: int, task: Task) -> None:
        from distributed import as_completed
        from swarm_tools.progress import CountProgress

        client = self.client(len(jobs))
        self._say(f"{what}: {len(jobs)} to run on {self.workers()} workers"
                  + (f" ({known} invalid or cached)" if known else ""))
        tag = uuid.uuid4().hex[:8]
        futures = {client.submit(task, job.payload, key=f"swarm-run-{key[:16]}-{tag}",
                                 pure=False): key for key, job in jobs.items()}
        try:
            with CountProgress(len(jobs), what, quiet=self.quiet,
                               stream=self.stream) as progress:
                for future in as_completed(futures):
                    key = futures[future]
                    row: Row = {"key": key, **_outcome(future), "cached": False}
                    if cache is not None and row["status"] in CACHED_STATUSES:
                        cache.put({**row, "spec": jobs[key].spec.describe()})
                    for i in pending[key]:
                        item = planned[i]
                        assert isinstance(item, Job)
                        rows[i] = {"spec": item.spec.describe(), **row}
                        emit(rows[i])  # type: ignore[arg-type]
                    progress.advance()
        finally:
            unfinished = [f for f in futures if not f.done()]
            if unfinished:
                client.cancel(unfinished)


def add_engine_arguments(p: Any) -> None:
    """``--jobs`` and ``--scheduler``: the flags of every command that runs on the engine."""
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, metavar="N",
                   help="local worker processes (default: one per core; not with --scheduler)")
    p.add_argument("--scheduler", metavar="ADDR",
                   help="run on the Dask cluster of this scheduler (tcp://HOST:8786) instead "
                        "of a local one; its workers need this checkout installed")

"""Full inproc runs for the scenario test modules, on every core at once.

Each scenario test is a whole simulation (5-75 s of wall time). A module
that has such runs says which with a function ``sim_cases(items)``: the
runs its selected test items need, each with a weight (roughly its
simulated time).
The first module fixture that needs a run calls :func:`prefetch`, which
starts every selected module's runs in one pool, the heaviest first: a
pool per module would leave a core idle while each module's last run
finishes. Each test then reads its own summary (:func:`run_all`). Runs
are independent and deterministic, so running them side by side, in any
order, changes no result."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import pytest

from world_server.loop import run_inproc
from world_server.scenario import load_scenario

#: A scenario (built-in name or file path) and its ``--set`` style overrides.
Case = tuple[str, Mapping[str, Any] | None]

#: Summaries of the runs made so far this session, by :func:`_key`.
_DONE: dict[str, dict[str, Any]] = {}


def _key(case: Case) -> str:
    name, over = case
    return json.dumps([name, dict(over) if over else {}], sort_keys=True)


def run_case(case: Case) -> dict[str, Any]:
    name, over = case
    return dict(run_inproc(load_scenario(name, dict(over) if over else None)))


def _run(cases: Sequence[Case]) -> None:
    todo = list({_key(c): c for c in cases if _key(c) not in _DONE}.values())
    workers = min(len(todo), os.cpu_count() or 1)
    if workers <= 1:
        runs = [run_case(c) for c in todo]
    else:
        with ProcessPoolExecutor(workers) as ex:
            runs = list(ex.map(run_case, todo))
    _DONE.update(zip((_key(c) for c in todo), runs, strict=True))


def prefetch(session: pytest.Session) -> None:
    """Run, in one pool, every case that a selected item's module lists in its
    ``sim_cases``, the heaviest first."""
    by_module: dict[str, tuple[Any, list[pytest.Item]]] = {}
    for item in session.items:
        mod = getattr(item, "module", None)
        if mod is not None and hasattr(mod, "sim_cases"):
            by_module.setdefault(mod.__name__, (mod, []))[1].append(item)
    weighed: list[tuple[float, Case]] = []
    for name in sorted(by_module):
        mod, items = by_module[name]
        weighed += [(w, c) for c, w in mod.sim_cases(items)]
    weighed.sort(key=lambda wc: -wc[0])  # stable: ties keep the modules' order
    _run([c for _, c in weighed])


def run_all(cases: Sequence[Case]) -> list[dict[str, Any]]:
    """The summaries of ``cases``, in order (run now if not prefetched)."""
    _run(cases)
    return [_DONE[_key(c)] for c in cases]

"""Full inproc runs for a test module, on every core at once.

Each scenario test is a whole simulation (15-45 s of wall time); a module
hands all of its runs to :func:`run_all` once, from a module-scoped fixture,
and each test then checks its own summary. Runs are independent and
deterministic, so running them side by side changes no result."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from world_server.loop import run_inproc
from world_server.scenario import load_scenario

#: A scenario (built-in name or file path) and its ``--set`` style overrides.
Case = tuple[str, Mapping[str, Any] | None]


def run_case(case: Case) -> dict[str, Any]:
    name, over = case
    return dict(run_inproc(load_scenario(name, dict(over) if over else None)))


def run_all(cases: Sequence[Case]) -> list[dict[str, Any]]:
    """The summaries of ``cases``, in order."""
    workers = min(len(cases), os.cpu_count() or 1)
    if workers <= 1:
        return [run_case(c) for c in cases]
    with ProcessPoolExecutor(workers) as ex:
        return list(ex.map(run_case, cases))

"""Generalisation: obstacle layouts that are not built in, run inproc as a
user's own scenario file would be, must succeed by eq. (2) with no object
escaping and no robot touching an obstacle (the issue's list: a box on the
left, boxes on alternating sides, a slanted convex polygon, a goal that
needs a turn, three objects). Each is a full run (15-30 s of wall time)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from tests.scenarios._pool import Case, prefetch, run_all

LAYOUTS = Path(__file__).parent / "layouts"


#: Left out of the default suite (``-m slow`` runs them): the longest runs,
#: whose rules have unit tests of their own, and variants of a kind that
#: stays in (boxes on alternating sides; three objects past a box the path
#: runs next to, as in alternating-three-objects; slanted polygons).
SLOW = {"alternating-three", "alternating-three-small", "alternating-mirror",
        "alternating-wide", "alternating-shift", "alternating-goal", "alternating",
        "three-objects-hug", "slanted-bar", "alternating-medium", "alternating-small",
        "triangle", "slanted-tip", "turn", "alternating-three-objects", "slanted",
        "three-objects-early", "alternating-square"}

#: Each layout and its transport time (simulated s, as measured),
#: the weight :func:`tests.scenarios._pool.prefetch` orders the runs by.
NAMES = {
    "alternating-three": 564,
    "alternating-three-small": 537,
    "alternating-close": 394,
    "alternating": 390,
    "alternating-three-objects": 348,
    "box-left": 376,
    "slanted-tip": 344,
    "slanted": 277,
    "three-objects": 304,
    "three-objects-hug": 343,
    "three-objects-early": 315,
    "turn": 235,
    "alternating-wide": 301,
    "alternating-medium": 318,
    "alternating-mirror": 328,
    "alternating-goal": 269,
    "triangle": 343,
    "slanted-bar": 367,
    "turn-sharp": 217,
    "alternating-small": 335,
    "alternating-shift": 315,
    "alternating-square": 324,
}


def _path(name: str) -> str:
    return str(LAYOUTS / f"{name}.toml")


def _chosen(items: list[pytest.Item]) -> list[str]:
    """The selected layouts, in NAMES' order."""
    chosen = {item.callspec.params["name"] for item in items
              if getattr(item, "originalname", "") == "test_layout_is_transported"}
    return [n for n in NAMES if n in chosen]


def sim_cases(items: list[pytest.Item]) -> list[tuple[Case, float]]:
    """The selected layouts' runs, with their weights (for the shared pool)."""
    return [((_path(n), None), NAMES[n]) for n in _chosen(items)]


@pytest.fixture(scope="module")
def summaries(request: pytest.FixtureRequest) -> dict[str, dict[str, Any]]:
    """The selected layouts' runs (every scenario module's runs share one pool)."""
    prefetch(request.session)
    names = _chosen(request.session.items)
    return dict(zip(names, run_all([(_path(n), None) for n in names]), strict=True))


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in NAMES])
def test_layout_is_transported(name: str, summaries: dict[str, dict[str, Any]]) -> None:
    s = summaries[name]
    assert s["success"], (s["reason"], s["objects"])
    assert not s["escaped"]
    assert s["robot_obstacle_contacts"] == 0

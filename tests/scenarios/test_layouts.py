"""Generalisation: obstacle layouts that are not built in, run inproc as a
user's own scenario file would be, must succeed by eq. (2) with no object
escaping and no robot touching an obstacle (the issue's list: a box on the
left, boxes on alternating sides, a slanted convex polygon, a goal that
needs a turn, three objects). Each is a full run (15-30 s of wall time)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from tests.scenarios._pool import run_all

LAYOUTS = Path(__file__).parent / "layouts"


#: Left out of the default suite (``-m slow`` runs them): the longest runs,
#: whose rules have unit tests of their own, and variants of a kind that
#: stays in (boxes on alternating sides; three objects past a box the path
#: runs next to, as in alternating-three-objects; slanted polygons).
SLOW = {"alternating-three", "alternating-three-small", "alternating-mirror",
        "alternating-wide", "alternating-shift", "alternating-goal", "alternating",
        "three-objects-hug", "slanted-bar"}

# The longest runs first: the pool hands them out in this order, so a long
# run started last would leave the other cores idle while it finishes.
NAMES = [
    "alternating-three",
    "alternating-three-small",
    "alternating-close",
    "alternating",
    "alternating-three-objects",
    "box-left",
    "slanted-tip",
    "slanted",
    "three-objects",
    "three-objects-hug",
    "turn",
    "alternating-wide",
    "alternating-medium",
    "alternating-mirror",
    "alternating-goal",
    "triangle",
    "slanted-bar",
    "turn-sharp",
    "alternating-small",
    "alternating-shift",
    "alternating-square",
]


@pytest.fixture(scope="module")
def summaries(request: pytest.FixtureRequest) -> dict[str, dict[str, Any]]:
    """The selected layouts' runs, side by side on every core."""
    chosen = {item.callspec.params["name"] for item in request.session.items
              if getattr(item, "originalname", "") == "test_layout_is_transported"}
    names = [n for n in NAMES if n in chosen]
    runs = run_all([(str(LAYOUTS / f"{n}.toml"), None) for n in names])
    return dict(zip(names, runs, strict=True))


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in NAMES])
def test_layout_is_transported(name: str, summaries: dict[str, dict[str, Any]]) -> None:
    s = summaries[name]
    assert s["success"], (s["reason"], s["objects"])
    assert not s["escaped"]
    assert s["robot_obstacle_contacts"] == 0

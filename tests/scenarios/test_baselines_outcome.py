"""Whole runs of the baselines, as the paper's Fig. 1 and Fig. 7 tell them (slow)."""

from __future__ import annotations

from typing import Any

import pytest

from world_server.loop import run_inproc
from world_server.scenario import load_scenario

#: The built-ins' full-run hashes before the method field existed (commit 2a93a96);
#: paper-epuck-experiment's since the pusher's lean guard (push_lean; it was
#: 1586e378..., 118.6 s, now 118.5 s); paper-one-obstacle's since the planner's
#: grown edges keep exactly the clearance (it was f713da99..., 297.2 s, now 297.15 s).
BUILTIN_HASHES = {
    "paper-one-obstacle": "0d938986a4a1922d29f1d07bff6687c16c9c7cd7ae6887e2edb1c77ea7a55903",
    "paper-no-obstacle": "b5eaa9fae3e8590e9a35c00b8e71d31824771e861632c401551090e151a482e8",
    "paper-two-obstacles": "14f3619e4bbbfc95681235bc43b57c04177930a113ffc953b3865bb4e05876e9",
    "paper-epuck-experiment": "97559af3d09434a26de2769682621286224e888ce0def58993209684228ac4ba",
}


def run(name: str, method: str | None = None) -> dict[str, Any]:
    return run_inproc(load_scenario(name, overrides={"method": method} if method else None))


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(BUILTIN_HASHES))
def test_a_builtin_without_method_runs_as_it_did(name: str) -> None:
    s = run(name)
    assert s["success"] and s["method"] == "eoh2022"
    assert s["trajectory_sha256"] == BUILTIN_HASHES[name]


@pytest.mark.slow
def test_fig7_the_box_breaks_the_cage_and_the_papers_method_gets_through() -> None:
    cage = run("paper-caging-comparison", "caging")
    assert not cage["success"]
    gap = cage["ring_gap"]["O2"]
    # enclosed at first; the box breaks the formation and O2 leaves it
    assert gap["series_deg"][0] < 180.0
    assert gap["left_formation_s"] is not None and gap["left_formation_s"] > 5.0
    o2 = next(o for o in cage["objects"] if o["id"] == "O2")
    assert o2["distance_to_goal"] > 3.0
    paper = run("paper-caging-comparison")
    assert paper["success"] and not paper["escaped"]


@pytest.mark.slow
def test_fig1_the_old_cyclic_shift_needs_free_space() -> None:
    free = run("paper-no-obstacle", "cyclic-shift")
    assert free["success"]
    boxed = run("paper-one-obstacle", "cyclic-shift")
    assert not boxed["success"]
    # row 1's tail can never line up: its VEDF origin, one step ahead of
    # the head G1, lies inside the box
    assert "lining-up" in {boxed["final_states"][g] for g in ("G7", "G6", "G5")}

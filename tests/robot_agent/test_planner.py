"""The leader's visibility-graph planner and map queries."""

from __future__ import annotations

import math

from robot_agent.controllers import planner
from robot_agent.interfaces import StaticMap

BOX = ((2.45, 0.15), (3.45, 0.15), (3.45, 0.8), (2.45, 0.8))


def test_free_arena_is_a_straight_line_extended_past_the_goal() -> None:
    m = StaticMap((7.0, 2.0), (), (6.3, 1.0), 0.4)
    path = planner.plan(m, (2.3, 1.0), 0.19, 0.35, 0.19, 0.4)
    assert path[0] == (2.3, 1.0) and path[1] == (6.3, 1.0)
    assert math.isclose(path[-1][0], 6.7) and math.isclose(path[-1][1], 1.0)


def test_path_keeps_clearance_and_runs_next_to_the_obstacle() -> None:
    box = ((3.0, 0.6), (4.0, 0.6), (4.0, 1.4), (3.0, 1.4))
    m = StaticMap((7.0, 2.0), (box,), (6.3, 1.0), 0.4)
    path = planner.plan(m, (1.0, 1.0), 0.19, 0.35, 0.19, 0.0)
    worst = min(planner.segment_clearance(m, path[i], path[i + 1], 0.02)
                for i in range(len(path) - 1))
    near = min(planner.clearance(m, x, y, walls=False) for x, y in path[1:-1])
    assert worst >= 0.19 - 1e-6  # never closer than the corridor's half width
    assert near < 0.25  # the detour hugs the box (it can be a corridor wall)


def test_paper_one_obstacle_path_passes_above_the_box() -> None:
    m = StaticMap((7.0, 2.0), (BOX,), (6.3, 1.0), 0.4)
    path = planner.plan(m, (2.3, 1.0), 0.19, 0.35, 0.19, 0.385)
    # along the box's top at the corridor's half width (a few mm of the grown
    # polygon's circumscribed corners): the box serves as row 1's wall
    assert all(abs(y - 1.0) < 0.01 for _, y in path)
    assert planner.clearance(m, 2.95, path[1][1], walls=False) >= 0.19


def test_grown_polygon_contains_the_disc_sum() -> None:
    g = planner.grow(BOX, 0.2)
    for x, y in BOX:
        for k in range(16):
            a = k * math.pi / 8
            px, py = x + 0.199 * math.cos(a), y + 0.199 * math.sin(a)
            assert planner.point_poly_distance(px, py, g) <= 0.0


def test_project_and_point_at() -> None:
    path = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0))
    seg, t, along, rem = planner.project(path, 1.2, 0.5)
    assert seg == 1 and math.isclose(along, 1.5) and math.isclose(rem, 0.5)
    x, y, h = planner.point_at(path, 1.25)
    assert math.isclose(x, 1.0) and math.isclose(y, 0.25) and math.isclose(h, math.pi / 2)

"""The leader's visibility-graph planner and map queries."""

from __future__ import annotations

import math
import random

import numpy as np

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
    # along the box's top at the corridor's half width: the box serves as
    # row 1's wall
    assert all(abs(y - 1.0) < 0.01 for _, y in path)
    assert planner.clearance(m, 2.95, path[1][1], walls=False) >= 0.19


def test_grown_polygon_contains_the_disc_sum() -> None:
    g = planner.grow(BOX, 0.2)
    for x, y in BOX:
        for k in range(16):
            a = k * math.pi / 8
            px, py = x + 0.199 * math.cos(a), y + 0.199 * math.sin(a)
            assert planner.point_poly_distance(px, py, g) <= 0.0


def test_a_grown_polygons_edges_keep_exactly_the_clearance() -> None:
    # Its edges lie c out (a path along one keeps c, as asked), only its
    # corners' circumscribed arcs further: c / cos(22.5 deg) at a box's.
    # Grown with every point at the corners' radius, a path through a gap
    # ran 16 mm further from the near box than asked, and left the far
    # row's slots 0.124 m from the far one where a guider needs 0.125.
    g = planner.grow(BOX, 0.2)
    top = [p for p in g if 2.45 <= p[0] <= 3.45]
    assert {p[1] for p in top if p[1] > 0.8} == {0.8 + 0.2}
    far = max(min(math.dist(p, v) for v in BOX) for p in g)
    assert math.isclose(far, 0.2 / math.cos(math.pi / 8))
    # start and goal below the box's top: the path runs along it, 0.19 out
    m = StaticMap((7.0, 2.0), (BOX,), (6.3, 0.9), 0.4)
    path = planner.plan(m, (2.0, 0.9), 0.19, 0.35, 0.19, 0.0)
    over = [(x, y) for x, y in path if 2.25 <= x <= 3.65]
    assert over and all(math.isclose(y, 0.8 + 0.19) for _, y in over)


def test_project_and_point_at() -> None:
    path = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0))
    seg, t, along, rem = planner.project(path, 1.2, 0.5)
    assert seg == 1 and math.isclose(along, 1.5) and math.isclose(rem, 0.5)
    x, y, h = planner.point_at(path, 1.25)
    assert math.isclose(x, 1.0) and math.isclose(y, 0.25) and math.isclose(h, math.pi / 2)


def _box(x0: float, y0: float, x1: float, y1: float) -> tuple[tuple[float, float], ...]:
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def test_path_is_pulled_next_to_an_obstacle_just_beyond_the_pushers_rays() -> None:
    # The box's top edge is 0.25 m below the straight path: in the right row's
    # lane, but 0.15 m from the pusher's surface, where its rays see nothing.
    band = (0.235, 0.35)
    m = StaticMap((7.0, 2.0), (_box(2.6, 0.15, 3.4, 0.75),), (6.3, 1.0), 0.4)
    path = planner.plan(m, (2.3, 1.0), 0.19, 0.35, 0.19, 0.0, band, 0.5)
    beside = [p for p in path if 2.6 <= p[0] <= 3.4]
    assert beside and all(math.isclose(p[1], 0.75 + 0.19) for p in beside)
    assert planner.segment_clearance(m, path[0], path[1], 0.01) >= 0.19 * 0.99
    assert path[-1] == (6.3, 1.0)


def test_a_longer_ramp_back_after_an_obstacle_stops_short_of_the_next_one() -> None:
    # The box of the test above: with hug_tail 0.92 (a three-object chain)
    # the path is back on the axis 0.92 m past the box's end instead of 0.5.
    band = (0.235, 0.35)
    m = StaticMap((7.0, 2.0), (_box(2.6, 0.15, 3.4, 0.75),), (6.3, 1.0), 0.4)
    short = planner.plan(m, (2.3, 1.0), 0.19, 0.35, 0.19, 0.0, band, 0.5)
    long = planner.plan(m, (2.3, 1.0), 0.19, 0.35, 0.19, 0.0, band, 0.5, hug_tail=0.92)
    back = [p for p in long if p[0] > 3.4 and math.isclose(p[1], 1.0)]
    assert math.isclose(back[0][0], 3.4 + 0.92)
    assert math.isclose([p for p in short if p[0] > 3.4][0][0], 3.4 + 0.5)
    # A second box on the same side 1.2 m on: the ramp back is cut where the
    # next one's 0.5 m lead-in starts (x 4.1), never shorter than 0.5 m.
    m2 = StaticMap((7.0, 2.0), (_box(2.6, 0.15, 3.4, 0.75), _box(4.6, 0.15, 5.4, 0.75)),
                   (6.3, 1.0), 0.4)
    two = planner.plan(m2, (2.3, 1.0), 0.19, 0.35, 0.19, 0.0, band, 0.5, hug_tail=0.92)
    between = [p for p in two if 3.4 < p[0] < 4.6]
    assert len(between) == 1 and math.isclose(between[0][0], 4.1)
    assert math.isclose(between[0][1], 1.0)
    flat = [p for p in planner.plan(m2, (2.3, 1.0), 0.19, 0.35, 0.19, 0.0, band, 0.5)
            if 3.4 < p[0] < 4.6]
    assert [(round(x, 9), round(y, 9)) for x, y in flat] == [(3.9, 1.0), (4.1, 1.0)]


def test_path_is_not_bent_for_an_obstacle_already_sensed_or_out_of_the_lane() -> None:
    band = (0.235, 0.35)
    for box in (_box(2.45, 0.15, 3.45, 0.8), _box(2.6, 0.15, 3.4, 0.5)):  # 0.2 m and 0.5 m
        m = StaticMap((7.0, 2.0), (box,), (6.3, 1.0), 0.4)
        path = planner.plan(m, (2.3, 1.0), 0.19, 0.35, 0.19, 0.0, band, 0.5)
        assert all(abs(p[1] - 1.0) < 0.01 for p in path), path


def test_a_leg_turning_away_from_a_box_is_not_bent_for_its_corner_behind_the_start() -> None:
    # random71272-05-bend: the goal up and to the right, the box's top-left
    # corner 0.35 m from the first leg's line but behind its start. Beside
    # the leg the box is 0.49 m off: out of the band. Measured at the corner,
    # the leg was bent 0.16 m towards the box over its first 0.37 m, a turn
    # of 90 deg at the chain's front that the lead-in could not soften.
    band = (0.235, 0.35)
    box = _box(2.51, 0.055, 3.31, 0.705)
    m = StaticMap((7.0, 5.0), (box,), (4.44, 3.81), 0.4)
    path = planner.plan(m, (2.3, 1.0), 0.19, 0.35, 0.19, 0.0, band, 0.5, 0.16)
    assert path == ((2.3, 1.0), (4.44, 3.81))
    # The same box beside a leg along its length is still run next to.
    m = StaticMap((7.0, 5.0), (box,), (6.3, 0.98), 0.4)
    path = planner.plan(m, (2.3, 0.98), 0.19, 0.35, 0.19, 0.0, band, 0.5, 0.16)
    beside = [p for p in path if 2.51 <= p[0] <= 3.31]
    assert beside and all(math.isclose(p[1], 0.705 + 0.16) for p in beside)


def test_a_box_beside_a_leg_for_less_than_a_slot_is_not_run_next_to() -> None:
    # random17899-07-epuck, planned from where a lead-in leg ends just short
    # of the box's end (e-puck scale): the box lies beside the leg for 1 cm.
    # Bent towards it, the leg stepped 3.5 cm sideways at its start (86 deg).
    m = StaticMap((1.6, 0.6), (_box(0.46, 0.12, 0.60, 0.22),), (1.35, 0.35), 0.1)
    args = ((0.59, 0.3), 0.0525, 0.1225, 0.0525, 0.105, (0.08, 0.115), 0.16, 0.045)
    assert planner.plan(m, *args, None, 0.08) == ((0.59, 0.3), (1.35, 0.35),
                                                  planner.plan(m, *args)[-1])
    bent = planner.plan(m, *args)
    assert len(bent) > 3 and abs(bent[1][1] - 0.3) > 0.03 and abs(bent[1][0] - 0.59) < 0.01
    # beside the leg for 0.14 m, more than the slot: run next to
    m = StaticMap((1.6, 0.6), (_box(0.46, 0.12, 0.60, 0.22),), (1.35, 0.31), 0.1)
    beside = [p for p in planner.plan(m, (0.3, 0.31), *args[1:], None, 0.08)
              if 0.46 <= p[0] <= 0.60]
    assert beside and all(math.isclose(p[1], 0.22 + 0.045) for p in beside)


def test_no_bend_towards_two_obstacles_on_opposite_sides_that_overlap() -> None:
    band = (0.235, 0.35)
    m = StaticMap((7.0, 2.0), (_box(2.6, 0.15, 3.4, 0.75), _box(3.6, 1.25, 4.4, 1.85)),
                  (6.3, 1.0), 0.4)
    path = planner.plan(m, (2.3, 1.0), 0.19, 0.35, 0.19, 0.0, band, 0.5)
    assert path == ((2.3, 1.0), (6.3, 1.0))


def test_a_bend_ending_at_the_goal_keeps_the_extension_beyond_it() -> None:
    # A box in the left row's lane just short of the goal: the path runs next
    # to it and bends back to the goal. The leader must still go final_offset
    # beyond the goal, or the object chain stops short of it.
    band = (0.235, 0.35)
    m = StaticMap((7.0, 2.0), (_box(5.2, 1.25, 6.0, 1.85),), (6.3, 1.0), 0.4)
    path = planner.plan(m, (2.3, 1.0), 0.19, 0.35, 0.19, 0.41, band, 0.5)
    assert all(path[i] != path[i + 1] for i in range(len(path) - 1))
    assert (6.3, 1.0) in path
    end = path[-1]  # along the last leg, from the bend back to the goal
    assert math.isclose(math.hypot(end[0] - 6.3, end[1] - 1.0), 0.41, abs_tol=0.011)
    assert end[0] > 6.65


def _passage(gap: float) -> StaticMap:
    """A 3 x 2 m arena cut by a wall of two boxes, x 1.0-2.0, with a passage
    ``gap`` wide centred on y = 1.0: the only way across."""
    lo, hi = 1.0 - gap / 2, 1.0 + gap / 2
    return StaticMap((3.0, 2.0), (_box(1.0, 0.0, 2.0, lo), _box(1.0, hi, 2.0, 2.0)),
                     (2.6, 1.6), 0.2)


def _route_room(m: StaticMap, start: tuple[float, float], route) -> float:
    pts = [start, *route]
    return min(planner.segment_clearance(m, pts[i], pts[i + 1], 0.005)
               for i in range(len(pts) - 1))


def test_a_grid_route_runs_down_the_middle_of_a_passage_and_keeps_its_room() -> None:
    m = _passage(0.5)
    start, goal = (0.4, 0.4), (2.6, 1.6)
    route = planner.grid_route(m, start, goal, (), 0.15, 0.1, 0.0, 0.05)
    assert route is not None and route[-1] == goal
    assert _route_room(m, start, route) >= 0.15 - 1e-6
    # through the passage: within a cell's half of its middle, not along a side
    pts = [start, *route]
    inside = [pts[i][1] + (pts[i + 1][1] - pts[i][1]) * (xq - pts[i][0])
              / (pts[i + 1][0] - pts[i][0])
              for i in range(len(pts) - 1) for xq in (1.1, 1.5, 1.9)
              if pts[i][0] < xq <= pts[i + 1][0]]
    assert len(inside) == 3 and all(abs(yq - 1.0) <= 0.03 for yq in inside), inside


def test_a_grid_route_is_none_through_a_gap_without_its_room() -> None:
    # 0.3 m across: a guider (r 0.1) with 0.05 m each side; the route asks 0.15
    m = _passage(0.3)
    assert planner.grid_route(m, (0.4, 0.4), (2.6, 1.6), (), 0.15, 0.1, 0.0, 0.05) is None
    assert planner.grid_route(m, (0.4, 0.4), (2.6, 1.6), (), 0.12, 0.1, 0.0, 0.05) is not None


def test_a_grid_route_keeps_out_of_discs() -> None:
    m = _passage(0.5)
    start, goal = (0.4, 0.4), (2.6, 1.6)
    # a robot in the passage closes it
    assert planner.grid_route(m, start, goal, ((1.5, 1.0, 0.21),), 0.15, 0.1, 0.0, 0.05) is None
    # one on the straight way before it is passed with its radius to spare
    disc = (0.7, 0.7, 0.2)
    route = planner.grid_route(m, start, goal, (disc,), 0.15, 0.1, 0.0, 0.05)
    assert route is not None
    pts = [start, *route]
    for i in range(len(pts) - 1):
        (ax, ay), (bx, by) = pts[i], pts[i + 1]
        for k in range(101):
            qx, qy = ax + (bx - ax) * k / 100, ay + (by - ay) * k / 100
            assert math.hypot(qx - disc[0], qy - disc[1]) >= disc[2] - 1e-6
    # a start deep in a disc's reach gets out within ``escape``, not at all without
    near = ((0.42, 0.45, 0.21),)
    assert planner.grid_route(m, start, goal, near, 0.15, 0.1, 0.0, 0.05) is None
    assert planner.grid_route(m, start, goal, near, 0.15, 0.1, 0.15, 0.05) is not None


def test_a_grid_route_s_fixed_discs_count_as_its_other_discs() -> None:
    """The part of the grid the ``fixed`` discs make is remembered between
    calls; the room and the route are those of the same discs given all
    together, to the bit, whatever the split and whether a disc's window
    runs off the grid."""
    m = _passage(0.5)
    rng = random.Random(7)
    for _ in range(150):
        discs = tuple((rng.uniform(-0.3, 3.3), rng.uniform(-0.3, 2.3),
                       rng.choice((0.0, 0.07, 0.21, 0.25))) for _ in range(rng.randint(0, 20)))
        k = rng.randint(0, len(discs))
        prefer, cell = rng.choice((0.1, 0.3)), rng.choice((0.05, 0.1))
        together = planner._grid_room(m, discs, 0.12, prefer, cell)
        split = planner._grid_room(m, discs[:k], 0.12, prefer, cell, discs[k:])
        assert np.array_equal(together, split)
        start, goal = (rng.uniform(0.2, 2.8), 0.4), (rng.uniform(0.2, 2.8), 1.6)
        assert planner.grid_route(m, start, goal, discs, 0.12, prefer, 0.2, cell) \
            == planner.grid_route(m, start, goal, discs[:k], 0.12, prefer, 0.2, cell, discs[k:])
    # a disc lowers the room of the cells round it only
    room = planner._grid_room(m, ((0.5, 0.5, 0.1),), 0.12, 0.1, 0.05)
    bare = planner._grid_room(m, (), 0.12, 0.1, 0.05)
    assert room[10, 10] < bare[10, 10] and np.array_equal(room[30:, :], bare[30:, :])


def test_a_grid_route_cut_into_slices_of_work_is_the_same_route() -> None:
    """GridRoute spread over calls (the leader's firmware budget) ends with
    the route of one whole call, to the bit, whatever the slices; a small
    slice takes many calls, and each call stops near its share of work."""
    m = _passage(0.5)
    rng = random.Random(11)
    many = 0
    for _ in range(40):
        discs = tuple((rng.uniform(0.0, 3.0), rng.uniform(0.0, 2.0), 0.1)
                      for _ in range(rng.randint(0, 8)))
        start, goal = (rng.uniform(0.2, 2.8), 0.4), (rng.uniform(0.2, 2.8), 1.6)
        whole = planner.grid_route(m, start, goal, discs, 0.12, 0.1, 0.2, 0.05)
        for work in (1, 13, 97, 500):
            search = planner.GridRoute(m, start, goal, discs, 0.12, 0.1, 0.2, 0.05)
            calls = 1
            while not search.advance(work):
                calls += 1
                assert calls < 100000
            assert search.done and search.result == whole
            if whole is not None and work == 13:
                many += calls > 20
    assert many >= 10  # most routes took many slices


def test_a_grid_route_s_setup_holds_no_python_object_per_cell() -> None:
    """A search's grids are flat buffers, not lists of a Python float per
    cell: a 7 x 5 m arena at 0.05 m cells (14,000 cells) takes under 1 MB
    to set up, where lists of its room, weights and distances
    to the goal took 2 MB; pages freshly mapped for those were most of a
    leader's costliest step."""
    import tracemalloc

    m = StaticMap((7.0, 5.0), (_box(3.0, 0.0, 3.4, 3.8),), (6.5, 0.5), 0.4)
    discs = tuple((1.0 + 0.3 * k, 4.4, 0.1) for k in range(12))
    planner.grid_route(m, (0.5, 0.5), (6.5, 0.5), (), 0.15, 0.1, 0.2, 0.05)  # the map's field
    tracemalloc.start()
    try:
        search = planner.GridRoute(m, (0.5, 0.5), (6.5, 0.5), discs, 0.15, 0.1, 0.2, 0.05)
        search.advance(planner.ROUTE_SETUP_WORK)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 1_000_000, peak
    assert search.advance(math.inf) and search.result is not None


def test_the_router_s_reach_check_agrees_with_a_breadth_first_search() -> None:
    # grid_route answers None without its A* when the goal cell cannot be
    # reached; _reaches must agree with a plain search over the eight neighbours
    rng = np.random.default_rng(3)
    for trial in range(200):
        ok = np.zeros((14, 11), dtype=bool)
        ok[1:-1, 1:-1] = rng.random((12, 9)) < 0.45 + 0.002 * trial
        s = (int(rng.integers(1, 13)), int(rng.integers(1, 10)))
        t = (int(rng.integers(1, 13)), int(rng.integers(1, 10)))
        ok[t] = True
        seen, todo = {s}, [s]
        while todo:
            i, j = todo.pop()
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    q = (i + di, j + dj)
                    if ok[q] and q not in seen:
                        seen.add(q)
                        todo.append(q)
        assert planner._reaches(ok, s, t) == (t in seen), (trial, s, t)


def test_segment_clearance_is_the_least_sampled_clearance_to_the_bit() -> None:
    # segment_clearance skips obstacles that cannot lower its minimum, and
    # segment_clear stops early: both must agree exactly with sampling every
    # point against every obstacle and wall.
    import random

    rng = random.Random(7)
    for k in range(3000):
        obs = []
        for _ in range(rng.randint(0, 4)):
            cx, cy = rng.uniform(0.0, 7.0), rng.uniform(0.0, 2.0)
            w, h = rng.uniform(0.05, 1.0), rng.uniform(0.05, 0.8)
            obs.append(((cx - w / 2, cy - h / 2), (cx + w / 2, cy - h / 2),
                        (cx + w / 2, cy + h / 2), (cx - w / 2, cy + h / 2)))
        m = StaticMap((7.0, 2.0), tuple(obs), (6.3, 1.0), 0.4)
        p = (rng.uniform(-0.2, 7.2), rng.uniform(-0.2, 2.2))
        q = (p[0] + rng.uniform(-2.0, 2.0), p[1] + rng.uniform(-1.0, 1.0))
        step = rng.choice([0.0175, 0.025, 0.05, 0.1])
        n = max(1, math.ceil(math.hypot(q[0] - p[0], q[1] - p[1]) / step))
        want = min(planner.clearance(m, p[0] + i / n * (q[0] - p[0]),
                                     p[1] + i / n * (q[1] - p[1])) for i in range(n + 1))
        assert planner.segment_clearance(m, p, q, step) == want
        need = want if k % 3 == 0 else rng.uniform(-0.1, 0.4)
        assert planner.segment_clear(m, p, q, step, need) == (want >= need)


def test_the_router_s_distance_table_is_the_c_library_s_hypot() -> None:
    planner._hypot_table.cache_clear()
    table = planner._hypot_table(300)
    exact = np.array([[math.hypot(a, b) for b in range(300)] for a in range(300)])
    assert table.tobytes() == exact.tobytes()

"""Scenario loader: built-ins, the format page's example, and one test per kind of bad file."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from world_server.scenario import (
    OBJECT_MASS_DEFAULT,
    ROBOT_DEFAULTS,
    RobotSpec,
    Scenario,
    ScenarioError,
    apply_overrides,
    box_vertices,
    builtin_dir,
    builtin_names,
    circle_hits_polygon,
    load_scenario,
    load_scenario_text,
    polygon_problem,
    pusher_offset,
    resolve_formation,
    row_spacing,
)

BAD = Path(__file__).with_name("bad_scenarios")

#: The example at the end of shared/docs/scenario-format.md, verbatim.
EXAMPLE = """\
format = 1
name = "paper-one-obstacle"
description = "Sec. VI-B: one 100x65 cm box in the right row's lane"
max_time = 600.0

[world]
size = [7.0, 2.0]

[goal]
position = [6.3, 1.0]
radius = 0.4

[formation]
leader = [2.3, 1.0]
heading = 0.0
guiders = 14

[[objects]]
radius = 0.14

[[objects]]
radius = 0.12

[[obstacles]]
box = { center = [2.95, 0.475], size = [1.0, 0.65] }
"""

#: The example without its obstacle: a base for files with one thing wrong.
BASE = EXAMPLE.split("[[obstacles]]")[0]


def load(text: str) -> Scenario:
    return load_scenario_text(text, "test.toml")


def error(text: str) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        load(text)
    return info.value


def robot(s: Scenario, rid: str) -> RobotSpec:
    return next(r for r in s.robots if r.id == rid)


# --- built-ins -----------------------------------------------------------------


def test_builtins_are_the_five_expected() -> None:
    assert builtin_names() == [
        "paper-caging-comparison", "paper-epuck-experiment", "paper-no-obstacle",
        "paper-one-obstacle", "paper-two-obstacles",
    ]


@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_loads(name: str) -> None:
    s = load_scenario(name)
    assert s.name == name
    assert s.source == f"builtin:{name}"
    assert s.description
    assert s.robot_ids() == ("L", "P", *(f"G{i}" for i in range(1, s.guiders + 1)))
    assert s.text.startswith(("format", "#"))


def test_builtin_one_obstacle_is_the_format_page_example() -> None:
    assert load_scenario("paper-one-obstacle").text == EXAMPLE


def test_two_obstacles_gap_is_centred_on_the_axis() -> None:
    s = load_scenario("paper-two-obstacles")
    low, high = s.obstacles
    assert max(y for _, y in low) == pytest.approx(0.8)
    assert min(y for _, y in high) == pytest.approx(1.2)
    assert s.formation_leader[1] == pytest.approx(1.0)


def test_epuck_robot_params() -> None:
    s = load_scenario("paper-epuck-experiment")
    assert s.robot.radius == 0.035
    assert s.robot.sensing_range < 0.06
    assert [round(math.degrees(a)) for a in s.robot.sensor_angles] == [
        -10, -40, -90, -160, 160, 90, 40, 10,
    ]


def test_epuck_has_the_papers_six_guiders_at_10cm_spacing() -> None:
    s = load_scenario("paper-epuck-experiment")
    assert s.guiders == 6 and len(s.robots) == 8
    assert s.formation_spacing == 0.10 and s.row_spacing() == 0.10
    assert (robot(s, "G1").x, robot(s, "G1").y) == pytest.approx((0.4, 0.22))  # eq. (8): 2r + eps
    assert [robot(s, f"G{i}").x for i in (1, 2, 3)] == pytest.approx([0.4, 0.3, 0.2])
    assert (robot(s, "P").x, robot(s, "P").y) == pytest.approx((0.2, 0.3))
    gap = s.row_spacing() - 2 * s.robot.radius
    assert gap < 2 * min(o.radius for o in s.objects)  # the ball cannot slip out
    with pytest.raises(ScenarioError) as info:  # the default spacing is too short for 6
        load_scenario("paper-epuck-experiment", overrides={"formation.spacing": 0.08})
    assert info.value.field == "formation.guiders"
    assert "at least 8 guiders" in info.value.problem


def test_path_wins_and_source_is_the_path(tmp_path: Path) -> None:
    f = tmp_path / "mine.toml"
    f.write_text(BASE)
    s = load_scenario(str(f))
    assert s.source == str(f)
    assert s.obstacles == ()


def test_existing_path_wins_over_builtin_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "paper-one-obstacle").write_text(BASE)
    monkeypatch.chdir(tmp_path)
    s = load_scenario("paper-one-obstacle")
    assert s.source == "paper-one-obstacle"
    assert s.obstacles == ()


def test_unknown_name_lists_builtins() -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario("no-such-scenario")
    assert info.value.field == "file"
    assert "no-such-scenario" in str(info.value)
    for name in builtin_names():
        assert name in str(info.value)


# --- the format page's example -------------------------------------------------


def test_example_defaults() -> None:
    s = load(EXAMPLE)
    assert (s.seed, s.dt, s.physics_substeps) == (0, 0.05, 10)
    assert s.size == (7.0, 2.0) and s.goal == (6.3, 1.0) and s.goal_radius == 0.4
    assert s.robot.radius == ROBOT_DEFAULTS["radius"]
    assert s.robot.margin == ROBOT_DEFAULTS["margin"]
    assert s.robot.sensor_angles == tuple(math.radians(a) for a in range(-165, 181, 15))
    assert s.faults.radio_loss == 0.0 and s.faults.kill == ()
    assert [o.mass for o in s.objects] == [OBJECT_MASS_DEFAULT] * 2
    assert s.text == EXAMPLE


def test_example_heads_at_eq8_points_and_row_spacing() -> None:
    s = load(EXAMPLE)
    r, eps = s.robot.radius, s.robot.margin
    lx, ly = s.formation_leader
    h = s.formation_heading
    step = 2 * r + eps
    p1 = (lx + step * math.cos(h - math.pi / 2), ly + step * math.sin(h - math.pi / 2))
    p2 = (lx + step * math.cos(h + math.pi / 2), ly + step * math.sin(h + math.pi / 2))
    g1, g8 = robot(s, "G1"), robot(s, "G8")
    assert (g1.x, g1.y) == pytest.approx(p1) and (g1.row, g1.rank) == (1, 0)
    assert (g8.x, g8.y) == pytest.approx(p2) and (g8.row, g8.rank) == (2, 0)
    assert p1 == pytest.approx((2.3, 0.75)) and p2 == pytest.approx((2.3, 1.25))
    for row, ids in ((1, range(1, 8)), (2, range(8, 15))):
        members = [robot(s, f"G{i}") for i in ids]
        assert [m.rank for m in members] == list(range(7))
        assert all(m.row == row and m.theta == h for m in members)
        for a, b in zip(members, members[1:], strict=False):
            assert math.hypot(a.x - b.x, a.y - b.y) == pytest.approx(step)
            assert b.x < a.x  # running back from the head
    pusher = robot(s, "P")
    assert (pusher.x, pusher.y) == pytest.approx((0.8, 1.0))
    assert (pusher.row, pusher.rank, robot(s, "L").row) == (0, 0, 0)


def test_example_objects_chain_eq1() -> None:
    s = load(EXAMPLE)
    r, eps = s.robot.radius, s.robot.margin
    o1, o2 = s.objects
    assert (o1.x, o1.y) == pytest.approx((2.3 - (r + 0.14 + eps / 2), 1.0))
    assert (o2.x, o2.y) == pytest.approx((o1.x - (0.14 + 0.12 + eps / 2), 1.0))
    assert math.hypot(o2.x - o1.x, o2.y - o1.y) < o1.radius + o2.radius + eps  # eq. (1)


def test_box_becomes_ccw_vertices() -> None:
    s = load(EXAMPLE)
    expected = ((2.45, 0.15), (3.45, 0.15), (3.45, 0.8), (2.45, 0.8))
    for got, want in zip(s.obstacles[0], expected, strict=True):
        assert got == pytest.approx(want)
    assert polygon_problem(s.obstacles[0]) is None
    rotated = box_vertices((1.0, 1.0), (0.4, 0.2), math.radians(30))
    assert polygon_problem(rotated) is None


def test_spacing_default_is_2r_plus_eps_and_unchanged() -> None:
    s = load(EXAMPLE)
    assert s.formation_spacing is None
    assert s.row_spacing() == row_spacing(s.robot) == 2 * s.robot.radius + s.robot.margin
    assert pusher_offset(14, s.robot) == 6 * (2 * s.robot.radius + s.robot.margin)
    # Exactly the poses of an explicit spacing of 2r + eps: the field changes nothing
    # when absent, bit for bit.
    explicit = load(EXAMPLE.replace("guiders = 14", "guiders = 14\nspacing = 0.25"))
    assert explicit.formation_spacing == 0.25
    assert explicit.robots == s.robots and explicit.objects == s.objects
    assert resolve_formation((2.3, 1.0), 0.0, 14, s.robot) == s.robots
    assert resolve_formation((2.3, 1.0), 0.0, 14, s.robot, None) == s.robots


def test_spacing_moves_rows_and_pusher_not_heads() -> None:
    s = load(EXAMPLE.replace("guiders = 14", "guiders = 14\nspacing = 0.3"))
    assert s.formation_spacing == 0.3 and s.row_spacing() == 0.3
    for first in (1, 8):
        members = [robot(s, f"G{i}") for i in range(first, first + 7)]
        assert (members[0].x, members[0].y) == pytest.approx(  # heads: eq. (8), 2r + eps
            (2.3, 0.75 if first == 1 else 1.25)
        )
        assert [m.x for m in members] == pytest.approx([2.3 - 0.3 * k for k in range(7)])
        assert len({m.y for m in members}) == 1
    assert (robot(s, "P").x, robot(s, "P").y) == pytest.approx((2.3 - 6 * 0.3, 1.0))
    assert pusher_offset(14, s.robot, 0.3) == pytest.approx(1.8)
    # the objects' chain (eq. (1)) does not depend on the spacing
    assert [(o.x, o.y) for o in s.objects] == [(o.x, o.y) for o in load(EXAMPLE).objects]


def test_spacing_rotated_formation() -> None:
    text = BASE.replace("leader = [2.3, 1.0]", "leader = [3.5, 1.8]").replace(
        "heading = 0.0", "heading = 1.5707963267948966\nspacing = 0.22"
    )
    s = load(text)
    assert (robot(s, "G1").x, robot(s, "G1").y) == pytest.approx((3.75, 1.8))
    assert (robot(s, "G2").x, robot(s, "G2").y) == pytest.approx((3.75, 1.58))  # back is -y
    assert (robot(s, "P").x, robot(s, "P").y) == pytest.approx((3.5, 1.8 - 6 * 0.22))


def test_rotated_formation() -> None:
    text = BASE.replace("leader = [2.3, 1.0]", "leader = [3.5, 1.8]").replace(
        "heading = 0.0", "heading = 1.5707963267948966"
    )
    s = load(text)
    g1, g8 = robot(s, "G1"), robot(s, "G8")  # heading +y: right is +x, left is -x
    assert (g1.x, g1.y) == pytest.approx((3.75, 1.8))
    assert (g8.x, g8.y) == pytest.approx((3.25, 1.8))
    assert (robot(s, "G2").x, robot(s, "G2").y) == pytest.approx((3.75, 1.55))  # back is -y
    assert (robot(s, "P").x, robot(s, "P").y) == pytest.approx((3.5, 0.3))
    assert (s.objects[0].x, s.objects[0].y) == pytest.approx((3.5, 1.8 - 0.265))


def test_heading_is_radians() -> None:
    s = load(BASE.replace("heading = 0.0", "heading = 6.283185307179586"))
    assert robot(s, "G1").y == pytest.approx(0.75)


def test_explicit_positions_used_as_given() -> None:
    text = BASE.replace(
        "[[objects]]\nradius = 0.12", "[[objects]]\nradius = 0.12\nposition = [1.5, 1.0]\nmass = 1"
    )
    o2 = load(text).objects[1]
    assert (o2.x, o2.y, o2.mass) == (1.5, 1.0, 1.0)


def test_faults_and_kill() -> None:
    text = BASE + (
        '[faults]\nradio_loss = 0.2\nsensor_noise = 0.01\nkill = [{robot = "G5", at = 30}]\n'
    )
    f = load(text).faults
    assert (f.radio_loss, f.sensor_noise) == (0.2, 0.01)
    assert f.kill[0].robot == "G5" and f.kill[0].at == 30.0


def test_int_accepted_for_float() -> None:
    s = load(BASE.replace("max_time = 600.0", "max_time = 600"))
    assert s.max_time == 600.0 and isinstance(s.max_time, float)


# --- overrides -----------------------------------------------------------------


def test_overrides() -> None:
    s = load_scenario(
        "paper-one-obstacle",
        overrides={"formation.guiders": 16, "obstacles[0].box.center": (3.0, 0.475)},
    )
    assert s.guiders == 16 and len(s.robots) == 18
    assert min(x for x, _ in s.obstacles[0]) == pytest.approx(2.5)
    assert s.overrides[0] == ("formation.guiders", 16)


def test_apply_overrides_creates_and_appends_without_touching_input() -> None:
    data = {"formation": {"guiders": 14}, "objects": [{"radius": 0.1}]}
    out = apply_overrides(
        data, {"faults.radio_loss": 0.1, "objects[1].radius": 0.05, "formation.leader": (1, 2)}
    )
    assert out["faults"] == {"radio_loss": 0.1}
    assert out["objects"] == [{"radius": 0.1}, {"radius": 0.05}]
    assert out["formation"]["leader"] == [1, 2]
    assert data == {"formation": {"guiders": 14}, "objects": [{"radius": 0.1}]}


def test_bad_override_is_a_scenario_error() -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario("paper-one-obstacle", overrides={"obstacles[5].box": {}})
    assert info.value.field == "obstacles[5].box"
    with pytest.raises(ScenarioError) as info:
        load_scenario("paper-one-obstacle", overrides={"formation.guiders": 7})
    assert info.value.field == "formation.guiders"


# --- bad files: one per kind ---------------------------------------------------


def test_toml_syntax_error_at_end_has_line_and_column() -> None:
    e = error("format = 1\nname = [1, 2\n")
    assert e.field == "toml"
    assert e.problem == "Unclosed array (at end of document, line 3, column 1)"


def test_toml_syntax_error_has_line_and_column() -> None:
    path = str(BAD / "toml-syntax.toml")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    e = info.value
    assert (e.source, e.field) == (path, "toml")
    assert "line" in e.problem and "column" in e.problem
    assert str(e).startswith(f"{path}: toml: ")
    assert "\n" not in str(e)


def test_clockwise_polygon_file() -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario(str(BAD / "clockwise-polygon.toml"))
    assert info.value.field == "obstacles[0].vertices"
    assert "clockwise" in info.value.problem




def top(line: str, base: str = BASE) -> str:
    """``base`` with a top-level line added (before the first table)."""
    return base.replace("max_time = 600.0\n", f"max_time = 600.0\n{line}\n", 1)


OBST = "[[obstacles]]\nvertices = {}\n"

BAD_CASES = [
    # (id, text, field, words in the problem)
    ("missing-field", BASE.replace("max_time = 600.0\n", ""), "max_time", "missing"),
    ("missing-table", BASE.replace("[goal]\nposition = [6.3, 1.0]\nradius = 0.4\n", ""),
     "goal", "missing required table [goal]"),
    ("missing-in-table", BASE.replace("radius = 0.4\n", ""), "goal.radius",
     "missing required field (in [goal])"),
    ("wrong-type", BASE.replace("max_time = 600.0", 'max_time = "600"'), "max_time", "number"),
    ("bool-for-int", BASE.replace("guiders = 14", "guiders = true"), "formation.guiders",
     "integer"),
    ("bool-for-float", BASE.replace("heading = 0.0", "heading = false"), "formation.heading",
     "boolean"),
    ("float-for-int", BASE.replace("guiders = 14", "guiders = 14.0"), "formation.guiders",
     "integer"),
    ("bad-pair", BASE.replace("leader = [2.3, 1.0]", "leader = [2.3]"), "formation.leader",
     "[x, y]"),
    ("bad-name", BASE.replace('name = "paper-one-obstacle"', 'name = "Paper One"'), "name",
     "[a-z0-9-]+"),
    ("bad-format", BASE.replace("format = 1", "format = 2"), "format", "format 1"),
    ("negative-max-time", BASE.replace("max_time = 600.0", "max_time = -1.0"), "max_time", "> 0"),
    ("zero-dt", BASE.replace("size = [7.0, 2.0]", "size = [7.0, 2.0]\ndt = 0"), "world.dt", "> 0"),
    ("bad-substeps", BASE.replace("size = [7.0, 2.0]", "size = [7.0, 2.0]\nphysics_substeps = 0"),
     "world.physics_substeps", ">= 1"),
    ("negative-size", BASE.replace("size = [7.0, 2.0]", "size = [7.0, -2.0]"), "world.size",
     "> 0"),
    ("goal-outside", BASE.replace("position = [6.3, 1.0]", "position = [7.3, 1.0]"),
     "goal.position", "outside"),
    ("robot-negative", BASE + "[robot]\nmax_speed = -0.1\n", "robot.max_speed", "> 0"),
    ("robot-no-sensors", BASE + "[robot]\nsensor_angles_deg = []\n", "robot.sensor_angles_deg",
     "at least one"),
    ("odd-guiders", BASE.replace("guiders = 14", "guiders = 13"), "formation.guiders", "even"),
    ("one-guider", BASE.replace("guiders = 14", "guiders = 1"), "formation.guiders", ">= 2"),
    ("concave-polygon",
     BASE + OBST.format("[[4.0, 0.2], [5.0, 0.2], [4.5, 0.4], [5.0, 0.6], [4.0, 0.6]]"),
     "obstacles[0].vertices", "concave"),
    ("clockwise-polygon", BASE + OBST.format("[[4.0, 0.2], [4.0, 0.6], [5.0, 0.6], [5.0, 0.2]]"),
     "obstacles[0].vertices", "clockwise"),
    ("two-vertices", BASE + OBST.format("[[4.0, 0.2], [5.0, 0.2]]"), "obstacles[0].vertices",
     "at least 3"),
    ("self-crossing",
     BASE + OBST.format("[[5.0, 1.0], [4.12, 1.29], [4.65, 0.52], [4.65, 1.48], [4.12, 0.71]]"),
     "obstacles[0].vertices", "crosses"),
    ("box-and-vertices",
     BASE + "[[obstacles]]\nvertices = [[4, 0.2], [5, 0.2], [5, 0.6]]\n"
     "box = { center = [4.5, 0.4], size = [1, 0.4] }\n", "obstacles[0]", "exactly one"),
    ("neither-box-nor-vertices", BASE + "[[obstacles]]\n", "obstacles[0]", "exactly one"),
    ("obstacle-outside-arena", BASE + OBST.format("[[6.5, 0.2], [7.5, 0.2], [7.0, 0.6]]"),
     "obstacles[0].vertices", "outside"),
    ("box-outside-arena", BASE + "[[obstacles]]\nbox = { center = [4.5, 1.9], size = [1, 0.4] }\n",
     "obstacles[0].box", "outside"),
    ("obstacle-overlaps-robot",
     BASE + "[[obstacles]]\nbox = { center = [2.95, 0.475], size = [1.2, 0.65] }\n",
     "obstacles[0].box", "robot G1"),
    ("obstacle-overlaps-object",
     BASE + OBST.format("[[1.9, 0.98], [2.0, 0.98], [2.0, 1.02], [1.9, 1.02]]"),
     "obstacles[0].vertices", "object O1"),
    ("radio-loss-one", BASE + "[faults]\nradio_loss = 1.0\n", "faults.radio_loss", "[0, 1)"),
    ("radio-loss-negative", BASE + "[faults]\nradio_loss = -0.1\n", "faults.radio_loss", "[0, 1)"),
    ("negative-noise", BASE + "[faults]\nsensor_noise = -0.1\n", "faults.sensor_noise", ">= 0"),
    ("kill-unknown-robot", BASE + '[faults]\nkill = [{robot = "G15", at = 3.0}]\n',
     "faults.kill[0].robot", "G15"),
    ("kill-negative-time", BASE + '[faults]\nkill = [{robot = "G5", at = -3.0}]\n',
     "faults.kill[0].at", ">= 0"),
    ("kill-twice", BASE + '[faults]\nkill = [{robot = "G5", at = 3}, {robot = "G5", at = 4}]\n',
     "faults.kill[1].robot", "already"),
    ("unknown-top-field", top("seeed = 3"), "seeed", "did you mean 'seed'"),
    ("unknown-field-typo", BASE.replace("guiders = 14", "guider = 14"), "formation.guider",
     "did you mean 'guiders'"),
    ("unknown-box-field",
     BASE + "[[obstacles]]\nbox = { center = [4.5, 0.4], size = [1, 0.4], angle = 3 }\n",
     "obstacles[0].box.angle", "unknown field"),
    ("unknown-kill-field", BASE + '[faults]\nkill = [{robot = "G5", time = 3}]\n',
     "faults.kill[0].time", "unknown field"),
    ("nan", BASE.replace("max_time = 600.0", "max_time = nan"), "max_time", "finite"),
    ("inf-in-pair", BASE.replace("position = [6.3, 1.0]", "position = [inf, 1.0]"),
     "goal.position", "finite"),
    ("nan-in-vertex", BASE + OBST.format("[[4.0, 0.2], [5.0, nan], [4.5, 0.6]]"),
     "obstacles[0].vertices[1]", "finite"),
    ("object-too-wide", BASE.replace("radius = 0.14", "radius = 0.16"), "objects[0].radius",
     "corridor"),
    ("object-too-small", BASE.replace("radius = 0.14", "radius = 0.02"), "objects[0].radius",
     "slips through"),
    # without formation.spacing the loader derives one (test_a_missing_spacing_is_derived...);
    # with 4 guiders no spacing holds: its gaps would let the objects out
    ("objects-do-not-fit", BASE.replace("guiders = 14", "guiders = 4"), "formation.guiders",
     "no row spacing holds the objects with 4 guiders"),
    ("no-objects", BASE.split("[[objects]]")[0], "objects", "at least one"),
    ("object-outside-arena", BASE + "[[objects]]\nradius = 0.1\nposition = [0.05, 1.0]\n",
     "objects[2].position", "arena"),
    ("object-overlaps-robot", BASE + "[[objects]]\nradius = 0.1\nposition = [2.4, 1.1]\n",
     "objects[2].position", "robot"),
    ("objects-overlap", BASE + "[[objects]]\nradius = 0.1\nposition = [1.6, 1.0]\n",
     "objects[2].position", "overlaps O2"),
    ("robot-outside-arena", BASE.replace("leader = [2.3, 1.0]", "leader = [1.0, 1.0]"),
     "formation.leader", "robot P would stand at (-0.500, 1.000), not inside"),
    ("huge-guiders", BASE.replace("guiders = 14", "guiders = 1000000000000"),
     "formation.guiders", "<= 500"),
    ("negative-seed", top("seed = -1"), "seed", ">= 0"),
    ("bool-seed", top("seed = true"), "seed", "integer"),
    ("two-line-description", BASE.replace("row's lane", 'row\'s lane\\nmore'), "description",
     "one line"),
    ("objects-as-table", top("objects = { radius = 0.1 }", BASE.split("[[objects]]")[0]),
     "objects", "array of tables"),
    ("spacing-is-2r", BASE.replace("guiders = 14", "guiders = 14\nspacing = 0.2"),
     "formation.spacing", "must be > 2 r = 0.2 m"),
    ("spacing-below-2r", BASE.replace("guiders = 14", "guiders = 14\nspacing = 0.15"),
     "formation.spacing", "overlap"),
    ("spacing-negative", BASE.replace("guiders = 14", "guiders = 14\nspacing = -1"),
     "formation.spacing", "must be > 2 r"),
    ("spacing-not-a-number", BASE.replace("guiders = 14", 'guiders = 14\nspacing = "wide"'),
     "formation.spacing", "expected a number"),
    # gap 0.24 m = O2's diameter (0.24 m): O2 would slip between guiders
    ("spacing-gap-as-wide-as-object",
     BASE.replace("guiders = 14", "guiders = 6\nspacing = 0.44"),
     "formation.spacing", "smallest object (O2, 0.24 m wide)"),
    ("spacing-gap-wider-than-object",
     BASE.replace("guiders = 14", "guiders = 6\nspacing = 0.5"),
     "formation.spacing", "would slip through; use a spacing below 0.44 m"),
    ("spacing-too-short-for-objects",
     BASE.replace("guiders = 14", "guiders = 6\nspacing = 0.21"),
     "formation.guiders", "at least 10 guiders"),
    ("spacing-rows-too-long",
     BASE.replace("guiders = 14", "guiders = 40\nspacing = 0.4"),
     "formation.guiders", "at 0.4 m spacing"),
]


@pytest.mark.parametrize(("text", "field", "words"), [c[1:] for c in BAD_CASES],
                         ids=[c[0] for c in BAD_CASES])
def test_bad_file(text: str, field: str, words: str) -> None:
    e = error(text)
    assert e.field == field, str(e)
    assert words in e.problem, str(e)
    assert str(e) == f"test.toml: {field}: {e.problem}"
    assert "\n" not in str(e)


def test_first_problem_wins() -> None:
    text = BASE.replace("max_time = 600.0", "max_time = -1").replace("guiders = 14", "guiders = 3")
    assert error(text).field == "max_time"


# --- geometry helpers ----------------------------------------------------------


def test_circle_vs_polygon_is_exact() -> None:
    square = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
    assert circle_hits_polygon((0.5, 0.5), 0.01, square)  # inside
    assert circle_hits_polygon((1.05, 0.5), 0.1, square)  # over an edge
    assert not circle_hits_polygon((1.1, 0.5), 0.1, square)  # touching only
    assert not circle_hits_polygon((1.08, 1.08), 0.1, square)  # near the corner, outside
    assert circle_hits_polygon((1.07, 1.07), 0.1, square)


def test_heading_deg_is_the_heading_in_degrees_and_a_degree_looking_heading_warns() -> None:
    rad = load_scenario_text(EXAMPLE.replace("heading = 0.0", "heading = 0.08726646259971647"),
                             "t")
    deg = load_scenario_text(EXAMPLE.replace("heading = 0.0", "heading_deg = 5.0"), "t")
    assert deg.formation_heading == pytest.approx(math.radians(5))
    assert [c for r in deg.robots for c in (r.x, r.y)] == pytest.approx(
        [c for r in rad.robots for c in (r.x, r.y)])
    assert rad.warnings == () and deg.warnings == ()
    with pytest.raises(ScenarioError, match="not both"):
        load_scenario_text(EXAMPLE.replace("heading = 0.0", "heading = 0.0\nheading_deg = 0"),
                           "t")
    # 4 pi rad loads (the same formation as 0), but says what it looks like.
    odd = load_scenario_text(EXAMPLE.replace("heading = 0.0", "heading = 12.566370614359172"),
                             "t")
    assert len(odd.warnings) == 1
    assert "formation.heading" in odd.warnings[0] and "heading_deg = 12.5664" in odd.warnings[0]
    # 30 (meant as degrees) turns the rows out of the arena: the error says why too.
    with pytest.raises(ScenarioError, match="more than 2 pi.*heading_deg = 30"):
        load_scenario_text(EXAMPLE.replace("heading = 0.0", "heading = 30"), "t")


def test_the_annotated_example_of_docs_scenarios_md_loads_as_documented() -> None:
    doc = (Path(__file__).parents[2] / "docs" / "scenarios.md").read_text()
    section = doc[doc.index("## A complete, annotated example"):]
    text = section[section.index("```toml\n") + 8:section.index("```\n", 10)]
    s = load_scenario_text(text, "docs/scenarios.md")
    base = load_scenario("paper-one-obstacle")
    assert s.name == "my-first-run" and s.warnings == ()
    assert s.robot == base.robot  # every [robot] line is the default
    assert [(r.id, r.x, r.y) for r in s.robots] == [(r.id, r.x, r.y) for r in base.robots]
    assert [(o.x, o.y, o.mass) for o in s.objects] == [(o.x, o.y, o.mass) for o in base.objects]
    assert len(s.obstacles) == 2 and s.obstacles[0] == base.obstacles[0]


def test_a_missing_spacing_is_derived_from_what_the_objects_need() -> None:
    # 6 guiders at the paper's scale: 2 r + eps = 0.25 m leaves the pusher
    # 0.5 m behind the leader, the chain needs 0.795 m: 0.398 m a rank
    s = load_scenario_text(BASE.replace("guiders = 14", "guiders = 6"), source="six")
    assert s.formation_spacing == 0.398 and s.row_spacing() == 0.398
    gap = s.row_spacing() - 2 * s.robot.radius
    assert gap < 2 * min(o.radius for o in s.objects)
    # the paper's e-puck team (6 guiders) without the built-in's 10 cm
    text = (builtin_dir() / "paper-epuck-experiment.toml").read_text()
    text = "\n".join(ln for ln in text.splitlines() if not ln.startswith("spacing")) + "\n"
    e = load_scenario_text(text, source="epuck")
    assert e.formation_spacing == 0.098
    assert e.row_spacing() - 2 * e.robot.radius < 2 * min(o.radius for o in e.objects)
    # the default holds: nothing derived
    assert load_scenario_text(BASE, source="base").formation_spacing is None


def test_a_team_no_spacing_can_hold_is_refused_saying_why() -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(BASE.replace("guiders = 14", "guiders = 2"), source="two")
    assert info.value.field == "formation.guiders"
    assert "rows of one robot" in info.value.problem and "at least 6 guiders" in info.value.problem
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(BASE.replace("guiders = 14", "guiders = 4"), source="four")
    assert "slips through" in info.value.problem and "at least 6 guiders" in info.value.problem

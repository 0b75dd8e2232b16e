"""``swarm layouts``: seeded random layouts that the scenario loader accepts."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from swarm_tools.cli import main

from world_server.scenario import load_scenario


def test_layouts_are_valid_scenarios_of_every_kind_and_seeded(tmp_path: Path, capsys) -> None:
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    assert main(["layouts", str(a), "--count", "16", "--seed", "3"]) == 0
    written = capsys.readouterr().out.split()
    files = sorted(a.glob("*.toml"))
    assert [str(f) for f in files] == sorted(written) and len(files) == 16
    kinds = {f.stem.split("-")[-1] for f in files}
    assert kinds == {"one", "alt", "poly", "turn", "three", "bend", "gap", "epuck"}
    for f in files:
        sc = load_scenario(str(f))
        assert len(sc.robots) == (8 if "epuck" in f.stem else 16)
        assert len(sc.obstacles) >= (0 if "turn" in f.stem else 1)
        assert len(sc.objects) == (3 if "three" in f.stem else 2)
    assert len(load_scenario(str(a / "random3-01-alt.toml")).obstacles) == 2
    assert len(load_scenario(str(a / "random3-06-gap.toml")).obstacles) == 2
    # the same seed, the same files, byte for byte; another seed, others
    assert main(["layouts", str(b), "--count", "16", "--seed", "3"]) == 0
    assert all(f.read_bytes() == (b / f.name).read_bytes() for f in files)
    assert main(["layouts", str(c), "--count", "16", "--seed", "4"]) == 0
    assert (c / "random4-00-one.toml").read_text() != (a / "random3-00-one.toml").read_text()
    # seed 83 first draws a concave polygon for its third layout: drawn again
    d = tmp_path / "d"
    assert main(["layouts", str(d), "--count", "3", "--seed", "83"]) == 0
    assert len(load_scenario(str(d / "random83-02-poly.toml")).obstacles) == 1


def test_a_bend_turns_30_to_90_degrees_with_a_box_beside_the_start(tmp_path: Path) -> None:
    out = tmp_path / "b"
    assert main(["layouts", str(out), "--count", "12", "--seed", "5", "--kinds", "bend"]) == 0
    for f in sorted(out.glob("*.toml")):
        sc = load_scenario(str(f))
        leader = sc.robots[0]
        (lx, ly), (gx, gy) = (leader.x, leader.y), sc.goal
        angle = math.degrees(math.atan2(gy - ly, gx - lx))
        assert 29.0 < angle < 91.0, (f.name, angle)
        (ob,) = sc.obstacles
        assert min(x for x, _ in ob) < lx + 1.0 + 1e-9  # beside the formation's first metre


def test_a_mirror_image_reflects_every_position_and_keeps_polygons_counter_clockwise(
        tmp_path: Path) -> None:
    out = tmp_path / "m"
    assert main(["layouts", str(out), "--count", "8", "--seed", "2", "--mirror"]) == 0
    files = sorted(out.glob("*.toml"))
    assert len(files) == 16
    for f in files:
        if f.stem.endswith("-mirror"):
            continue
        sc, mi = load_scenario(str(f)), load_scenario(str(out / f"{f.stem}-mirror.toml"))
        h = sc.size[1]
        assert mi.goal == pytest.approx((sc.goal[0], h - sc.goal[1]))
        for a, b in zip(sc.obstacles, mi.obstacles, strict=True):
            assert sorted((x, round(h - y, 6)) for x, y in a) == sorted(
                (x, round(y, 6)) for x, y in b)
        # the world is reflected; the team is the same (row 1 on the leader's right), so
        # the rows trade places and every robot stands where a robot stood, reflected
        assert sorted((round(r.x, 6), round(h - r.y, 6)) for r in sc.robots) == sorted(
            (round(r.x, 6), round(r.y, 6)) for r in mi.robots)
        assert mi.formation_heading == -sc.formation_heading


def test_the_five_kind_files_of_earlier_sessions_are_drawn_again(tmp_path: Path) -> None:
    out = tmp_path / "k"
    assert main(["layouts", str(out), "--count", "5", "--seed", "7",
                 "--kinds", "one,alt,poly,turn,three"]) == 0
    # the repo's alternating-close is random7-06-alt of that generator, drawn again here
    assert sorted(f.stem for f in out.glob("*.toml")) == [
        "random7-00-one", "random7-01-alt", "random7-02-poly", "random7-03-turn",
        "random7-04-three"]
    assert main(["layouts", str(tmp_path / "x"), "--kinds", "one,spiral"]) == 2


def test_layouts_never_overwrite_and_refuse_bad_arguments(tmp_path: Path, capsys) -> None:
    out = tmp_path / "l"
    assert main(["layouts", str(out), "--count", "3", "--seed", "1"]) == 0
    first = (out / "random1-00-one.toml").read_bytes()
    (out / "random1-00-one.toml").write_text("mine")
    capsys.readouterr()
    # asking for more of the same seed would overwrite: refused, nothing written
    assert main(["layouts", str(out), "--count", "5", "--seed", "1"]) == 2
    assert "exists" in capsys.readouterr().err
    assert (out / "random1-00-one.toml").read_text() == "mine"
    assert not (out / "random1-03-turn.toml").exists()
    assert first != b"mine"
    assert main(["layouts", str(out), "--count", "0"]) == 2
    assert "--count" in capsys.readouterr().err
    afile = tmp_path / "file"
    afile.write_text("x")
    assert main(["layouts", str(afile)]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert afile.read_text() == "x"


def test_a_gap_walls_one_row_and_leaves_room_for_the_other(tmp_path: Path) -> None:
    out = tmp_path / "g"
    assert main(["layouts", str(out), "--count", "6", "--seed", "4", "--kinds", "gap"]) == 0
    for f in sorted(out.glob("*.toml")):
        sc = load_scenario(str(f))
        axis = sc.robots[0].y
        faces = sorted(min(abs(y - axis) for _, y in ob) for ob in sc.obstacles)
        r, eps = sc.robot.radius, sc.robot.margin
        assert r + eps < faces[0] < 2 * r + eps + 0.01  # in that row's lane: no guider fits
        assert 3 * r + eps < faces[1] < 3 * r + eps + 0.15  # one row fits, not much more

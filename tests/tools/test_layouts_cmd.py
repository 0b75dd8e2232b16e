"""``swarm layouts``: seeded random layouts that the scenario loader accepts."""

from __future__ import annotations

from pathlib import Path

from swarm_tools.cli import main

from world_server.scenario import load_scenario


def test_layouts_are_valid_scenarios_of_every_kind_and_seeded(tmp_path: Path, capsys) -> None:
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    assert main(["layouts", str(a), "--count", "10", "--seed", "3"]) == 0
    written = capsys.readouterr().out.split()
    files = sorted(a.glob("*.toml"))
    assert [str(f) for f in files] == sorted(written) and len(files) == 10
    kinds = {f.stem.split("-")[-1] for f in files}
    assert kinds == {"one", "alt", "poly", "turn", "three"}
    for f in files:
        sc = load_scenario(str(f))
        assert len(sc.robots) == 16 and len(sc.obstacles) >= (0 if "turn" in f.stem else 1)
        assert len(sc.objects) == (3 if "three" in f.stem else 2)
    assert len(load_scenario(str(a / "random3-01-alt.toml")).obstacles) == 2
    # the same seed, the same files, byte for byte; another seed, others
    assert main(["layouts", str(b), "--count", "10", "--seed", "3"]) == 0
    assert all(f.read_bytes() == (b / f.name).read_bytes() for f in files)
    assert main(["layouts", str(c), "--count", "10", "--seed", "4"]) == 0
    assert (c / "random4-00-one.toml").read_text() != (a / "random3-00-one.toml").read_text()
    # seed 83 first draws a concave polygon for its third layout: drawn again
    d = tmp_path / "d"
    assert main(["layouts", str(d), "--count", "3", "--seed", "83"]) == 0
    assert len(load_scenario(str(d / "random83-02-poly.toml")).obstacles) == 1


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

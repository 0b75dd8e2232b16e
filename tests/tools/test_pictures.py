"""swarm plot, frames, animate on a synthetic record: files of the right size showing the run."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image
from swarm_tools import animate, draw, frames
from swarm_tools.cli import main as swarm
from swarm_tools.record import read_record, write_demo_record

from world_server.recorder import ROLE_COLOURS, STATE_COLOURS, state_colour


@pytest.fixture(scope="module")
def record_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("pics") / "demo.mcap"
    write_demo_record(path, cycles=4, kill="G3")
    return path


@pytest.fixture(scope="module")
def record(record_path):
    return read_record(record_path)


def _rgb(img: Image.Image) -> np.ndarray:
    return np.asarray(img.convert("RGB")).reshape(-1, 3).astype(int)


def _pixels_near(img: Image.Image, colour: tuple[float, float, float], tol: int = 12) -> int:
    """How many pixels are within ``tol`` (per channel, 0..255) of ``colour``."""
    want = np.array([round(255 * c) for c in colour])
    return int((np.abs(_rgb(img) - want).max(axis=1) <= tol).sum())


def _n_frames(img: Image.Image) -> int:
    return int(getattr(img, "n_frames", 1))


def _not_blank(img: Image.Image) -> None:
    px = _rgb(img)
    packed = (px[:, 0] << 16) | (px[:, 1] << 8) | px[:, 2]
    assert len(np.unique(packed)) > 50
    assert (px < 250).any(axis=1).mean() > 0.05  # more than a few lines on white


def test_plot_writes_a_png_next_to_the_record(record_path, record, capsys):
    assert swarm(["plot", str(record_path)]) == 0
    out = record_path.with_name("demo-trajectories.png")
    assert capsys.readouterr().out.strip() == str(out)
    img = Image.open(out)
    assert img.format == "PNG"
    # 12 in wide at 150 dpi; the height follows the arena's 7 x 2 m aspect.
    assert img.size[0] == 1800
    box = draw.arena_box(record)
    ax_h = 11.0 * box.height / box.width
    assert abs(img.size[1] - round((ax_h + 0.4 + 0.45 + 0.4) * 150)) <= 1
    _not_blank(img)
    for role in ("leader", "pusher", "guider", "object"):
        assert _pixels_near(img, ROLE_COLOURS[role]) > 200, role


def test_plot_output_option(record_path, tmp_path):
    out = tmp_path / "fig9.png"
    assert swarm(["plot", str(record_path), "-o", str(out)]) == 0
    assert Image.open(out).size[0] == 1800


def test_frames_one_panel_per_time(record_path, record, tmp_path):
    out = tmp_path / "frames.png"
    assert swarm(["frames", str(record_path), "--at", "0", "3.4", "8", "20", "-o", str(out)]) == 0
    img = Image.open(out)
    _not_blank(img)
    w, h = img.size
    assert w > 1000 and h > 600
    # The states of the shown panels are drawn in their colours, and the VEDF points.
    for state in ("stop", "following-in-contact", "lining-up", "dead"):
        assert _pixels_near(img, STATE_COLOURS[state]) > 300, state
    assert _pixels_near(img, draw.VEDF_COLOUR, tol=30) > 20


def test_frames_default_times_cover_the_run(record_path, record):
    times = frames.default_times(record)
    assert len(times) == frames.DEFAULT_PANELS
    assert times[0] == record.times[0] and times[-1] == record.times[-1]
    assert swarm(["frames", str(record_path)]) == 0
    out = record_path.with_name("demo-frames.png")
    _not_blank(Image.open(out))


def test_frames_beyond_the_record_warn(record_path, tmp_path, capsys):
    out = tmp_path / "late.png"
    assert swarm(["frames", str(record_path), "--at", "1e6", "-o", str(out)]) == 0
    assert "outside the record" in capsys.readouterr().err
    assert out.exists()


def test_vedf_points_follow_eq_8(record):
    """p1,2 = p^L +- (2r + eps) at gamma -+ pi/2; gamma from the leader's payload."""
    gammas = draw.leader_gammas(record)
    assert np.all(gammas == 0.0)  # the demo leader broadcasts gamma = 0
    i = 100
    p1, p2 = draw.vedf_points(record, i, 0.0)
    lx, ly = record.robot_poses[i, 0, :2]
    d = 2 * 0.10 + 0.05
    assert p1 == pytest.approx((lx, ly - d)) and p2 == pytest.approx((lx, ly + d))
    p1, _ = draw.vedf_points(record, i, math.pi / 2)
    assert p1 == pytest.approx((lx + d, ly))


def test_gamma_falls_back_to_the_leader_heading(record):
    from dataclasses import replace

    silent = replace(record, radio=tuple(() for _ in record.radio))
    g = draw.leader_gammas(silent)
    assert np.array_equal(g, record.robot_poses[:, 0, 2])


def test_animate_gif_has_a_frame_per_sample(record_path, record, tmp_path):
    out = tmp_path / "run.gif"
    assert swarm(["animate", str(record_path), "-o", str(out), "--fps", "5", "--speed", "4"]) == 0
    img = Image.open(out)
    assert img.format == "GIF"
    want = len(animate.frame_indices(record, 5, 4))
    assert _n_frames(img) == want > 5
    img.seek(0)
    first = _rgb(img).copy()
    img.seek(_n_frames(img) - 1)
    last = _rgb(img)
    assert (first != last).any(axis=1).sum() > 1000  # the team moved
    _not_blank(img)


def test_animate_default_output_and_speed(record_path, record):
    assert animate.default_speed(record) == 1.0  # a short run plays in real time
    assert swarm(["animate", str(record_path), "--fps", "2"]) == 0
    gif = record_path.with_name(record_path.stem + "-animation.gif")
    assert _n_frames(Image.open(gif)) == len(
        animate.frame_indices(record, 2, 1.0)
    )


def test_animate_mp4_needs_ffmpeg(record_path, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(animate.shutil, "which", lambda name: None)
    assert swarm(["animate", str(record_path), "-o", str(tmp_path / "x.mp4")]) == 2
    assert "ffmpeg" in capsys.readouterr().err


@pytest.mark.parametrize("cmd", ["plot", "frames", "animate"])
def test_pictures_refuse_what_is_not_a_record(cmd, tmp_path, capsys):
    assert swarm([cmd, str(tmp_path / "none.mcap")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_unknown_states_get_stable_colours():
    assert state_colour("Following_In_Contact") == STATE_COLOURS["following-in-contact"]
    assert state_colour("my-new-state") == state_colour("my-new-state")
    assert state_colour("my-new-state") not in STATE_COLOURS.values()


@pytest.mark.parametrize("suffix", [".pdf", ".svg"])
@pytest.mark.parametrize("tool", ["plot", "frames"])
def test_vector_output_is_what_its_name_says(record_path, tmp_path, tool, suffix):
    out = tmp_path / f"fig{suffix}"
    args = [tool, str(record_path), "-o", str(out)]
    if tool == "frames":
        args += ["--at", "0", "8"]
    assert swarm(args) == 0
    data = out.read_bytes()
    if suffix == ".pdf":
        assert data.startswith(b"%PDF-")
        assert b"/FontFile2" in data  # TrueType embedded (pdf.fonttype 42), not Type 3
        assert b"/Type3" not in data
    else:
        assert data.lstrip().startswith(b"<?xml") and b"<svg" in data[:2000]


def test_an_unknown_figure_suffix_is_refused(record_path, tmp_path, capsys):
    assert swarm(["plot", str(record_path), "-o", str(tmp_path / "fig.jpeg")]) == 2
    err = capsys.readouterr().err
    assert ".pdf" in err and ".svg" in err and not (tmp_path / "fig.jpeg").exists()

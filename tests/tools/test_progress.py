"""Progress: a rich bar on a terminal, plain lines when piped, nothing with --quiet."""

from __future__ import annotations

import io
import re

from swarm_tools.progress import CountProgress, RunProgress, clock_text

from world_server.loop import Progress


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _feed(progress: RunProgress) -> None:
    progress.starting("starting 16 robot processes")
    progress.connected(16, 16)
    for k in range(1, 4):
        progress(Progress(tick=40 * k, sim_time=2.0 * k, wall_time=0.5 * k, distances=[3.0, 4.0]))
    progress.done()


def test_piped_progress_is_plain_lines_with_share_elapsed_eta_and_rate() -> None:
    out = io.StringIO()
    _feed(RunProgress(30.0, ["O1", "O2"], stream=out, clock=lambda: 0.0))
    lines = out.getvalue().splitlines()
    assert lines[0] == "starting 16 robot processes"
    assert "\x1b" not in out.getvalue() and "\r" not in out.getvalue()
    run = [ln for ln in lines if ln.startswith("t = ")]
    assert run == ["t = 2.00 / 30 s (7%)  elapsed 0:00:00  ETA 0:00:07  82 ticks/s  "
                   "to goal: O1 3.00 m O2 4.00 m"]  # then one line per 5 s of wall time


def test_a_terminal_gets_a_bar_with_percentage_and_eta() -> None:
    out = Terminal()
    _feed(RunProgress(30.0, ["O1", "O2"], stream=out))
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", out.getvalue())
    assert "━" in text and "20%" in text and "ETA" in text and "ticks/s" in text
    assert "starting 16 robot processes" in text or "16/16 robots connected" in text


def test_quiet_prints_nothing() -> None:
    for stream in (io.StringIO(), Terminal()):
        _feed(RunProgress(30.0, ["O1"], quiet=True, stream=stream))
        with CountProgress(3, "runs", quiet=True, stream=stream) as c:
            c.advance(3)
        assert stream.getvalue() == ""


def test_counted_progress_plain_lines() -> None:
    out = io.StringIO()
    t = [0.0]
    with CountProgress(4, "sweep seed: runs", stream=out, clock=lambda: t[0]) as c:
        t[0] = 10.0
        c.advance()
        t[0] = 40.0
        c.advance(3)
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("sweep seed: runs: 0/4 (0%)")
    assert lines[1] == "sweep seed: runs: 1/4 (25%)  elapsed 0:00:10  ETA 0:00:30"
    assert lines[-1].startswith("sweep seed: runs: 4/4 (100%)")
    assert clock_text(None) == "-:--:--" and clock_text(3725) == "1:02:05"

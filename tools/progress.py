"""Progress on stderr, as the tools people know show it.

On a terminal: a ``rich`` display, a spinner while processes start, then a bar
of simulated time as a share of ``max_time`` with percentage, elapsed time,
ETA, ticks per second and each object's distance to the goal. Piped (not a
terminal): a plain line when something starts and then every
:data:`PLAIN_EVERY` wall seconds. ``quiet``: nothing at all.

:class:`RunProgress` is the ``LoopOptions.progress`` callback of one run;
:class:`CountProgress` counts finished items (sweep runs, animation frames,
layouts).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from typing import Any, TextIO

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    SpinnerColumn,
    TaskProgressColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.progress import Progress as RichProgress
from rich.table import Column

from world_server.loop import Progress

#: Wall seconds between two plain progress lines when stderr is not a terminal.
PLAIN_EVERY = 5.0


def clock_text(seconds: float | None) -> str:
    """``h:mm:ss`` as rich shows it, ``-:--:--`` when unknown."""
    if seconds is None or seconds != seconds or seconds == float("inf"):
        return "-:--:--"
    s = int(round(max(0.0, seconds)))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def _fixed(width: int | None = None) -> Column:
    """A column rich never squeezes into an ellipsis."""
    return Column(no_wrap=True, min_width=width)


def _console(stream: TextIO | None) -> Console:
    return Console(file=stream or sys.stderr, highlight=False)


class RunProgress:
    """Progress of one run. Call :meth:`starting` while processes start,
    :meth:`connected` as robots come alive, pass the object as the loop's
    ``progress`` callback, and call :meth:`done` at the end (also on errors)."""

    def __init__(
        self,
        max_time: float,
        object_ids: Sequence[str],
        *,
        quiet: bool = False,
        label: str = "",
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.max_time = max(max_time, 1e-9)
        self.ids = list(object_ids)
        self.quiet = quiet
        self.label = label
        self._clock = clock
        self._console = _console(stream)
        self.terminal = self._console.is_terminal and not quiet
        self._rich: RichProgress | None = None
        self._task: Any = None
        self._running = False
        self._last_plain = -float("inf")
        self._t0 = clock()

    # ------------------------------------------------------------ rich display
    def _ensure_rich(self, text: str) -> None:
        if self._rich is not None:
            return
        self._rich = RichProgress(
            SpinnerColumn(),
            TextColumn("{task.description}", table_column=_fixed()),
            BarColumn(bar_width=16, table_column=_fixed(16)),
            TaskProgressColumn(table_column=_fixed()),
            TimeElapsedColumn(table_column=_fixed(7)),
            TextColumn("ETA", table_column=_fixed()),
            TimeRemainingColumn(table_column=_fixed(7)),
            # What does not fit the terminal is cut here, at the end of the line.
            TextColumn("{task.fields[info]}", table_column=Column(no_wrap=True)),
            console=self._console,
            refresh_per_second=8,
        )
        self._rich.start()
        self._task = self._rich.add_task(text, total=None, info="")

    def _plain(self, line: str, force: bool = False) -> None:
        now = self._clock()
        if force or now - self._last_plain >= PLAIN_EVERY:
            self._last_plain = now
            print(line, file=self._console.file, flush=True)

    # ------------------------------------------------------------ phases
    def starting(self, text: str) -> None:
        """A spinner (or one plain line) while processes start."""
        if self.quiet:
            return
        if self.terminal:
            self._ensure_rich(text)
            assert self._rich is not None
            self._rich.update(self._task, description=text)
        else:
            self._plain(f"{self.label}{text}", force=True)

    def connected(self, alive: int, total: int) -> None:
        """``alive`` of ``total`` robots hold their liveliness token."""
        if self.quiet:
            return
        text = f"{alive}/{total} robots connected"
        if self.terminal:
            self._ensure_rich(text)
            assert self._rich is not None
            self._rich.update(self._task, description=text)
        elif alive == 0:
            self._plain(f"{self.label}waiting for {total} robots", force=True)

    def line(self, p: Progress) -> str:
        """The plain progress line of ``p``."""
        share = 100.0 * p.sim_time / self.max_time
        eta = None
        if p.sim_time > 0 and p.wall_time > 0:
            eta = (self.max_time - p.sim_time) * p.wall_time / p.sim_time
        return (f"{self.label}t = {p.sim_time:.2f} / {self.max_time:g} s ({share:.0f}%)  "
                f"elapsed {clock_text(p.wall_time)}  ETA {clock_text(eta)}  "
                f"{self.rate(p)}  to goal: {self.distances(p)}")

    @staticmethod
    def rate(p: Progress) -> str:
        # Over the whole run so far: the first callback comes after one tick, and
        # "0 ticks/s" there would say the run is stuck when it has only begun.
        if p.wall_time < 0.2:
            return "- ticks/s"
        return f"{(p.tick + 1) / p.wall_time:.0f} ticks/s"

    def distances(self, p: Progress) -> str:
        return " ".join(f"{i} {d:.2f} m" for i, d in zip(self.ids, p.distances, strict=False))

    def __call__(self, p: Progress) -> None:
        if self.quiet:
            return
        if not self.terminal:
            self._plain(self.line(p), force=not self._running)
            self._running = True
            return
        self._ensure_rich(self.label or "run")
        assert self._rich is not None
        if not self._running:
            self._running = True
            self._rich.reset(self._task, total=self.max_time)
        desc = f"{self.label}t {p.sim_time:.1f}/{self.max_time:g} s"
        info = f"{self.rate(p)}  goal: {self.distances(p)}"
        # Cut what does not fit at the end of the line: rich would squeeze the bar and
        # the times into ellipses instead. The other columns take about 48 + len(desc).
        room = max(0, self._console.width - 48 - len(desc))
        self._rich.update(self._task, completed=min(p.sim_time, self.max_time),
                          description=desc, info=info[:room])

    def done(self) -> None:
        if self._rich is not None:
            self._rich.stop()
            self._rich = None


class CountProgress:
    """``n`` of ``total`` items done, with a bar and an ETA; a context manager."""

    def __init__(self, total: int, what: str, *, quiet: bool = False,
                 stream: TextIO | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.total = total
        self.what = what
        self.quiet = quiet
        self.done_count = 0
        self._clock = clock
        self._t0 = clock()
        self._last_plain = -float("inf")
        self._console = _console(stream)
        self.terminal = self._console.is_terminal and not quiet
        self._rich: RichProgress | None = None
        self._task: Any = None

    def __enter__(self) -> CountProgress:
        if self.terminal:
            self._rich = RichProgress(
                SpinnerColumn(),
                TextColumn("{task.description}", table_column=_fixed()),
                BarColumn(bar_width=24, table_column=_fixed(24)),
                MofNCompleteColumn(table_column=_fixed()),
                TaskProgressColumn(table_column=_fixed()),
                TimeElapsedColumn(table_column=_fixed(7)),
                TextColumn("ETA", table_column=_fixed()),
                TimeRemainingColumn(table_column=_fixed(7)),
                console=self._console,
            )
            self._rich.start()
            self._task = self._rich.add_task(self.what, total=self.total)
        elif not self.quiet:
            self._plain(force=True)
        return self

    def _plain(self, force: bool = False) -> None:
        now = self._clock()
        if not force and now - self._last_plain < PLAIN_EVERY and self.done_count < self.total:
            return
        self._last_plain = now
        elapsed = now - self._t0
        eta = None
        if self.done_count:
            eta = (self.total - self.done_count) * elapsed / self.done_count
        share = 100.0 * self.done_count / max(self.total, 1)
        print(f"{self.what}: {self.done_count}/{self.total} ({share:.0f}%)  "
              f"elapsed {clock_text(elapsed)}  ETA {clock_text(eta)}",
              file=self._console.file, flush=True)

    def advance(self, n: int = 1) -> None:
        self.done_count += n
        if self.quiet:
            return
        if self._rich is not None:
            self._rich.update(self._task, advance=n)
        else:
            self._plain()

    def __exit__(self, *exc: object) -> None:
        if self._rich is not None:
            self._rich.stop()
            self._rich = None

"""SIGINT and SIGTERM end a run promptly, even one stuck inside a long tick.

The world loop reads a stop flag between ticks (and the lockstep wait for acts
reads it every :data:`POLL` seconds), so a signal normally ends the run at the
next tick with the reason ``interrupted`` and a full summary. A tick that does
not return (a controller that never answers in-process, physics that runs
long) never reads the flag; so, in escalating steps after the first signal:

1. at once: the flag is set (``is_set()`` becomes true);
2. after ``grace`` seconds, if the loop has not read the flag since the
   signal, ``KeyboardInterrupt`` is raised in the main thread (a real signal
   sent to it, so a blocking sleep or lock wait is cut short too);
   ``Simulation.run`` turns that into the reason ``interrupted``;
3. after ``deadline`` seconds, if the process is still inside the
   :class:`StopOnSignal` block, it prints one line and leaves with
   ``os._exit(130)`` after calling ``before_exit`` (the launcher kills its
   agents there). A second signal jumps to step 2 at once.

Signal handlers only run in the main thread: use this from the main thread.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from types import FrameType
from typing import Any

#: Seconds between a signal and the KeyboardInterrupt, if the loop has not
#: noticed the flag by then: ten lockstep polls, far longer than a normal tick.
GRACE = 0.5
#: Seconds between a signal and the hard exit: inside the 2 s a user (and the
#: issue) allows for Ctrl-C, with room for the agents' and the record's cleanup.
DEADLINE = 1.8
#: Seconds between two reads of the stop flag in a blocking wait.
POLL = 0.05


class StopOnSignal:
    """A context manager: SIGINT/SIGTERM stop the run inside it (see the module doc)."""

    def __init__(self, prog: str, grace: float = GRACE, deadline: float = DEADLINE,
                 before_exit: Callable[[], None] | None = None) -> None:
        self.prog = prog
        self.grace = grace
        self.deadline = deadline
        self.before_exit = before_exit
        self._event = threading.Event()
        self._noticed = False
        self._raised = False
        self._inside = False
        self._signalled_at: float | None = None
        self._old: dict[int, Any] = {}
        self._timers: list[threading.Timer] = []
        self._main = threading.main_thread().ident

    # -- the flag the loop reads ---------------------------------------------
    def is_set(self) -> bool:
        if self._event.is_set():
            self._noticed = True
            return True
        return False

    def set(self) -> None:
        self._event.set()

    # -- signals ------------------------------------------------------------
    def _handler(self, signum: int, frame: FrameType | None) -> None:
        if self._escalate_now:
            self._escalate_now = False
            if not self._raised:
                self._raised = True
                raise KeyboardInterrupt
            return
        if self._event.is_set():
            # A second signal: do not wait for the grace period.
            self._interrupt()
            return
        self._signalled_at = time.monotonic()
        self._event.set()
        for delay, action in ((self.grace, self._interrupt_if_stuck),
                              (self.deadline, self._hard_exit)):
            t = threading.Timer(delay, action)
            t.daemon = True
            t.start()
            self._timers.append(t)

    _escalate_now = False

    def _interrupt_if_stuck(self) -> None:
        if not self._noticed:
            self._interrupt()

    def _interrupt(self) -> None:
        if self._raised or not self._inside or self._main is None:
            return
        self._escalate_now = True
        signal.pthread_kill(self._main, signal.SIGINT)

    def _hard_exit(self) -> None:
        if not self._inside:
            return
        print(f"{self.prog}: interrupted; a tick or the cleanup did not end within "
              f"{self.deadline:g} s, exiting now", file=sys.stderr, flush=True)
        if self.before_exit is not None:
            try:
                self.before_exit()
            except Exception as exc:  # leaving is what matters now
                print(f"{self.prog}: {exc}", file=sys.stderr, flush=True)
        os._exit(130)

    def leave_if_stopped(self, status: int) -> int:
        """Return ``status``; but after a signal, flush and leave at once with it.

        The run and its cleanup are over by then; what is left is the
        interpreter's teardown, which with Zenoh's runtime takes seconds on a
        loaded machine, more than a user pressing Ctrl-C should wait."""
        if self._event.is_set():
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(status)
        return status

    def install(self) -> StopOnSignal:
        """Install the handlers for the rest of the process (a command's ``main``)."""
        self._inside = True
        for s in (signal.SIGINT, signal.SIGTERM):
            self._old[s] = signal.signal(s, self._handler)
        return self

    def __enter__(self) -> StopOnSignal:
        return self.install()

    def __exit__(self, *exc: object) -> None:
        self._inside = False
        for t in self._timers:
            t.cancel()
        for s, h in self._old.items():
            signal.signal(s, h)

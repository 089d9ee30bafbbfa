"""SIGTERM and Ctrl-C during a file write unwind it, so that no temporary file is left behind.

SIGTERM's default action ends a process at once, skipping every ``finally``. While an
:class:`InterruptGuard` is started, SIGTERM (and SIGINT, under its default or Python's handler)
raises instead, so the writer's ``finally`` removes its temporary files; when the guard stops, the
previous handlers come back and a SIGTERM is sent again, so the process still ends by that signal.
A handler the program installed itself is left alone. Signals can only be handled in the main
thread; elsewhere the guard does nothing.
"""
from __future__ import annotations

import contextlib
import os
import signal
import threading
from types import FrameType
from typing import Any, Iterator


class Terminated(BaseException):
    """A guarded write was stopped by a signal whose default action ends the process."""

    def __init__(self, signum: int):
        super().__init__(f"stopped by {signal.Signals(signum).name}")
        self.signum = signum


class InterruptGuard:
    """Turns SIGTERM and SIGINT into exceptions between :meth:`start` and :meth:`stop`."""

    def __init__(self) -> None:
        self.previous: dict[int, Any] = {}
        self.deferring = False
        self.raised: BaseException | None = None
        self.pending: int | None = None

    def start(self) -> None:
        """Install the handlers (main thread only) where the default or Python's own is in place."""
        if threading.current_thread() is not threading.main_thread():
            return
        for signum, defaults in ((signal.SIGTERM, (signal.SIG_DFL,)),
                                 (signal.SIGINT, (signal.SIG_DFL, signal.default_int_handler))):
            current = signal.getsignal(signum)
            if any(current is d for d in defaults):
                self.previous[signum] = current
                signal.signal(signum, self._handle)

    def _handle(self, signum: int, _frame: FrameType | None) -> None:
        if self.deferring or self.raised is not None:
            self.pending = self.pending or signum
            return
        self._raise(signum)

    def _raise(self, signum: int) -> None:
        python_handler = self.previous.get(signum) is signal.default_int_handler
        self.raised = KeyboardInterrupt() if python_handler else Terminated(signum)
        raise self.raised

    @contextlib.contextmanager
    def deferred(self) -> Iterator[None]:
        """Hold signals over a short step that must not stop half-way (renaming a set of files)."""
        self.deferring = True
        try:
            yield
        finally:
            self.deferring = False
        if self.pending is not None and self.raised is None:
            signum, self.pending = self.pending, None
            self._raise(signum)

    def stop(self) -> None:
        """Restore the previous handlers, then end the process by the signal that stopped the write
        (a KeyboardInterrupt just goes on); a signal held and not yet raised is sent again."""
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)
        self.previous.clear()
        raised, pending = self.raised, self.pending
        self.raised = self.pending = None
        if isinstance(raised, Terminated):
            os.kill(os.getpid(), raised.signum)
        elif raised is None and pending is not None:
            os.kill(os.getpid(), pending)

"""The clock of one scenario's solve: seconds per stage, progress reports and the time limit.

The time limit covers the whole case. The solver gets what is left of it as its own wall-clock
limit; a stage in Python that overruns it is interrupted, in the main thread, by an alarm set a
margin past the deadline (:meth:`StageClock.limit_alarm`), which raises :class:`TimeLimitReached`.
"""
from __future__ import annotations

import contextlib
import signal
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

from modelgen.errors import ModelgenError

StageCallback = Callable[[str, str, float], None]
ALWAYS_RUN = ("load", "checks")   # the point a solver returned at its limit is still checked
T = TypeVar("T")


class TimeLimitReached(ModelgenError):
    """The case's time limit passed during a stage run in Python."""


class StageClock:
    """Seconds per stage and the deadline of one case; ``report(stage, message, seconds)`` hears each stage."""

    def __init__(self, time_limit: float | None, report: StageCallback, margin: float):
        self.time_limit, self.report, self.margin = time_limit, report, margin
        self.start = time.perf_counter()
        self.deadline = None if time_limit is None else self.start + time_limit
        self.stage = "load"
        self.times: dict[str, float] = {}
        self._alarm = False

    def remaining(self) -> float | None:
        """Seconds left before the deadline (negative once past it); None without a limit."""
        return None if self.deadline is None else self.deadline - time.perf_counter()

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def past_deadline(self) -> bool:
        left = self.remaining()
        return left is not None and left <= 0

    def check_time(self, stage: str) -> None:
        """Stop before ``stage`` when the limit has passed."""
        self.stage = stage
        if self.past_deadline():
            raise TimeLimitReached(f"the time limit of {self.time_limit:g} s was reached before the {stage} stage")

    def add_time(self, stage: str, seconds: float) -> None:
        self.times[stage] = self.times.get(stage, 0.0) + seconds

    def timed(self, stage: str, work: Callable[[], T], message: Callable[[T], str]) -> T:
        """Run one stage, record its time and report it; stages other than ``ALWAYS_RUN`` first check the limit."""
        if stage in ALWAYS_RUN:
            self.stage = stage
        else:
            self.check_time(stage)
        start = time.perf_counter()
        value = work()
        seconds = time.perf_counter() - start
        self.add_time(stage, seconds)
        self.report(stage, message(value), seconds)
        return value

    @contextlib.contextmanager
    def limit_alarm(self) -> Iterator[None]:
        """In the main thread, interrupt a Python stage that runs past the limit (see :meth:`arm`)."""
        if self.deadline is None or threading.current_thread() is not threading.main_thread():
            yield
            return

        def overrun(*_: Any) -> None:
            raise TimeLimitReached(f"the time limit of {self.time_limit:g} s was reached during the {self.stage} stage")

        previous = signal.signal(signal.SIGALRM, overrun)
        self._alarm = True
        self.arm()
        try:
            yield
        finally:
            self._alarm = False
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, previous)

    def arm(self, extra: float = 0.0) -> None:
        """Set the alarm ``margin + extra`` seconds past the deadline.

        While the solver runs, ``extra`` is its grace: it stops by itself at the deadline and may
        still be writing its ``.sol``.
        """
        if self._alarm:
            signal.setitimer(signal.ITIMER_REAL, max(self.remaining(), 0.0) + self.margin + extra)

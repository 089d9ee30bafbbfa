"""What ``modelgen solve`` prints as it runs: one numbered line per stage, and the solver's progress during a solve.

The progress (iteration, objective, primal and dual infeasibility, seconds since the solve
began) comes from Ipopt's iteration lines in the live log (:mod:`modelgen.ipopt_log`). On a
terminal it is one line rewritten in place with a carriage return, which the next stage line
replaces; anywhere else (a file, a pipe) it is a plain line every ``interval`` seconds, so that
logs get no carriage returns.
"""
from __future__ import annotations

import os
import shutil
import sys
import threading
import time
from typing import TextIO

from modelgen.ipopt_log import Iteration, IterationStream

PROGRESS_INTERVAL_S = 5.0  # seconds between progress lines off a terminal
REDRAW_S = 0.1  # seconds between rewrites of the progress line on a terminal


class SolveConsole:
    """Stage lines and solver progress on one output stream (``on_stage`` and ``on_iteration`` callbacks).

    The solver's log is read in a thread of its own, so the two callbacks share a lock.
    """

    def __init__(self, stream: TextIO | None = None, interval: float = PROGRESS_INTERVAL_S,
                 interactive: bool | None = None):
        self.stream = stream or sys.stdout
        self.interval = interval
        self.interactive = _is_terminal(self.stream) if interactive is None else interactive
        self.count = 0
        self.since = self.shown = time.perf_counter()
        self.drawn = 0  # characters of the progress line now on the terminal
        self.lock = threading.Lock()

    def stage(self, stage: str, message: str, seconds: float) -> None:
        """Print ``[n] stage message (seconds)``, over the progress line if one is shown."""
        with self.lock:
            self.count += 1
            self._erase()
            self.stream.write(f"[{self.count}] {stage:<8} {message} ({seconds:.3f} s)\n")
            self.stream.flush()
            self.since = self.shown = time.perf_counter()

    def iteration(self, iteration: Iteration) -> None:
        """Show one iteration: redrawn in place on a terminal, a line every ``interval`` seconds elsewhere."""
        now = time.perf_counter()
        with self.lock:
            due = REDRAW_S if self.interactive else self.interval
            if now - self.shown < due and not (self.interactive and not self.drawn):
                return
            text = progress_text(iteration, now - self.since)
            if self.interactive:
                text = text[:_columns(self.stream) - 1]
                self.stream.write("\r" + text.ljust(self.drawn))
                self.drawn = len(text)
            else:
                self.stream.write(text + "\n")
            self.stream.flush()
            self.shown = now

    def close(self) -> None:
        """Wipe the progress line, so that whatever is printed next (an error, Ctrl-C) starts a clean line."""
        with self.lock:
            self._erase()
            self.stream.flush()

    def solver_log(self, echo: TextIO | None = None) -> IterationStream:
        """The stream to give the solver's log to: it reports each iteration here."""
        return IterationStream(self.iteration, echo)

    def _erase(self) -> None:
        if self.drawn:
            self.stream.write("\r" + " " * self.drawn + "\r")
            self.drawn = 0


def progress_text(iteration: Iteration, elapsed: float) -> str:
    """``  iteration 12  objective 8.76035e+03  inf_pr 3.60e-06  inf_du 1.52e+00  3.4 s`` (Ipopt's column
    names; ``12r`` in the restoration phase), short enough for an 80-column terminal."""
    number = f"{iteration.number}{'r' if iteration.restoration else ''}"
    return (f"  iteration {number}  objective {iteration.objective:.5e}  inf_pr {iteration.primal_infeasibility:.2e}"
            f"  inf_du {iteration.dual_infeasibility:.2e}  {elapsed:.1f} s")


def _is_terminal(stream: TextIO) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def _columns(stream: TextIO) -> int:
    """The terminal's width: a progress line longer than that would wrap, and the carriage return would not clear it."""
    try:
        columns = os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, ValueError, OSError):
        columns = 0
    return columns or shutil.get_terminal_size().columns

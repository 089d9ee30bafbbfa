"""Ipopt's iteration lines in a solver's live log: what one says, and a stream that reports each one.

Ipopt prints one line per iteration under a header that it repeats every ten iterations::

    iter    objective    inf_pr   inf_du lg(mu)  ||d||  lg(rg) alpha_du alpha_pr  ls
      12r 8.7603803e+03 3.60e-06 1.52e+00  -4.2 1.05e+00  -4.5 1.00e+00 8.32e-01H  1

(``r`` marks the restoration phase, the letter after ``alpha_pr`` the kind of step). An
:class:`IterationStream` is a text stream to give :func:`modelgen.runner.run_solver` as its ``log``:
it hands every iteration line, parsed, to a callback as the solver prints it.
"""
from __future__ import annotations

import io
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import TextIO

_REAL = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_ITERATION_LINE = re.compile(rf"^\s*(\d+)(r?)\s+({_REAL})\s+({_REAL})\s+({_REAL})\s+({_REAL})\s+({_REAL})\s+(?:{_REAL}|-)"
                             rf"\s+({_REAL})\s+({_REAL})[a-zA-Z]?\s+\d+(?:\s.*)?$")


@dataclass(frozen=True)
class Iteration:
    """One of Ipopt's iteration lines: the iteration number, whether it is in the restoration phase,
    the objective, the primal and dual infeasibilities, log10 of the barrier parameter, the step's
    size, and the dual and primal step lengths."""

    number: int
    restoration: bool
    objective: float
    primal_infeasibility: float
    dual_infeasibility: float
    log_barrier: float
    step: float
    dual_step_length: float
    primal_step_length: float


def parse_iteration(line: str) -> Iteration | None:
    """The iteration a line of Ipopt's log reports, or None when it is not an iteration line."""
    found = _ITERATION_LINE.match(line)
    if found is None:
        return None
    number, restoration, *reals = found.groups()
    return Iteration(int(number), restoration == "r", *(float(value) for value in reals))


class IterationStream(io.TextIOBase):
    """A text stream that calls ``on_iteration`` with each Ipopt iteration line written to it, and
    passes everything on to ``echo`` when given (so that the log can still be shown)."""

    def __init__(self, on_iteration: Callable[[Iteration], None], echo: TextIO | None = None):
        super().__init__()
        self.on_iteration, self.echo = on_iteration, echo
        self._pending = ""

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        if self.echo is not None:
            self.echo.write(text)
        *complete, self._pending = (self._pending + text).split("\n")
        for line in complete:
            iteration = parse_iteration(line)
            if iteration is not None:
                self.on_iteration(iteration)
        return len(text)

    def flush(self) -> None:
        if self.echo is not None:
            self.echo.flush()

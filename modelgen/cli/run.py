"""``modelgen run FILE.nl``: solve an ``.nl`` file from anywhere with an AMPL solver and summarise the result."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from modelgen.errors import ModelgenError, NLFormatError, SolverNotFoundError, SolverOptionError
from modelgen.solvers import Result, parse_options, solve_nl

EPILOG = """\
The solver writes FILE.sol beside FILE.nl. The exit status is 0 when a .sol was read, whatever the
solver's verdict (see "status"), 1 when the run failed and 2 for bad input.
With --json, stdout holds one JSON object (keys status, solve_result_num, message, objective,
iterations, solve_time_s, ...); the solver's log goes to stderr. The objective is evaluated by
modelgen's own .nl evaluator at the point the solver returned.
"""

INPUT_ERRORS = (NLFormatError, SolverNotFoundError, SolverOptionError)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``run`` sub-command."""
    parser = subparsers.add_parser("run", help="solve an .nl file with an AMPL solver",
                                   description="Solve an .nl file with an AMPL solver and summarise the result.",
                                   epilog=EPILOG,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("nl", metavar="FILE.nl", type=Path, help="the problem, in AMPL's .nl format (text or binary)")
    parser.add_argument("--solver", metavar="NAME_OR_PATH",
                        help="AMPL solver to run (default: $MODELGEN_SOLVER, else solver_bin/bin/ipopt, else ipopt on PATH)")
    parser.add_argument("--timeout", metavar="S", type=float, help="wall-clock limit in seconds")
    parser.add_argument("--option", "-O", metavar="KEY=VALUE", action="append", default=[],
                        help="solver option, passed on as key=value (repeat for several)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")
    parser.add_argument("--quiet", "-q", action="store_true", help="do not echo the solver's log")
    parser.set_defaults(func=run_command)


def run_command(args: argparse.Namespace) -> int:
    """Run the solver on the file and print the summary (or JSON); returns the exit status."""
    log = None if args.quiet else (sys.stderr if args.json else sys.stdout)
    try:
        options = parse_options(args.option)
        result = solve_nl(args.nl, args.solver, options, args.timeout, log)
    except ModelgenError as exc:
        return _report_error(exc, args.json, 2 if isinstance(exc, INPUT_ERRORS) else 1)
    print(result.to_json() if args.json else format_summary(result))
    return 0


def _report_error(exc: ModelgenError, as_json: bool, code: int) -> int:
    if as_json:
        print(json.dumps({"status": "error", "solve_result_num": None, "message": str(exc), "objective": None,
                          "iterations": None, "solve_time_s": None, "error": type(exc).__name__}))
    else:
        print(f"modelgen: {exc}", file=sys.stderr)
    return code


def _seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f} s"


def format_summary(result: Result) -> str:
    """A few aligned lines: status, code, message, objective, iterations and times."""
    objective = "-" if result.objective is None else f"{result.objective:.12g}"
    times = ", ".join(f"{k} {_seconds(v)}" for k, v in result.times.items() if v is not None)
    rows = [
        ("status", f"{result.status.word} (solve_result_num {result.solve_result_num})"),
        ("message", result.message.replace("\n", " / ") or "-"),
        ("objective", objective),
        ("iterations", "-" if result.iterations is None else str(result.iterations)),
        ("solver time", _seconds(result.solver_time_s) + (" (from its log)" if result.solver_time_s is not None else "")),
        ("wall times", times),
        ("timed out", "yes" if result.timed_out else "no"),
    ]
    return "\n".join(f"{name:<12} {value}" for name, value in rows)

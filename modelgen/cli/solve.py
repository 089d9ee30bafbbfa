"""``modelgen solve SCENARIO``: build, write, solve, read, check and plot one trajectory scenario.

Writes into ``--out DIR``: the commented ``.nl`` with ``.row``/``.col``, the ``.sol``, the solver
log, the PNG figures and ``results.json``; prints one line per stage and, during a solve, the
solver's progress (:mod:`modelgen.cli.progress`). The work is
:func:`modelgen.trajectory.solve_scenario`; this module parses and prints.
"""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from modelgen import solvers
from modelgen.report.figures import ScenarioFigures
from modelgen.runner import STOP_GRACE_S
from modelgen.trajectory import problem, scenario
from modelgen.trajectory.nodes import NODE_FAMILIES
from modelgen.trajectory.pipeline import PLANNERS, SolveOptions, solve_scenario

from .progress import PROGRESS_INTERVAL_S, SolveConsole


def register(subparsers: Any) -> None:
    """Add the ``solve`` sub-command."""
    p = subparsers.add_parser("solve", help="solve a trajectory scenario (bundled name or file)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", help=f"a bundled scenario ({', '.join(scenario.bundled_names())}) or a .toml/.json file")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: results/<scenario>)")
    p.add_argument("--elements", type=int, help="elements per trajectory")
    p.add_argument("--nodes", type=int, help="collocation nodes per element")
    p.add_argument("--eval-points", type=int, help="uniform evaluation points per trajectory")
    p.add_argument("--family", choices=NODE_FAMILIES, help="node family (Chebyshev or Legendre Gauss-Lobatto)")
    p.add_argument("--eval-states", choices=scenario.EVAL_STATES,
                   help="evaluation-point positions as variables of their own (explicit) or substituted")
    p.add_argument("--init", choices=scenario.INITIAL_METHODS, help="initial guess (default: the scenario's)")
    p.add_argument("--planner", choices=PLANNERS, default="coupled",
                   help="coupled: one NLP for all vehicles; prioritized: each vehicle in turn avoids those before it")
    p.add_argument("--avoidance", choices=scenario.AVOIDANCE_MODES,
                   help="interval pairs in rounds, certified (default), or all of them (the paper's)")
    p.add_argument("--refine", action=argparse.BooleanOptionalAction, default=None,
                   help="add evaluation points where the flown polynomials come too close (default: on)")
    p.add_argument("--paper", action="store_true",
                   help="the paper's setting: all interval pairs, uniform evaluation points, no refinement, "
                        "substituted states")
    p.add_argument("--prune", action=argparse.BooleanOptionalAction, default=None,
                   help="drop interval pairs that can never overlap in time")
    p.add_argument("--dual-time-bound", type=float, help="bound |y_t| on pair duals (0: none)")
    p.add_argument("--solver", help="AMPL solver name or path (default: the scenario's, else solver_bin/bin/ipopt)")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE", help="solver option (repeatable)")
    p.add_argument("--timeout", type=float, help="wall-clock limit of the whole case, seconds")
    p.add_argument("--stop-grace", type=float, default=STOP_GRACE_S,
                   help=f"seconds a stopped solver gets to write its .sol (default {STOP_GRACE_S:g})")
    p.add_argument("--binary", action="store_true", help="write a binary .nl (no comments then)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures and animation.html")
    p.add_argument("--gif", action="store_true", help="also write the animation as animation.gif")
    p.add_argument("--log", action="store_true", help="stream the solver's log (instead of its progress line)")
    p.add_argument("--progress-interval", type=float, default=PROGRESS_INTERVAL_S, metavar="SECONDS",
                   help="seconds between the solver's progress lines when the output is not a terminal "
                        f"(default {PROGRESS_INTERVAL_S:g}; on a terminal the line is updated in place)")
    p.add_argument("--json", action="store_true", help="print results.json to stdout at the end")
    p.set_defaults(func=run_command)


def configure(args: argparse.Namespace) -> scenario.Scenario:
    """The scenario with the command line's overrides applied."""
    sc = scenario.load(args.scenario)
    sc = problem.with_discretisation(sc, args.elements, args.nodes, args.eval_points, args.family)
    if args.eval_states:
        sc = replace(sc, discretisation=replace(sc.discretisation, eval_states=args.eval_states))
    if args.init:
        sc = replace(sc, initial=args.init)
    if sc.separation and (args.prune is not None or args.dual_time_bound is not None):
        sep = sc.separation
        sc = replace(sc, separation=replace(
            sep, prune=sep.prune if args.prune is None else args.prune,
            dual_time_bound=sep.dual_time_bound if args.dual_time_bound is None else args.dual_time_bound))
    return sc


def options_from(args: argparse.Namespace, out: Path, console: SolveConsole | None = None) -> SolveOptions:
    """The SolveOptions that the command line asks for; the solver's log goes to stdout with ``--log``,
    else to ``console``'s progress line when there is one."""
    solver_log = sys.stdout if args.log else (console.solver_log() if console else None)
    return SolveOptions(solver=args.solver, solver_options=solvers.parse_options(args.option),
                        time_limit=args.timeout, stop_grace=args.stop_grace, out_dir=out,
                        figures=None if args.no_plots else ScenarioFigures(gif=args.gif), binary=args.binary, comments=not args.binary,
                        log=solver_log,
                        avoidance=args.avoidance, refine=args.refine, paper=args.paper, planner=args.planner)


def stage_printer() -> Callable[[str, str, float], None]:
    """An ``on_stage`` that prints ``[n] stage message (seconds)``, numbering the lines."""
    return SolveConsole().stage


def run_command(args: argparse.Namespace) -> int:
    """Run the pipeline; exit 0 when the solver reports a solution, 1 otherwise."""
    sc = configure(args)
    out = args.out or Path("results") / sc.name
    console = SolveConsole(sys.stdout, args.progress_interval)
    try:
        outcome = solve_scenario(sc, options_from(args, out, console), console.stage)
    finally:
        console.close()
    print(f"results: {outcome.files['results']} (total {outcome.wall_time_s:.2f} s)", flush=True)
    if args.json:
        print(json.dumps(outcome.to_json(), indent=2))
    return 0 if outcome.status in ("solved", "solved_doubtful") else 1

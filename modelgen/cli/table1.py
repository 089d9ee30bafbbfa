"""``modelgen table1 [--out DIR]``: reproduce the paper's Table I and Fig. 3 in one command.

Solves the three Table I cases and the Fig. 3 scenario with :func:`modelgen.trajectory.solve_scenario`
twice: in the paper's setting (which the speed-up compares) and in the default one (rounds,
certificates, refinement), one progress line per stage. Writes into DIR a subfolder per case
(commented ``.nl`` with ``.row``/``.col``, ``.sol``, log, PNG figures, the case's ``results.json``;
the default setting's files in ``default/`` beneath it), ``results.json`` with every case, and
``report.md`` / ``report.html``; prints the table. Exits 0 when every case ends ``solved`` in both settings.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import solvers
from ..report import table1
from ..report.figures import ScenarioFigures
from ..runner import STOP_GRACE_S
from ..trajectory.pipeline import SolveOptions, solve_scenario
from .solve import stage_printer


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("table1", help="reproduce the paper's Table I and Fig. 3", description=__doc__,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("results/table1"), help="output folder (default results/table1)")
    parser.add_argument("--solver", help="AMPL solver name or path (default solver_bin/bin/ipopt)")
    parser.add_argument("--option", action="append", default=[], metavar="KEY=VALUE", help="solver option (repeatable)")
    parser.add_argument("--cases", nargs="+", choices=[c.scenario for c in table1.CASES], help="only these cases")
    parser.add_argument("--timeout", type=float, help="wall-clock limit per case, seconds")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    parser.set_defaults(func=run_command)


def run_command(args: argparse.Namespace) -> int:
    cases = [c for c in table1.CASES if not args.cases or c.scenario in args.cases]
    args.out.mkdir(parents=True, exist_ok=True)
    options = solvers.parse_options(args.option)
    entries = []
    for number, case in enumerate(cases, start=1):
        print(f"== case {number}/{len(cases)}: {case.label} ({case.scenario})", flush=True)
        common = {"solver": args.solver, "solver_options": options, "time_limit": args.timeout,
                  "stop_grace": STOP_GRACE_S, "figures": None if args.no_plots else ScenarioFigures()}
        paper = solve_scenario(case.scenario, SolveOptions(out_dir=args.out / case.scenario, paper=True, **common),
                               stage_printer())
        default = solve_scenario(case.scenario, SolveOptions(out_dir=args.out / case.scenario / "default", **common),
                                 stage_printer())
        entries.append(table1.case_entry(case, paper.to_json(), default.to_json()))
    solver = str(solvers.find_solver(args.solver))
    summary = {"cases": entries, "machine": table1.machine(), "solver": f"{solver} ({table1.solver_version(solver)})",
               "paper_machine": table1.PAPER_MACHINE}
    paths = table1.write_report(summary, args.out)
    print()
    sys.stdout.write(table1.terminal_table(summary))
    print(f"\nwrote {paths['results']}, {paths['markdown']}, {paths['html']}")
    return 0 if all(e["status"] == "solved" and e["default"]["status"] == "solved" for e in entries) else 1

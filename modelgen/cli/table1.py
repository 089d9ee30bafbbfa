"""``modelgen table1 [--out DIR]``: reproduce the paper's Table I and Fig. 3 in one command.

Builds, writes, solves and checks the three Table I cases and the Fig. 3 scenario with
``modelgen solve``'s pipeline, one progress line per stage; writes into DIR a subfolder per case
(commented ``.nl`` with ``.row``/``.col``, ``.sol``, log, PNG figures, the case's ``results.json``),
``results.json`` with every case, and ``report.md`` / ``report.html``; prints the table.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import solvers
from ..report import table1
from . import solve


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("table1", help="reproduce the paper's Table I and Fig. 3", description=__doc__,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("results/table1"), help="output folder (default results/table1)")
    parser.add_argument("--solver", help="AMPL solver name or path (default solver_bin/bin/ipopt)")
    parser.add_argument("--option", action="append", default=[], metavar="KEY=VALUE", help="solver option (repeatable)")
    parser.add_argument("--cases", nargs="+", choices=[c.scenario for c in table1.CASES], help="only these cases")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    parser.set_defaults(func=run_command)


def _solve_args(scenario: str, out: Path, args: argparse.Namespace) -> argparse.Namespace:
    """The arguments ``modelgen solve`` would get for one case."""
    parser = argparse.ArgumentParser()
    solve.register(parser.add_subparsers())
    argv = ["solve", scenario, "--out", str(out)] + [a for o in args.option for a in ("--option", o)]
    if args.solver:
        argv += ["--solver", args.solver]
    if args.no_plots:
        argv.append("--no-plots")
    return parser.parse_args(argv)


def run_command(args: argparse.Namespace) -> int:
    cases = [c for c in table1.CASES if not args.cases or c.scenario in args.cases]
    args.out.mkdir(parents=True, exist_ok=True)
    entries = []
    for number, case in enumerate(cases, start=1):
        print(f"== case {number}/{len(cases)}: {case.label} ({case.scenario})", flush=True)
        results = solve.run_pipeline(_solve_args(case.scenario, args.out / case.scenario, args))
        entries.append(table1.case_entry(case, results))
    solver = str(solvers.find_solver(args.solver))
    summary = {"cases": entries, "machine": table1.machine(), "solver": f"{solver} ({table1.solver_version(solver)})",
               "paper_machine": table1.PAPER_MACHINE}
    paths = table1.write_report(summary, args.out)
    print()
    sys.stdout.write(table1.terminal_table(summary))
    print(f"\nwrote {paths['results']}, {paths['markdown']}, {paths['html']}")
    return 0 if all(e["status"] == "solved" for e in entries) else 1

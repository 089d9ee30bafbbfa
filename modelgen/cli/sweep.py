"""``modelgen sweep SPEC --out DIR``: many scenarios solved on a Dask cluster, resumable.

SPEC is a folder of scenario files, or a sweep file (TOML) with a ``[generator]`` table or a
``base`` scenario and a ``[grid]`` (``modelgen/scenarios/README.md``, "Sweep files"). Every case
that ends is appended to ``DIR/sweep.jsonl`` at once; running the same command again solves only
the cases that are new or changed. At the end ``DIR/sweep.json`` and ``DIR/report.html`` hold the
summary, printed here too. The work is :func:`modelgen.sweep.run_sweep`.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from modelgen import solvers
from modelgen.runner import STOP_GRACE_S


def register(subparsers: Any) -> None:
    """Add the ``sweep`` sub-command."""
    p = subparsers.add_parser("sweep", help="solve many scenarios on a Dask cluster (folder or sweep file)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", type=Path, help="a folder of scenario files, or a sweep file (.toml)")
    p.add_argument("--out", type=Path, required=True, help="output folder (re-use it to resume)")
    p.add_argument("--workers", type=int, help="worker processes of the local cluster (default: the cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--timeout", type=float, help="wall-clock limit per case, seconds")
    p.add_argument("--retries", type=int, default=2, help="attempts after a failure or a dead worker (default 2)")
    p.add_argument("--keep-files", action="store_true", help="keep plots and a commented .nl for every case")
    p.add_argument("--solver", help="AMPL solver name or path (default: the scenario's, else solver_bin/bin/ipopt)")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE", help="solver option (repeatable)")
    p.add_argument("--stop-grace", type=float, default=STOP_GRACE_S,
                   help=f"seconds a stopped solver gets to write its .sol (default {STOP_GRACE_S:g})")
    p.add_argument("--no-progress", action="store_true", help="no progress line")
    p.add_argument("--dashboard", action="store_true",
                   help="serve the local cluster's Dask dashboard (on 127.0.0.1; off by default)")
    p.set_defaults(func=run_command)


def run_command(args: argparse.Namespace) -> int:
    """Run the sweep and print its summary; exit 0 when every case was solved, 1 otherwise, 130 on Ctrl-C."""
    from modelgen.cli import ctrl_c_after_imports

    with ctrl_c_after_imports():
        from modelgen.report.sweep import summary_table
        from modelgen.sweep import JOURNAL, SOLVED, run_sweep

    try:
        summary = run_sweep(args.spec, args.out, workers=args.workers, scheduler=args.scheduler,
                            timeout=args.timeout, retries=args.retries, keep_files=args.keep_files,
                            progress=not args.no_progress, solver=args.solver,
                            solver_options=solvers.parse_options(args.option), stop_grace=args.stop_grace,
                            dashboard=args.dashboard)
    except KeyboardInterrupt:
        print(f"\nmodelgen: interrupted; the cases done are in {args.out / JOURNAL}, run again to resume",
              file=sys.stderr)
        return 130
    print(summary_table(summary))
    print(f"summary: {summary.files['summary']}, report: {summary.files['report']}")
    return 0 if all(case["status"] in SOLVED for case in summary.cases) else 1

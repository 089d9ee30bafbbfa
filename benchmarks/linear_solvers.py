"""The bundled driver's two linear solvers, ``ldlt`` and MUMPS, on the same .nl files, interleaved.

The files: the Table I cases, rings and crossing traffic with every interval pair (the paper's
setting: ``mode = "all"``, uniform evaluation points, substituted states; ``--eval-states explicit``
for explicit ones), each written once from its initial guess as the pipeline's first solve sees it,
and the corpus' files (``--corpus``). Each file is solved ``--repeat`` times per linear solver,
alternating which goes first, under ``--timeout`` seconds per solve; MUMPS runs with
``mumps_pivot_order=2`` (see ``modelgen/scenarios/README.md``). Per file and solver: the result,
iterations, objective, Ipopt's time (best of the repeats, ``--stats``) and the KKT systems' share of it
(Ipopt's timing statistics); then ldlt / MUMPS time and the relative difference of the objectives.

    python benchmarks/linear_solvers.py [--cases table1 ring_20 crossing_50 ...] [--corpus] [--seed 0]
                                        [--eval-states substitute|explicit] [--timeout 600] [--repeat 1]
                                        [--out DIR] [--smoke]

The last line is ``ldlt / MUMPS Ipopt time (geometric mean, both optimal): trajectories <r>x, corpus <r>x``.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from modelgen import solvers
from modelgen.runner import BUNDLED_SOLVER, log_kkt_seconds
from modelgen.scenarios.generators import build as generate
from modelgen.trajectory import SolveOptions, problem
from modelgen.trajectory.pipeline import Plan, initial_guesses
from modelgen.trajectory.scenario import EVAL_STATES, Scenario, load

REPO = Path(__file__).resolve().parents[1]
CORPUS = REPO / ".." / "shared" / "nl-corpus"
TABLE1 = ["table1_case1", "table1_case2", "table1_case3"]
CASES = ["table1", "ring_20", "ring_50", "crossing_20", "crossing_50"]
SOLVERS = {"ldlt": ["linear_solver=ldlt"], "mumps": ["linear_solver=mumps", "mumps_pivot_order=2"]}
OPTIMAL = 0   # solve_result_num of an optimal solution
SMOKE = {"cases": ["table1_case1", "crossing_4"], "corpus_files": ["hs071.nl", "marine.nl"], "timeout": 60.0}


def parse_arguments() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", nargs="*", default=CASES,
                        help="table1, table1_caseN, ring_N or crossing_N (traffic of --seed)")
    parser.add_argument("--corpus", action="store_true", help="also every .nl file of the corpus")
    parser.add_argument("--seed", type=int, default=0, help="seed of the crossing traffic")
    parser.add_argument("--eval-states", choices=EVAL_STATES, default="substitute",
                        help="evaluation-point states of the trajectory files")
    parser.add_argument("--timeout", type=float, default=600.0, help="wall-clock limit per solve, seconds")
    parser.add_argument("--repeat", type=int, default=1, help="solves per file and linear solver (the best is kept)")
    parser.add_argument("--out", type=Path, metavar="DIR", help="keep the files and logs in DIR")
    parser.add_argument("--smoke", action="store_true",
                        help="Table I case 1, crossing traffic of 4 and two corpus files, once each")
    parser.set_defaults(corpus_files=None)
    known, _ = parser.parse_known_args()
    if known.smoke:
        parser.set_defaults(**SMOKE)
    return parser.parse_args()


def scenarios(names: list[str], seed: int) -> list[Scenario]:
    """The named trajectory cases: ``table1`` stands for its three cases."""
    found = []
    for name in names:
        if name == "table1":
            found += [load(case) for case in TABLE1]
        elif name.startswith("table1_"):
            found.append(load(name))
        elif name.startswith(("ring_", "crossing_")):
            kind, n = name.rsplit("_", 1)
            found.append(generate(kind, n=int(n), **({"seed": seed} if kind == "crossing" else {})))
        else:
            sys.exit(f"unknown case {name!r}: give table1, table1_caseN, ring_N or crossing_N")
    return found


def write_case(scenario: Scenario, eval_states: str, folder: Path) -> Path:
    """The scenario's NLP with every interval pair from its initial guess, as the pipeline's first solve gets it."""
    sc = Plan.of(SolveOptions(paper=True), scenario).scenario
    sc = replace(sc, discretisation=replace(sc.discretisation, eval_states=eval_states))
    prob = problem.build(sc)
    problem.initialise(prob, initial_guesses(sc))
    return solvers.write_for_solve(prob.model, folder / sc.name).nl_path


def solve(nl: Path, options: list[str], timeout: float, folder: Path) -> dict:
    """One solve of ``nl`` in ``folder``: result number, iterations, objective, Ipopt and KKT seconds."""
    folder.mkdir(parents=True, exist_ok=True)
    stats = folder / f"{nl.stem}.stats.json"
    stats.unlink(missing_ok=True)
    command = [str(BUNDLED_SOLVER), str(nl), "-AMPL", "sb=yes", "print_timing_statistics=yes", "max_iter=3000",
               f"max_wall_time={timeout:g}", *options, "-o", str(folder / f"{nl.stem}.sol"), f"--stats={stats}"]
    start = time.perf_counter()
    run = subprocess.run(command, capture_output=True, text=True)
    wall = time.perf_counter() - start
    (folder / f"{nl.stem}.log").write_text(run.stdout + run.stderr)
    if run.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} exited {run.returncode}: {run.stderr[-1000:]}")
    if not stats.exists():   # ended by the driver's watchdog at the wall-clock limit
        return {"result": 402, "iterations": None, "objective": math.nan, "seconds": wall, "kkt": None}
    data = json.loads(stats.read_text())
    return {"result": data["solve_result_num"], "iterations": data["iterations"], "objective": data["objective"],
            "seconds": data["t_solve"], "kkt": log_kkt_seconds(run.stdout)}


def best(runs: list[dict]) -> dict:
    """The fastest optimal run, else the first."""
    optimal = [run for run in runs if run["result"] == OPTIMAL]
    return min(optimal, key=lambda run: run["seconds"]) if optimal else runs[0]


def compare(files: list[Path], args: argparse.Namespace, work: Path) -> list[float]:
    """Solve every file with both linear solvers, print a row per solver; the time ratios where both are optimal."""
    print(f"{'file':22} {'solver':6} {'result':>6} {'iters':>6} {'objective':>17} {'Ipopt s':>9} {'KKT':>6} "
          f"{'ldlt/MUMPS':>10} {'objective diff':>14}", flush=True)
    ratios = []
    for nl in files:
        runs: dict[str, list[dict]] = {name: [] for name in SOLVERS}
        for k in range(args.repeat):
            order = list(SOLVERS) if k % 2 == 0 else list(reversed(SOLVERS))
            for name in order:
                runs[name].append(solve(nl, SOLVERS[name], args.timeout, work / name))
        ldlt, mumps = best(runs["ldlt"]), best(runs["mumps"])
        both = ldlt["result"] == OPTIMAL and mumps["result"] == OPTIMAL
        ratio = ldlt["seconds"] / mumps["seconds"] if both and mumps["seconds"] > 0 else math.nan
        difference = (abs(ldlt["objective"] - mumps["objective"]) / max(1.0, abs(mumps["objective"]))
                      if both else math.nan)
        if both:
            ratios.append(ratio)
        for name, run in (("ldlt", ldlt), ("mumps", mumps)):
            share = f"{100 * run['kkt'] / run['seconds']:5.1f}%" if run["kkt"] is not None and run["seconds"] else "     -"
            extra = f"{ratio:9.2f}x {difference:14.1e}" if name == "ldlt" else ""
            iterations = "-" if run["iterations"] is None else str(run["iterations"])
            print(f"{nl.stem:22} {name:6} {run['result']:6d} {iterations:>6} {run['objective']:17.10g} "
                  f"{run['seconds']:9.3f} {share} {extra}", flush=True)
    return ratios


def geometric_mean(values: list[float]) -> float:
    return math.exp(sum(math.log(v) for v in values) / len(values)) if values else math.nan


def main() -> None:
    args = parse_arguments()
    if not os.access(BUNDLED_SOLVER, os.X_OK):
        sys.exit(f"{BUNDLED_SOLVER} is not built: run `bash solver_bin/setup.sh`")
    with tempfile.TemporaryDirectory(prefix="modelgen-linear-solvers-") as scratch:
        work = args.out or Path(scratch)
        work.mkdir(parents=True, exist_ok=True)
        print(f"each solve limited to {args.timeout:g} s; best of {args.repeat}; trajectory files: every interval "
              f"pair, {args.eval_states} evaluation states")
        print("\ntrajectory files")
        files = [write_case(sc, args.eval_states, work / "nl") for sc in scenarios(args.cases, args.seed)]
        trajectories = compare(files, args, work)
        corpus = []
        if args.corpus or args.corpus_files:
            names = args.corpus_files or sorted(path.name for path in CORPUS.glob("*.nl"))
            found = [CORPUS / name for name in names if (CORPUS / name).exists()]
            print(f"\ncorpus ({len(found)} files)" if found else f"\ncorpus: not found at {CORPUS}")
            corpus = compare(found, args, work) if found else []
        print(f"ldlt / MUMPS Ipopt time (geometric mean, both optimal): trajectories {geometric_mean(trajectories):.2f}x, "
              f"corpus {geometric_mean(corpus):.2f}x")


if __name__ == "__main__":
    main()

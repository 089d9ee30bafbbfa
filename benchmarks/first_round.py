"""The first round of large trajectory problems, solved whole with each of the driver's linear solvers.

The files: the pipeline's first-round NLP of crossing traffic (``generators.crossing(n, seed=0)``)
and of rings, as ``modelgen solve`` writes it (the round is cut to zero iterations there, which
ends the pipeline after writing it). Each is solved by ``solver_bin/bin/ipopt`` with the bundled
profile's trajectory options for a first round (``modelgen.trajectory.solver_settings``) and each linear
solver: ``ldlt`` (the profile's), ``spral`` with its AMD and METIS orders, and MUMPS (the driver's
default AMF order), ``--repeat`` times, alternating the solvers' order, best kept. Per file and
solver: the result, iterations, Ipopt's seconds (``--stats``) and their ratio to ``ldlt``'s, the
factorizations and their numeric seconds (the solver's summary line), and the objective.

    python benchmarks/first_round.py [--cases crossing_100 ring_50] [--solvers ldlt spral ...]
                                     [--max-iter N] [--timeout 900] [--repeat 1] [--work DIR] [--smoke]

The last line is ``first round, Ipopt time / ldlt (geometric mean): spral <r>x, spral_metis <r>x,
mumps <r>x``, over the files where both ended alike (optimal, acceptable or at ``--max-iter``).
``--smoke``: crossing traffic of 4, 60 s per solve, in a temporary folder (explicit flags win).
"""
from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from modelgen.scenarios.generators import generate
from modelgen.trajectory.solver_settings import SETTINGS

REPO = Path(__file__).resolve().parents[1]
DRIVER = REPO / "solver_bin" / "bin" / "ipopt"
SOLVERS = {"ldlt": ["linear_solver=ldlt"], "spral": ["linear_solver=spral", "spral_ordering=amd"],
           "spral_metis": ["linear_solver=spral", "spral_ordering=metis"], "mumps": ["linear_solver=mumps"]}
SUMMARY = re.compile(r"^\w+ summary: factorizations=(\d+) .* numeric_s=(\S+) ", re.M)
ITERATION = re.compile(r"^\s*(\d+)r?\s+[-+]?\d\.\d+e[-+]\d+\s", re.M)   # a row of Ipopt's iteration table


def parse_arguments() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", nargs="+", default=["crossing_100", "ring_50"], help="crossing_N and ring_N")
    parser.add_argument("--max-iter", type=int, help="cut every solve to this many iterations")
    parser.add_argument("--timeout", type=float, default=900.0, help="wall seconds per solve (max_wall_time)")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--solvers", nargs="+", choices=list(SOLVERS), default=list(SOLVERS),
                        help="linear solvers to run (ldlt always runs: the ratios are to it)")
    parser.add_argument("--work", type=Path, default=REPO / "results" / "first_round")
    parser.add_argument("--smoke", action="store_true", help="crossing traffic of 4, 60 s per solve")
    known, _ = parser.parse_known_args()
    if known.smoke:
        parser.set_defaults(cases=["crossing_4"], timeout=60.0, work=Path(tempfile.mkdtemp(prefix="first_round_smoke_")))
    return parser.parse_args()


def first_round(case: str, work: Path) -> Path:
    """The case's first-round .nl, written by ``modelgen solve`` (kept from an earlier run)."""
    folder = work / case
    kind, n = case.rsplit("_", 1)
    params = {"n": int(n), **({"seed": 0} if kind == "crossing" else {})}
    raw = generate(kind, **params)
    nl = folder / f"{raw['name']}.nl"
    if nl.exists():
        return nl
    folder.mkdir(parents=True, exist_ok=True)
    scenario = folder / f"{case}.json"
    scenario.write_text(json.dumps(raw))
    run = subprocess.run([sys.executable, "-m", "modelgen", "solve", str(scenario), "--out", str(folder), "--no-plots",
                          "--option", "max_iter=0"], capture_output=True, text=True, cwd=REPO)
    if not nl.exists():
        sys.exit(f"first_round: {case}: modelgen solve wrote no {nl}:\n{run.stdout[-2000:]}{run.stderr[-2000:]}")
    return nl


def solve(nl: Path, solver: str, args: argparse.Namespace) -> dict:
    """One solve: result, iterations, Ipopt seconds, factorizations and their seconds, objective."""
    options = [f"{k}={v}" for k, v in SETTINGS["bundled"].for_solve(True, False, {}).items()]
    if args.max_iter is not None:
        options.append(f"max_iter={args.max_iter}")
    stats = nl.with_name(f"{nl.stem}.{solver}.stats.json")
    stats.unlink(missing_ok=True)
    command = [str(DRIVER), str(nl), "-AMPL", "sb=yes", *options, *SOLVERS[solver], f"max_wall_time={args.timeout:g}",
               "-o", str(nl.with_name(f"{nl.stem}.{solver}.sol")), f"--stats={stats}"]
    run = subprocess.run(command, capture_output=True, text=True)
    nl.with_name(f"{nl.stem}.{solver}.log").write_text(run.stdout + run.stderr)
    if run.returncode != 0:
        return {"result": None, "failed": (run.stderr.strip() or f"exit {run.returncode}")[-200:]}
    if not stats.exists():   # ended by the driver's watchdog at the wall-clock limit
        rows = ITERATION.findall(run.stdout)
        message = run.stdout.strip().splitlines()[-1] if run.stdout.strip() else "no output"
        return {"result": None, "failed": f"{message} after {rows[-1] if rows else 0} iterations"}
    data = json.loads(stats.read_text())
    found = SUMMARY.search(run.stdout)
    return {"result": data["solve_result_num"], "iterations": data["iterations"], "seconds": data["t_solve"],
            "objective": data["objective"], "factorizations": int(found.group(1)) if found else None,
            "factor_s": float(found.group(2)) if found else None}


def main() -> None:
    args = parse_arguments()
    ratios: dict[str, list[float]] = {s: [] for s in args.solvers if s != "ldlt"}
    for case in args.cases:
        nl = first_round(case, args.work)
        best: dict[str, dict] = {}
        for repeat in range(args.repeat):
            chosen = ["ldlt"] + [s for s in args.solvers if s != "ldlt"]
            order = chosen if repeat % 2 == 0 else list(reversed(chosen))
            for solver in order:
                r = solve(nl, solver, args)
                if solver not in best or (r.get("seconds") or math.inf) < (best[solver].get("seconds") or math.inf):
                    best[solver] = r
        print(f"\n{case}, first round ({nl.name})")
        print(f"{'solver':<12} {'result':>6} {'iter':>5} {'Ipopt s':>9} {'/ldlt':>7} {'factorizations':>14} "
              f"{'factor s':>9}  objective")
        reference = best["ldlt"].get("seconds")
        for solver, r in best.items():
            if "failed" in r:
                print(f"{solver:<12} failed: {r['failed']}")
                continue
            ratio = r["seconds"] / reference if reference else math.nan
            # like with like: both optimal (or acceptable), or both cut at --max-iter
            if solver != "ldlt" and r["result"] in (0, 1, 400) and r["result"] == best["ldlt"].get("result"):
                ratios[solver].append(ratio)
            factorizations = "-" if r["factorizations"] is None else str(r["factorizations"])
            factor_s = "-" if r["factor_s"] is None else f"{r['factor_s']:.2f}"
            print(f"{solver:<12} {r['result']:>6} {r['iterations']:>5} {r['seconds']:>9.2f} {ratio:>6.2f}x "
                  f"{factorizations:>14} {factor_s:>9}  {r['objective']:.10g}", flush=True)
    if args.smoke:
        shutil.rmtree(args.work, ignore_errors=True)
    means = {s: math.exp(sum(map(math.log, v)) / len(v)) if v else math.nan for s, v in ratios.items()}
    print("\nfirst round, Ipopt time / ldlt (geometric mean): " + ", ".join(f"{s} {m:.2f}x" for s, m in means.items()))


if __name__ == "__main__":
    main()

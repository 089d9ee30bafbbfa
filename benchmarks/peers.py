"""Peers on the same NLP: the Table I cases (and Fig. 3) solved by CasADi's Ipopt in-process, from
our own .nl, and built and written with Pyomo, side by side with modelgen and our driver.

    python benchmarks/peers.py [--cases NAME ...] [--smoke]

``--cases`` picks bundled scenarios of Table I and Fig. 3 (default: all four); ``--smoke`` is
case 1 alone (explicit flags win).

Both solvers factorize with MUMPS and the same options, ``linear_solver=mumps mumps_pivot_order=2``
(the ordering ``modelgen/scenarios/README.md`` prescribes with MUMPS): CasADi's Ipopt has no
``ldlt``, the bundled driver's trajectory default. Solver time: Ipopt's own total for ours (from
its log) and CasADi's ``t_wall_total`` (same tolerance, CasADi bundles a newer Ipopt 3.14).
Build+write: the pipeline's build, initial and write stages (``.nl`` with ``.row``/``.col``) for
modelgen; for Pyomo, the same build and initial stages, then the model instantiated term by term
in Pyomo (``pyomo_bridge``) and written by Pyomo. The last two lines give the geometric-mean
ratios; the last is ``build+write Pyomo/modelgen (geometric mean): <n>x``.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import casadi
import numpy as np

from modelgen.report.table1 import CASES
from modelgen.trajectory import SolveOptions, initial, problem, scenario, solve_scenario

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pyomo_bridge import to_pyomo  # noqa: E402

MUMPS = {"linear_solver": "mumps", "mumps_pivot_order": 2}
SMOKE = {"cases": ["table1_case1"]}


def parse_arguments() -> argparse.Namespace:
    """The command line; ``--smoke`` replaces the size defaults with ``SMOKE``."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", nargs="+", choices=[case.scenario for case in CASES],
                        default=[case.scenario for case in CASES], help="only these cases")
    parser.add_argument("--smoke", action="store_true", help="case 1 alone: the smallest useful run")
    known, _ = parser.parse_known_args()
    if known.smoke:
        parser.set_defaults(**SMOKE)
    return parser.parse_args()


def casadi_solve(nl_path: str, options: dict) -> tuple[float, int, str, float]:
    """CasADi's Ipopt on an ``.nl``: wall time, iterations, return status and objective."""
    builder = casadi.NlpBuilder()
    builder.import_nl(nl_path, {"verbose": False})
    nlp = {"x": casadi.vertcat(*builder.x), "f": builder.f, "g": casadi.vertcat(*builder.g)}
    solver = casadi.nlpsol("s", "ipopt", nlp, {"print_time": False, "record_time": True,
                                               "ipopt": {"print_level": 0, "sb": "yes", **options}})
    out = solver(x0=builder.x_init, lbx=builder.x_lb, ubx=builder.x_ub, lbg=builder.g_lb, ubg=builder.g_ub)
    stats = solver.stats()
    return stats["t_wall_total"], stats["iter_count"], stats["return_status"], float(out["f"])


def pyomo_write_seconds(name: str, path: Path) -> float:
    """Seconds to instantiate the scenario's model (built by modelgen, untimed) in Pyomo and write it with Pyomo."""
    sc = scenario.load(name)
    prob = problem.build(sc)
    guesses = (initial.potential_field(sc, prob.grid) if sc.initial == "potential"
               else [initial.straight_line(vehicle, prob.grid) for vehicle in sc.vehicles])
    problem.initialise(prob, guesses)
    start = time.perf_counter()
    to_pyomo(prob.model).write(str(path), format="nl")
    return time.perf_counter() - start


def main() -> None:
    args = parse_arguments()
    print("linear solver, both sides: " + " ".join(f"{key}={value}" for key, value in MUMPS.items()))
    speed, build_ratio = [], []
    print(f"{'case':16} {'ours s':>8} {'it':>4} {'CasADi s':>9} {'it':>4} {'CasADi/ours':>11} "
          f"{'objective ours / CasADi':>25} | {'mg build+write':>14} {'Pyomo b+w':>10} {'ratio':>6}")
    with tempfile.TemporaryDirectory() as tmp:
        for case in (case for case in CASES if case.scenario in args.cases):
            ours = solve_scenario(case.scenario, SolveOptions(solver_options=MUMPS, out_dir=Path(tmp) / case.scenario,
                                                              comments=False))
            if ours.status != "solved":
                print(f"{case.scenario:16} ours {ours.status}: {ours.message[:80]}", flush=True)
                continue
            ours_build = ours.times["build"] + ours.times["initial"]
            ours_build_write = ours_build + ours.times["write"]
            casadi_time, casadi_iterations, casadi_status, casadi_objective = casadi_solve(ours.files["nl"], MUMPS)
            pyomo_seconds = ours_build + pyomo_write_seconds(case.scenario, Path(tmp) / f"{case.scenario}_pyomo.nl")
            ratio = casadi_time / ours.solver_time_s if ours.solver_time_s else float("nan")
            speed.append(ratio)
            build_ratio.append(pyomo_seconds / ours_build_write)
            objectives = f"{ours.objective_scaled:.4f} / {casadi_objective:.4f}"
            print(f"{case.scenario:16} {ours.solver_time_s:8.3f} {ours.iterations:4d} {casadi_time:9.3f} "
                  f"{casadi_iterations:4d} {ratio:10.2f}x {objectives:>25} | {ours_build_write:14.3f} "
                  f"{pyomo_seconds:10.3f} {pyomo_seconds / ours_build_write:5.1f}x"
                  f"{'' if casadi_status == 'Solve_Succeeded' else '  ' + casadi_status}", flush=True)
    print(f"solver time CasADi/ours (geometric mean): {np.exp(np.mean(np.log(speed))):.2f}x")
    print(f"build+write Pyomo/modelgen (geometric mean): {np.exp(np.mean(np.log(build_ratio))):.1f}x")


if __name__ == "__main__":
    main()

"""Peers on the same NLP: the Table I cases (and Fig. 3) solved by CasADi's Ipopt in-process, from
our own .nl, and built and written with Pyomo, side by side with modelgen and our driver.

    python benchmarks/peers.py

Solver time: Ipopt's own total for ours (from its log) and CasADi's ``t_wall_total`` (same tolerance,
CasADi bundles a newer Ipopt 3.14). Build+write: model construction plus the .nl writer, modelgen
against Pyomo (through ``pyomo_bridge``). Last lines give the geometric-mean ratios.
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import casadi
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pyomo_bridge import to_pyomo  # noqa: E402

import modelgen as mg  # noqa: E402
from modelgen import solvers  # noqa: E402
from modelgen.report.table1 import CASES  # noqa: E402
from modelgen.trajectory import initial, problem, scenario  # noqa: E402


def build(name: str):
    sc = scenario.load(name)
    prob = problem.build(sc)
    guesses = (initial.potential_field(sc, prob.grid) if sc.initial == "potential"
               else [initial.straight_line(v, prob.grid) for v in sc.vehicles])
    problem.initialise(prob, guesses)
    return sc, prob


def casadi_solve(nl_path: Path, options: dict) -> tuple[float, int, str, float]:
    builder = casadi.NlpBuilder()
    builder.import_nl(str(nl_path), {"verbose": False})
    nlp = {"x": casadi.vertcat(*builder.x), "f": builder.f, "g": casadi.vertcat(*builder.g)}
    ipopt = {"print_level": 0, **{k: v for k, v in options.items() if k not in ("print_level",)}}
    solver = casadi.nlpsol("s", "ipopt", nlp, {"print_time": False, "record_time": True, "ipopt": ipopt})
    out = solver(x0=builder.x_init, lbx=builder.x_lb, ubx=builder.x_ub, lbg=builder.g_lb, ubg=builder.g_ub)
    stats = solver.stats()
    return stats["t_wall_total"], stats["iter_count"], stats["return_status"], float(out["f"])


def main() -> None:
    speed, build_ratio = [], []
    print(f"{'case':16} {'ours s':>8} {'it':>4} {'CasADi s':>9} {'it':>4} {'CasADi/ours':>11} "
          f"{'objective ours / CasADi':>25} | {'mg build+write':>14} {'Pyomo b+w':>10} {'ratio':>6}")
    with tempfile.TemporaryDirectory() as tmp:
        for case in CASES:
            t0 = time.perf_counter()
            sc, prob = build(case.scenario)
            t1 = time.perf_counter()
            nlmap = mg.write_nl(prob.model, Path(tmp) / case.scenario, names=False)
            ours_bw = time.perf_counter() - t0
            options = dict(sc.solver_options)
            ours = solvers.solve_nl(nlmap.nl_path, None, options, None, None)
            c_time, c_iter, c_status, c_obj = casadi_solve(nlmap.nl_path, options)
            t2 = time.perf_counter()
            pm = to_pyomo(prob.model)
            pm.write(str(Path(tmp) / f"{case.scenario}_pyomo.nl"), format="nl")
            pyomo_bw = time.perf_counter() - t2 + (t1 - t0)
            ratio = c_time / ours.solver_time_s if ours.solver_time_s else float("nan")
            speed.append(ratio)
            build_ratio.append(pyomo_bw / ours_bw)
            print(f"{case.scenario:16} {ours.solver_time_s:8.3f} {ours.iterations:4d} {c_time:9.3f} {c_iter:4d} "
                  f"{ratio:10.2f}x {f'{ours.objective:.4f} / {c_obj:.4f}':>25} | {ours_bw:14.3f} {pyomo_bw:10.3f} "
                  f"{pyomo_bw / ours_bw:5.1f}x  {'' if c_status == 'Solve_Succeeded' else c_status}", flush=True)
    print(f"solver time CasADi/ours (geometric mean): {np.exp(np.mean(np.log(speed))):.2f}x")
    print(f"build+write Pyomo/modelgen (geometric mean): {np.exp(np.mean(np.log(build_ratio))):.1f}x")


if __name__ == "__main__":
    main()

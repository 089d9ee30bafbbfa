"""Table I, each case repeated: median and spread of our solver time and pipeline time, the ratio of
the paper's reported time to our median solver time, and where the solver time goes.

    python benchmarks/table1.py [--repeat 5] [--cases NAME ...] [--option KEY=VALUE ...]
                                [--dual-time-bound B] [--setting paper|default] [--baseline DIR] [--smoke]

``--cases`` picks bundled scenarios of Table I and Fig. 3 (default: all four); ``--option`` passes
a solver option to every solve; ``--dual-time-bound`` bounds the pair duals' time component
(as ``modelgen solve --dual-time-bound``); ``--setting``: the paper's (the default here: all
interval pairs, uniform points, no refinement) or the pipeline's default (rounds, certificates,
refinement); ``--baseline DIR``: another checkout of this project (e.g. an earlier commit,
``git worktree add DIR COMMIT``) whose ``modelgen solve`` runs interleaved with ours, each repeat
one after the other, in its own process; the columns then add its best solver time, the ratio of
the best times ours / baseline (noise on a shared machine only adds time, so the minimum is the
fairer figure) and whether the finishing times agree to 0.05 s. ``--smoke`` is case 1 solved
once (explicit flags win).

The second table says where each case's solve stage goes, from the bundled driver's ``--stats``
(medians over the repeats, summed over the solves of a case): per iteration, Ipopt's own work (its
time without evaluations and linear algebra), the factorizations (with the orderings they needed),
the back-solves and the evaluations (``of it ord``: the part of the factorizations' time spent
ordering); then the driver's set-up (reading the ``.nl``, building the
evaluator) and the process's start and exit, and each part's share of the solve stage's wall time.
Shares, not seconds, are what stays comparable on a busy machine.

The paper's times were measured with AMPL + IPOPT on a 3.4 GHz quad-core desktop of about 2013;
ours on this machine, so the ratio says how far past the paper the whole stack is here, not a
like-for-like hardware comparison. Last line: ``Table I speedup vs paper (geometric mean): <n>x``.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from modelgen.report.table1 import CASES
from modelgen.runner import BUNDLED_SOLVER, parse_options
from modelgen.solvers import find_solver
from modelgen.trajectory import SolveOptions, solve_scenario
from modelgen.trajectory.pipeline import ScenarioResult
from modelgen.trajectory.scenario import Scenario, load

SMOKE = {"repeat": 1, "cases": ["table1_case1"]}
LINEAR_ALGEBRA = ("ldlt_factor_s", "ldlt_solve_s")   # the factorizations' seconds include their orderings


def parse_arguments() -> argparse.Namespace:
    """The command line; ``--smoke`` replaces the size defaults with ``SMOKE``."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5, help="solves per case")
    parser.add_argument("--cases", nargs="+", choices=[case.scenario for case in CASES],
                        default=[case.scenario for case in CASES], help="only these cases")
    parser.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                        help="solver option for every solve (repeatable)")
    parser.add_argument("--dual-time-bound", type=float, help="bound |y_t| on pair duals (0: none)")
    parser.add_argument("--setting", choices=("paper", "default"), default="paper", help="which setting to time")
    parser.add_argument("--baseline", type=Path, help="another checkout whose `modelgen solve` runs beside ours")
    parser.add_argument("--smoke", action="store_true", help="case 1 once: the smallest useful run")
    known, _ = parser.parse_known_args()
    if known.smoke:
        parser.set_defaults(**SMOKE)
    return parser.parse_args()


def configured(name: str, dual_time_bound: float | None) -> Scenario:
    """The bundled scenario, with the pair duals' time bound overridden when one is given."""
    scenario = load(name)
    if dual_time_bound is None or scenario.separation is None:
        return scenario
    return replace(scenario, separation=replace(scenario.separation, dual_time_bound=dual_time_bound))


def baseline_solve(checkout: Path, name: str, extra: list[str]) -> dict:
    """``modelgen solve NAME`` of another checkout, in its own process and environment; its results.json."""
    with tempfile.TemporaryDirectory() as out:
        environment = {**os.environ, "PYTHONPATH": str(checkout)}
        subprocess.run([sys.executable, "-m", "modelgen", "solve", name, "--out", out, "--no-plots", *extra],
                       cwd=checkout, env=environment, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
        results = Path(out) / "results.json"
        return json.loads(results.read_text()) if results.exists() else {"status": "error"}


def same_times(ours: dict[str, float], theirs: dict[str, float], tolerance: float = 0.05) -> bool:
    return set(ours) == set(theirs) and all(abs(ours[k] - theirs[k]) <= tolerance for k in ours)


@dataclass
class Breakdown:
    """The driver's ``--stats`` of every solve of one run, summed, beside the solve stage's wall time."""

    stats_path: Path
    solves: list[dict] = field(default_factory=list)

    def collect(self, stage: str, message: str, seconds: float) -> None:
        """Stage callback: after each solver run, its statistics file (one per run, read and removed)."""
        if stage == "solve" and self.stats_path.exists():
            self.solves.append(json.loads(self.stats_path.read_text()))
            self.stats_path.unlink()

    def parts(self, solve_wall_s: float) -> dict[str, float] | None:
        """Seconds per part of the solve stage, iterations and factorizations; None without statistics."""
        if not self.solves:
            return None
        total = {key: sum(s.get(key, 0) for s in self.solves) for key in
                 ("t_read", "t_setup", "t_solve", "t_eval", "iterations", "ldlt_factorizations", "ldlt_orders",
                  "n_g", "n_jac", "n_hess", "ldlt_order_s", *LINEAR_ALGEBRA)}
        linear = sum(total[key] for key in LINEAR_ALGEBRA)
        setup = total["t_read"] + total["t_setup"]
        return {"iterations": total["iterations"], "factorizations": total["ldlt_factorizations"],
                "orders": total["ldlt_orders"], "evaluations": total["n_g"] + total["n_jac"] + total["n_hess"],
                "ipopt_own": total["t_solve"] - total["t_eval"] - linear,
                "factor": total["ldlt_factor_s"], "order": total["ldlt_order_s"], "backsolve": total["ldlt_solve_s"],
                "eval": total["t_eval"], "setup": setup, "process": solve_wall_s - setup - total["t_solve"],
                "wall": solve_wall_s, "solves": len(self.solves)}


def bundled_driver() -> bool:
    """Whether the default solver is the bundled driver, whose ``--stats`` the breakdown reads."""
    try:
        return os.path.samefile(find_solver(None), BUNDLED_SOLVER)
    except OSError:
        return False


def timed_run(scenario: Scenario, options: SolveOptions, with_stats: bool) -> tuple[ScenarioResult, dict | None]:
    """One solve of the scenario and, with the bundled driver, its time breakdown."""
    if not with_stats:
        return solve_scenario(scenario, options), None
    with tempfile.TemporaryDirectory() as folder:
        breakdown = Breakdown(Path(folder) / "stats.json")
        stats_option = {"--stats": str(breakdown.stats_path)}
        run = solve_scenario(scenario, replace(options, solver_options={**options.solver_options, **stats_option}),
                             breakdown.collect)
    run.solver_options = {k: v for k, v in run.solver_options.items() if k not in stats_option}
    return run, breakdown.parts(run.times.get("solve", 0.0))


def breakdown_line(label: str, parts: list[dict]) -> str:
    """Medians over the repeats: per-iteration milliseconds, factorizations per iteration, set-up, shares."""
    median = {key: float(np.median([p[key] for p in parts])) for key in parts[0]}
    iterations = max(median["iterations"], 1.0)
    per = {key: 1e3 * median[key] / iterations for key in ("ipopt_own", "factor", "order", "backsolve", "eval")}
    shares = " ".join(f"{100 * median[key] / median['wall']:4.0f}" for key in
                      ("ipopt_own", "factor", "backsolve", "eval", "setup", "process"))
    return (f"{label[:26]:26} {median['solves']:6.0f} {median['iterations']:6.0f} "
            f"{median['factorizations'] / iterations:8.2f} {median['orders'] / iterations:7.2f} "
            f"{per['ipopt_own']:9.3f} {per['factor']:9.3f} {per['order']:9.3f} {per['backsolve']:9.3f} {per['eval']:9.3f} "
            f"{1e3 * median['setup']:8.1f} {1e3 * median['process']:8.1f} {shares}")


def main() -> None:
    args = parse_arguments()
    options = SolveOptions(solver_options=parse_options(args.option), paper=args.setting == "paper")
    with_stats = bundled_driver()
    extra = [word for option in args.option for word in ("--option", option)] + (["--paper"] if options.paper else [])
    if args.dual_time_bound is not None:
        print(f"pair duals' time bound: {args.dual_time_bound:g}")
        extra += ["--dual-time-bound", str(args.dual_time_bound)]
    print(f"setting: {args.setting}" + (f"; baseline: {args.baseline}" if args.baseline else ""))
    ratios, solver_options, breakdowns = [], {}, []
    print(f"{'case':26} {'paper s':>8} {'solver median':>14} {'[min, max]':>18} {'pipeline median':>16} {'iters':>6} "
          f"{'speedup':>8}" + (f" {'base best':>10} {'best/best':>9} {'same times':>10}" if args.baseline else ""))
    for case in (case for case in CASES if case.scenario in args.cases):
        scenario = configured(case.scenario, args.dual_time_bound)
        runs, parts, baseline = [], [], []
        for _ in range(args.repeat):
            run, breakdown = timed_run(scenario, options, with_stats)
            runs.append(run)
            if breakdown is not None and run.status == "solved":
                parts.append(breakdown)
            if args.baseline:
                baseline.append(baseline_solve(args.baseline, case.scenario, extra))
        solver_options[case.label] = runs[0].solver_options
        solved = [run for run in runs if run.status == "solved"]
        if not solved:
            print(f"{case.label[:26]:26} {runs[0].status}: {runs[0].message[:80]}")
            continue
        if parts:
            breakdowns.append(breakdown_line(case.label, parts))
        solver = np.array([run.solver_time_s for run in solved])
        pipeline = np.array([run.pipeline_time_s for run in solved])
        median = float(np.median(solver))
        ratio = case.paper_time_s / median if case.paper_time_s else None
        if ratio:
            ratios.append(ratio)
        failed = "" if len(solved) == len(runs) else f"  ({len(runs) - len(solved)} of {len(runs)} runs failed)"
        versus = ""
        if args.baseline:
            base = [b for b in baseline if b.get("status") == "solved"]
            base_best = float(min(b["solver_time_s"] for b in base)) if base else float("nan")
            agree = bool(base) and same_times(solved[0].finishing_times, base[0]["finishing_times"])
            versus = f" {base_best:10.3f} {solver.min() / base_best:8.2f}x {'yes' if agree else 'no':>10}"
        print(f"{case.label[:26]:26} {case.paper_time_s or float('nan'):8.3f} {median:14.3f} "
              f"{f'[{solver.min():.3f}, {solver.max():.3f}]':>18} {float(np.median(pipeline)):16.3f} "
              f"{solved[0].iterations:6d} {f'{ratio:.1f}x' if ratio else '–':>8}{versus}{failed}", flush=True)
    for label, options_used in solver_options.items():
        print(f"solver options, {label}: " + " ".join(f"{key}={value}" for key, value in options_used.items()))
    if breakdowns:
        print("\nwhere the solve stage goes (driver --stats, medians; ms per iteration, set-up and process in ms, "
              "shares of the stage's wall time in %):")
        print(f"{'case':26} {'solves':>6} {'iters':>6} {'fact/it':>8} {'ord/it':>7} {'ipopt ms':>9} {'fact ms':>9} "
              f"{'of it ord':>9} {'solve ms':>9} {'eval ms':>9} {'set-up':>8} {'process':>8} "
              f"{'%ipopt':>4} {'%fact':>4} {'%solv':>4} {'%eval':>4} {'%setup':>4} {'%proc':>4}")
        for line in breakdowns:
            print(line)
    geometric_mean = float(np.exp(np.mean(np.log(ratios)))) if ratios else float("nan")
    print(f"worst case speedup vs paper: {min(ratios):.1f}x" if ratios else "no case solved")
    print(f"Table I speedup vs paper (geometric mean): {geometric_mean:.1f}x")


if __name__ == "__main__":
    main()

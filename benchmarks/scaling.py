"""Scaling: rings of vehicles swapping sides and crossing traffic, each case under one wall-clock limit,
in the default setting (avoidance in rounds, certified; evaluation points refined) or any other.

    python benchmarks/scaling.py [--rings 10 20 30 50 100] [--crossing 10 20 30 50 100 200 400 1000] [--seed 0]
                                 [--ring-initial potential|straight] [--timeout 300]
                                 [--paper | --avoidance all|rounds] [--eval-states explicit|substitute]
                                 [--initial-margin M0] [--margin M] [--option KEY=VALUE ...] [--out DIR]
                                 [--prioritized] [--no-rounds] [--smoke]

Rings start from potential fields by default (``--ring-initial``): their straight lines all meet
at the centre at the same time. Crossing traffic starts from straight lines. Per case: variables
and constraints of the final NLP, rounds, interval pairs in the NLP / certified outside it / uncertified, iterations (all rounds), Ipopt's CPU seconds (both threads' with ``ldlt`` on two), the KKT systems' share of them
(factorizations and back-solves, from Ipopt's timing statistics, ``print_timing_statistics=yes``),
pipeline seconds (build + write + solve + read over all rounds), wall seconds of the whole case, the ``read`` stage's share of the
pipeline, and the separation ratios on the straight segments and on the flown polynomials. Under each
case, one line per round (interval pairs, iterations, factorizations per iteration, milliseconds per
factorization, entries in L and its flops when the driver reports them, evaluation and Ipopt
seconds, from the driver's ``--stats``) and the pipeline's stages outside the solver (build,
write, read, certify, refine, checks) with their share of the wall time (``--no-rounds``: none), and
with ``--prioritized`` the prioritized planner's status, objective (and its ratio to the coupled
one's), iterations and wall time on the same case. Then the
growth exponent of pipeline time against N per family (log-log slope over the solved cases). Last
line: ``largest N solved and certified in under 60 s: <N>``. ``--smoke``: rings of 3 and 4,
crossings of 3 and 4, with the prioritized baseline (explicit flags win).
"""
from __future__ import annotations

import argparse
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import replace
from pathlib import Path

import numpy as np

from modelgen.errors import ModelgenError
from modelgen.runner import parse_options
from modelgen.scenarios.generators import build
from modelgen.trajectory import SolveOptions, solve_scenario
from modelgen.trajectory.scenario import AVOIDANCE_MODES, EVAL_STATES, Scenario

SMOKE = {"rings": [3, 4], "crossing": [3, 4], "prioritized": True}
NAN = float("nan")
MINUTE = 60.0


def parse_arguments() -> argparse.Namespace:
    """The command line; ``--smoke`` replaces the size defaults with ``SMOKE``."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rings", type=int, nargs="*", default=[10, 20, 30, 50, 100], help="ring sizes")
    parser.add_argument("--crossing", type=int, nargs="*", default=[10, 20, 30, 50, 100, 200, 400, 1000],
                        help="vehicles of the crossing-traffic cases")
    parser.add_argument("--seed", type=int, default=0, help="seed of the crossing traffic")
    parser.add_argument("--ring-initial", choices=("potential", "straight"), default="potential",
                        help="the rings' initial guess (their straight lines all meet at the centre at once)")
    parser.add_argument("--timeout", type=float, default=300.0, help="wall-clock limit per case, seconds")
    parser.add_argument("--paper", action="store_true", help="the paper's setting (all pairs, no refinement)")
    parser.add_argument("--avoidance", choices=AVOIDANCE_MODES, help="override the avoidance mode")
    parser.add_argument("--eval-states", choices=EVAL_STATES, help="override the evaluation-point states")
    parser.add_argument("--initial-margin", type=float, help="override the avoidance margin of the initial guess")
    parser.add_argument("--margin", type=float, help="override the avoidance margin of the solutions, in separations")
    parser.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                        help="a solver option for every case, e.g. linear_solver=mumps")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="keep each case's files, results.json and solver log in DIR/<scenario name>")
    parser.add_argument("--prioritized", action="store_true",
                        help="also plan each case with the prioritized planner, and print its objective beside the coupled one")
    parser.add_argument("--no-rounds", dest="rounds", action="store_false",
                        help="leave out the lines per round and the stages outside the solver under each case")
    parser.add_argument("--smoke", action="store_true", help="two small cases per family: the smallest useful run")
    known, _ = parser.parse_known_args()
    if known.smoke:
        parser.set_defaults(**SMOKE)
    return parser.parse_args()


def solve(scenario: Scenario, args: argparse.Namespace, planner: str = "coupled") -> dict:
    """The case's ``results.json`` content; an error that stops the case is a result with status ``error``."""
    if args.eval_states:
        scenario = replace(scenario, discretisation=replace(scenario.discretisation, eval_states=args.eval_states))
    if args.initial_margin:
        scenario = replace(scenario, avoidance=replace(scenario.avoidance, initial_margin=args.initial_margin))
    if args.margin:
        scenario = replace(scenario, avoidance=replace(scenario.avoidance, margin=args.margin))
    folder = args.out / (scenario.name + ("" if planner == "coupled" else f"-{planner}")) if args.out else None
    if folder:
        folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "solver.log", "w") if folder else nullcontext() as log:
        options = SolveOptions(time_limit=args.timeout, comments=False, paper=args.paper,
                               avoidance=args.avoidance, out_dir=folder, log=log, planner=planner,
                               solver_options={"print_timing_statistics": "yes", **parse_options(args.option)})
        try:
            return solve_scenario(scenario, options).to_json()
        except ModelgenError as exc:
            return {"status": "error", "message": str(exc)}


def number(value: float | None) -> float:
    """A value of ``results.json`` for printing: a missing one is nan."""
    return NAN if value is None else value


def count(value: int | None) -> str:
    return "-" if value is None else str(value)


def certified(result: dict) -> bool:
    """Solved, every interval pair in the NLP or certified, and both separation ratios met."""
    return (result["status"] == "solved" and not result.get("pairs_uncertified")
            and number(result.get("min_separation_ratio")) >= 1 - 1e-6
            and number(result.get("min_separation_ratio_poly")) >= 0.99)


def kkt_share(result: dict) -> float:
    """The KKT systems' share of the solver's time (Ipopt's timing statistics), nan without them."""
    seconds, total = result.get("kkt_time_s"), result.get("solver_time_s")
    return seconds / total if seconds is not None and total else NAN


def row(label: str, result: dict) -> str:
    pipeline = number(result.get("pipeline_time_s"))
    read = number(result.get("times", {}).get("read"))
    return (f"{label:14} {result['status']:>15} {result.get('n_vars', 0):7d} {result.get('n_cons', 0):7d} "
            f"{len(result.get('rounds', [])):6d} {count(result.get('pairs_in_nlp')):>7} "
            f"{count(result.get('pairs_certified')):>9} {count(result.get('pairs_uncertified')):>7} "
            f"{result.get('iterations') or 0:6d} {number(result.get('solver_time_s')):8.2f} "
            f"{100 * kkt_share(result):7.1f}% {pipeline:9.2f} "
            f"{number(result.get('wall_time_s')):7.2f} {100 * read / pipeline if pipeline else NAN:6.1f}% "
            f"{number(result.get('min_separation_ratio')):9.6f} {number(result.get('min_separation_ratio_poly')):6.3f}")


HEADER = (f"{'case':14} {'status':>15} {'vars':>7} {'cons':>7} {'rounds':>6} {'in NLP':>7} {'certified':>9} "
          f"{'uncert':>7} {'iters':>6} {'Ipopt s':>8} {'KKT':>8} {'pipeline':>9} {'wall s':>7} {'read':>7} "
          f"{'straight':>9} {'poly':>6}")


OUTSIDE_SOLVER = ("build", "write", "read", "certify", "refine", "checks")


def round_lines(result: dict) -> list[str]:
    """Per round: interval pairs, iterations, factorizations per iteration, seconds per factorization,
    entries in L, evaluation seconds and Ipopt's seconds (from the driver's ``--stats`` of each attempt)."""
    lines = []
    for record in result.get("rounds", []):
        stats = [s for s in record.get("solver_stats") or [] if s]
        iterations = record.get("iterations") or 0
        if not stats:
            lines.append(f"    round {record['round']:2d}: {record['pairs_in_nlp']:7d} pairs  {iterations:5d} iters")
            continue
        factorizations = sum(s.get("ldlt_factorizations", 0) for s in stats)
        factor_s = sum(s.get("ldlt_factor_s", 0.0) for s in stats)
        entries = max(s.get("ldlt_factor_entries", 0) for s in stats)
        flops = max(s.get("ldlt_factor_flops", 0) for s in stats)
        per_iteration = factorizations / max(sum(s["iterations"] for s in stats), 1)
        per_factorization = factor_s / factorizations if factorizations else NAN
        lines.append(f"    round {record['round']:2d}: {record['pairs_in_nlp']:7d} pairs  {iterations:5d} iters  "
                     f"{per_iteration:5.2f} fact/it  {1e3 * per_factorization:8.2f} ms/fact  "
                     f"L {entries:>10,d}" + (f" ({flops:.2e} flops)" if flops else "") + "  "
                     f"eval {sum(s.get('t_eval', 0.0) for s in stats):7.2f} s  "
                     f"driver solve {sum(s.get('t_solve', 0.0) for s in stats):7.2f} s")
    return lines


def stages_line(result: dict) -> str:
    """The pipeline's stages outside the solver, in seconds, and their share of the case's wall time."""
    times = result.get("times", {})
    outside = sum(times.get(stage, 0.0) for stage in OUTSIDE_SOLVER)
    wall = number(result.get("wall_time_s"))
    parts = ", ".join(f"{stage} {times.get(stage, 0.0):.2f}" for stage in OUTSIDE_SOLVER)
    return f"    outside the solver: {parts} s; {outside:.2f} s, {100 * outside / wall if wall else NAN:.1f}% of the wall time"


def baseline_line(coupled: dict, baseline: dict) -> str:
    """The prioritized planner's result beside the coupled one's: status, objective and their ratio, wall time."""
    ours, theirs = number(coupled.get("objective")), number(baseline.get("objective"))
    return (f"    prioritized: {baseline['status']}, objective {theirs:.2f} s ({theirs / ours:.4f}x the coupled "
            f"{ours:.2f} s), {baseline.get('iterations') or 0} iterations, "
            f"{number(baseline.get('wall_time_s')):.2f} s wall, polynomial ratio "
            f"{number(baseline.get('min_separation_ratio_poly')):.3f}")


def slope(xs: list[float], ys: list[float]) -> float:
    """The log-log slope of ``ys`` against ``xs`` over the positive values (nan for fewer than two)."""
    points = [(x, y) for x, y in zip(xs, ys) if y and y > 0]
    if len(points) < 2:
        return NAN
    return float(np.polyfit(np.log([x for x, _ in points]), np.log([y for _, y in points]), 1)[0])


def family(title: str, label: str, sizes: list[int], make: Callable[[int], Scenario],
           args: argparse.Namespace) -> list[tuple[int, dict]]:
    """Solve one case per size, print a row ``<label>_<N>`` for each and the growth exponent of pipeline time."""
    if not sizes:
        return []
    print(f"\n{title}")
    print(HEADER)
    rows = []
    for n in sizes:
        result = solve(make(n), args)
        rows.append((n, result))
        print(row(f"{label}_{n}", result), flush=True)
        if args.rounds:
            print("\n".join([*round_lines(result), stages_line(result)]), flush=True)
        if args.prioritized:
            print(baseline_line(result, solve(make(n), args, "prioritized")), flush=True)
    solved = [(n, result) for n, result in rows if result["status"] in ("solved", "solved_doubtful")]
    growth = slope([n for n, _ in solved], [result["pipeline_time_s"] for _, result in solved])
    print(f"  growth of pipeline time: ~ N^{growth:.2f}")
    return rows


def main() -> None:
    args = parse_arguments()
    setting = "the paper's setting" if args.paper else f"avoidance {args.avoidance or 'as the scenario says'}"
    print(f"each case limited to {args.timeout:g} s; {setting}" + "".join(f"; {o}" for o in args.option))
    results = (family(f"rings swapping sides (7 evaluation points; initial guess: {args.ring_initial})", "ring",
                      args.rings, lambda n: build("ring", n=n, initial=args.ring_initial), args)
               + family(f"crossing traffic, seed {args.seed} (7 evaluation points)", "crossing", args.crossing,
                        lambda n: build("crossing", n=n, seed=args.seed), args))
    fast = [n for n, result in results if certified(result) and number(result.get("wall_time_s")) < MINUTE]
    print(f"largest N solved and certified in under 60 s: {max(fast) if fast else 'none'}")


if __name__ == "__main__":
    main()

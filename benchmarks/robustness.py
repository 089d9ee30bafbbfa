"""Robustness: a seeded family of random encounters (2-5 vehicles, random starts and goals), each
solved from the straight-line and from the potential-field initial guess.

A run succeeds when the pipeline reports ``solved`` (every interval pair left out of the NLP
certified) and the dense-grid separation ratios, which do not trust the solver, hold: at least
1 − 1e-6 on the straight segments and 0.99 on the flown polynomials. Prints the success rate and
the median solver time per initialisation.

    python benchmarks/robustness.py [--count 50] [--seed 0] [--timeout 60] [--smoke]

``--smoke``: one encounter, seed 11 (two vehicles; explicit flags win). Last line:
``best initialisation: <method>, <solved>/<count> solved and separated``.
"""
from __future__ import annotations

import argparse

import numpy as np

from modelgen.errors import ModelgenError
from modelgen.scenarios.generators import build
from modelgen.trajectory import SolveOptions, solve_scenario
from modelgen.trajectory.scenario import Scenario

METHODS = ("straight", "potential")
SMOKE = {"count": 1, "seed": 11}


def parse_arguments() -> argparse.Namespace:
    """The command line; ``--smoke`` replaces the size defaults with ``SMOKE``."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--count", type=int, default=50, help="number of random encounters")
    parser.add_argument("--seed", type=int, default=0, help="first seed")
    parser.add_argument("--timeout", type=float, default=60.0, help="wall-clock limit per solve, seconds")
    parser.add_argument("--smoke", action="store_true", help="one two-vehicle encounter: the smallest useful run")
    known, _ = parser.parse_known_args()
    if known.smoke:
        parser.set_defaults(**SMOKE)
    return parser.parse_args()


def solve(scenario: Scenario, timeout: float) -> dict:
    """The run's ``results.json`` content; an error that stops the run is a result with status ``error``."""
    try:
        return solve_scenario(scenario, SolveOptions(time_limit=timeout, plots=False)).to_json()
    except ModelgenError as exc:
        return {"status": "error", "message": str(exc)}


def succeeded(result: dict) -> bool:
    straight, poly = result.get("min_separation_ratio"), result.get("min_separation_ratio_poly")
    return (result["status"] == "solved" and straight is not None and straight >= 1 - 1e-6
            and poly is not None and poly >= 0.99)


def main() -> None:
    args = parse_arguments()
    outcome = {method: [] for method in METHODS}
    times = {method: [] for method in METHODS}
    for seed in range(args.seed, args.seed + args.count):
        cells = []
        for method in METHODS:
            scenario = build("random", seed=seed, initial=method)
            result = solve(scenario, args.timeout)
            outcome[method].append(succeeded(result))
            if result.get("solver_time_s") is not None:
                times[method].append(result["solver_time_s"])
            ratio = result.get("min_separation_ratio")
            cells.append(f"{method} {result['status']:>9} sep {ratio if ratio is not None else float('nan'):.3f} "
                         f"t {result.get('solver_time_s') or float('nan'):.2f}s")
        print(f"seed {seed:3d} ({len(scenario.vehicles)} vehicles): " + " | ".join(cells), flush=True)
    for method in METHODS:
        rate = np.mean(outcome[method]) if outcome[method] else float("nan")
        print(f"{method:10} success {sum(outcome[method])}/{len(outcome[method])} ({100 * rate:.0f}%), "
              f"median solver time {np.median(times[method]) if times[method] else float('nan'):.3f} s")
    best = max(METHODS, key=lambda method: (sum(outcome[method]), -np.median(times[method] or [np.inf])))
    print(f"best initialisation: {best}, {sum(outcome[best])}/{args.count} solved and separated")


if __name__ == "__main__":
    main()

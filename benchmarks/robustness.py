"""Robustness: a seeded family of random encounters (2-5 vehicles, random starts and goals), each
solved from the straight-line and from the potential-field initial guess.

A run succeeds when Ipopt reports an optimum and the dense-grid separation ratio on the straight
segments is at least 0.99 (the check does not trust the solver). Prints the success rate and the
median solver time per initialisation.

    python benchmarks/robustness.py [--count 50] [--seed 0]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from encounters import random_encounter, solve, write  # noqa: E402

METHODS = ("straight", "potential")


def succeeded(result: dict) -> bool:
    ratio = result.get("min_separation_ratio")
    return result.get("status") == "solved" and ratio is not None and ratio >= 0.99


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--count", type=int, default=50, help="number of random encounters")
    parser.add_argument("--seed", type=int, default=0, help="first seed")
    parser.add_argument("--timeout", type=float, default=60.0, help="wall-clock limit per solve, seconds")
    args = parser.parse_args()
    outcome = {m: [] for m in METHODS}
    times = {m: [] for m in METHODS}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.count):
            seed = args.seed + i
            cells = []
            for method in METHODS:
                path = write(random_encounter(seed, method), Path(tmp) / f"enc{seed}_{method}.json")
                result = solve(path, Path(tmp) / f"enc{seed}_{method}", "--timeout", str(args.timeout))
                ok = succeeded(result)
                outcome[method].append(ok)
                if result.get("solver_time_s") is not None:
                    times[method].append(result["solver_time_s"])
                ratio = result.get("min_separation_ratio")
                cells.append(f"{method} {result.get('status', 'error'):>9} sep {ratio if ratio is not None else float('nan'):.3f} "
                             f"t {result.get('solver_time_s') or float('nan'):.2f}s")
            n = len(random_encounter(seed)["vehicles"])
            print(f"seed {seed:3d} ({n} vehicles): " + " | ".join(cells), flush=True)
    for method in METHODS:
        rate = np.mean(outcome[method]) if outcome[method] else float("nan")
        print(f"{method:10} success {sum(outcome[method])}/{len(outcome[method])} ({100 * rate:.0f}%), "
              f"median solver time {np.median(times[method]) if times[method] else float('nan'):.3f} s")
    best = max(METHODS, key=lambda m: (sum(outcome[m]), -np.median(times[m] or [np.inf])))
    print(f"best initialisation: {best}, {sum(outcome[best])}/{args.count} solved and separated")


if __name__ == "__main__":
    main()

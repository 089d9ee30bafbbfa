"""Robustness and sweep throughput: a seeded family of random encounters (2-5 vehicles, random
starts and goals), each solved from the straight-line and from the potential-field initial guess,
through the library behind ``modelgen sweep`` (:func:`modelgen.sweep.run_sweep`, on Dask).

A run succeeds when the pipeline reports ``solved`` (every interval pair left out of the NLP
certified) and the dense-grid separation ratios, which do not trust the solver, hold: at least
1 − 1e-6 on the straight segments and 0.99 on the flown polynomials. Prints the success rate and
the median solver time per initialisation, then the throughput of the same sweep on 1 and on 2
workers (cases per second while solving, cluster start-up excluded) and their ratio.

    python benchmarks/robustness.py [--count 1000] [--seed 0] [--timeout 60] [--out DIR] [--smoke]

``--smoke``: three two-vehicle encounters (explicit flags win). Last line:
``best initialisation: <method>, <solved>/<count> solved and separated``.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from modelgen.sweep import SweepSummary, run_sweep

METHODS = ("straight", "potential")
SMOKE = {"count": 3, "seeds": [11, 14, 23]}
WORKERS = (1, 2)


def parse_arguments() -> argparse.Namespace:
    """The command line; ``--smoke`` replaces the size defaults with ``SMOKE``."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--count", type=int, default=1000, help="number of random encounters")
    parser.add_argument("--seed", type=int, default=0, help="first seed")
    parser.add_argument("--timeout", type=float, default=60.0, help="wall-clock limit per case, seconds")
    parser.add_argument("--out", type=Path, help="keep the sweeps in DIR/workers_1 and DIR/workers_2")
    parser.add_argument("--smoke", action="store_true", help="three two-vehicle encounters: the smallest useful run")
    parser.set_defaults(seeds=None)
    known, _ = parser.parse_known_args()
    if known.smoke:
        parser.set_defaults(**SMOKE)
    return parser.parse_args()


def sweep_file(folder: Path, seeds: list[int] | None, first: int, count: int) -> Path:
    """The sweep: random encounters of the seeds, each from both initial guesses."""
    seeds_text = str(seeds) if seeds else f"{{start = {first}, stop = {first + count}}}"
    path = folder / "robustness.toml"
    path.write_text(f'[generator]\nkind = "random"\nseeds = {seeds_text}\ninitial = {list(METHODS)!r}\n'.replace("'", '"'))
    return path


def report(summary: SweepSummary, count: int) -> str:
    """Success and median solver time per initialisation; the last line names the best."""
    solved = {method: [c for c in summary.cases if c["parameters"]["initial"] == method] for method in METHODS}
    lines, scores = [], {}
    for method, cases in solved.items():
        good = sum(c["succeeded"] for c in cases)
        times = [c["solver_time_s"] for c in cases if c["solver_time_s"] is not None]
        median = float(np.median(times)) if times else float("nan")
        scores[method] = (good, -median if times else -np.inf)
        lines.append(f"{method:10} success {good}/{len(cases)} ({100 * good / max(len(cases), 1):.0f}%), "
                     f"median solver time {median:.3f} s")
    best = max(METHODS, key=lambda method: scores[method])
    lines.append(f"best initialisation: {best}, {scores[best][0]}/{count} solved and separated")
    return "\n".join(lines)


def main() -> None:
    args = parse_arguments()
    with tempfile.TemporaryDirectory(prefix="modelgen-robustness-") as scratch:
        root = args.out or Path(scratch)
        root.mkdir(parents=True, exist_ok=True)
        spec = sweep_file(root, args.seeds, args.seed, args.count)
        summaries = {}
        for workers in WORKERS:
            out = root / f"workers_{workers}"
            summaries[workers] = run_sweep(spec, out, workers=workers, timeout=args.timeout, progress=False)
            run = summaries[workers].run
            print(f"{workers} worker(s): {run['ran']} cases in {run['elapsed_s']:.1f} s, "
                  f"{run['cases_per_s'] or float('nan'):.2f} cases/s", flush=True)
        rates = [summaries[w].run["cases_per_s"] for w in WORKERS]
        if all(rates):
            print(f"throughput {WORKERS[-1]} workers / {WORKERS[0]} worker: {rates[1] / rates[0]:.2f}x")
        last = summaries[WORKERS[-1]]
        for case in last.cases:
            if not case["succeeded"]:
                print(f"not solved and separated: {case['name']} {case['status']} "
                      f"sep {case['min_separation_ratio']} poly {case['min_separation_ratio_poly']}")
        print(report(last, len({c['parameters']['seed'] for c in last.cases})))


if __name__ == "__main__":
    main()

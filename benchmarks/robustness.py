"""Robustness and sweep throughput: a seeded family of random encounters (2-5 vehicles, random
starts and goals), each solved from the straight-line and from the potential-field initial guess,
through the library behind ``modelgen sweep`` (:func:`modelgen.sweep.run_sweep`, on Dask).

A run succeeds when the pipeline reports ``solved`` (every interval pair left out of the NLP
certified) and the dense-grid separation ratios, which do not trust the solver, hold: at least
1 − 1e-6 on the straight segments and 0.99 on the flown polynomials.

Throughput first: the first ``--throughput`` encounters are solved on 1 and on 2 workers, in
``--blocks`` blocks that alternate which goes first, so that a machine whose speed drifts during
the run slows both alike (cases per second while solving, cluster start-up excluded). Then the
robustness sweep of ``--count`` encounters on 2 workers, which resumes from the 2-worker
throughput cases: success rate and median solver time per initialisation. ``--throughput 0`` leaves
the comparison out. Each sweep shows its progress on standard error, as ``modelgen sweep`` does.

    python benchmarks/robustness.py [--count 1000] [--throughput 200] [--blocks 2] [--seed 0]
                                    [--timeout 60] [--out DIR] [--smoke]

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
SMOKE = {"count": 3, "throughput": 2, "blocks": 2, "seeds": [11, 14, 23]}
WORKERS = (1, 2)


def parse_arguments() -> argparse.Namespace:
    """The command line; ``--smoke`` replaces the size defaults with ``SMOKE``."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--count", type=int, default=1000, help="number of random encounters")
    parser.add_argument("--throughput", type=int, default=200, help="encounters of the throughput comparison")
    parser.add_argument("--blocks", type=int, default=2, help="alternating blocks of the throughput comparison")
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
    """The sweep of the first ``count`` encounters (of ``seeds``, else from seed ``first``), each from both initial guesses."""
    seeds_text = str(seeds[:count]) if seeds else f"{{start = {first}, stop = {first + count}}}"
    path = folder / f"robustness-{count}.toml"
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


def throughput(args: argparse.Namespace, root: Path) -> None:
    """Cases per second on each worker count, over the same encounters, in alternating blocks."""
    if args.throughput <= 0:
        print("throughput comparison: not run (--throughput 0)")
        return
    ran, elapsed, summaries = dict.fromkeys(WORKERS, 0), dict.fromkeys(WORKERS, 0.0), {}
    blocks = max(1, min(args.blocks, args.throughput))
    for block in range(blocks):
        spec = sweep_file(root, args.seeds, args.seed, args.throughput * (block + 1) // blocks)
        for workers in WORKERS if block % 2 == 0 else WORKERS[::-1]:
            summaries[workers] = run_sweep(spec, root / f"workers_{workers}", workers=workers,
                                           timeout=args.timeout, progress=True)
            ran[workers] += summaries[workers].run["ran"]
            elapsed[workers] += summaries[workers].run["elapsed_s"]
    rates = {}
    for workers in WORKERS:
        rates[workers] = ran[workers] / elapsed[workers] if elapsed[workers] else float("nan")
        print(f"{workers} worker(s): {ran[workers]} cases in {elapsed[workers]:.1f} s, {rates[workers]:.2f} cases/s",
              flush=True)
    print(f"throughput {WORKERS[-1]} workers / {WORKERS[0]} worker: {rates[WORKERS[-1]] / rates[WORKERS[0]]:.2f}x "
          f"over {args.throughput} encounters in {blocks} alternating blocks")
    outcomes = [{c["identity"]: c["status"] for c in summaries[w].cases} for w in WORKERS]
    differ = sum(outcomes[0][key] != outcomes[1].get(key) for key in outcomes[0])
    print(f"cases whose status differs between 1 and 2 workers: {differ}")


def main() -> None:
    args = parse_arguments()
    with tempfile.TemporaryDirectory(prefix="modelgen-robustness-") as scratch:
        root = args.out or Path(scratch)
        root.mkdir(parents=True, exist_ok=True)
        throughput(args, root)
        spec = sweep_file(root, args.seeds, args.seed, args.count)
        last = run_sweep(spec, root / f"workers_{WORKERS[-1]}", workers=WORKERS[-1], timeout=args.timeout,
                         progress=True)
        for case in last.cases:
            if not case["succeeded"]:
                print(f"not solved and separated: {case['name']} {case['status']} "
                      f"sep {case['min_separation_ratio']} poly {case['min_separation_ratio_poly']}")
        wall = [c["wall_time_s"] for c in last.cases if c["wall_time_s"] is not None]
        if wall:
            print(f"median wall time per case: {float(np.median(wall)):.2f} s")
        print(report(last, len({c['parameters']['seed'] for c in last.cases})))


if __name__ == "__main__":
    main()

"""The pipeline's pairwise work outside the solver, with the spatial index and over every pair.

    python benchmarks/outside_solver.py [--crossing 100 200] [--at-guess 400] [--seed 0] [--repeat 1] [--smoke]

Per crossing-traffic case (``modelgen.scenarios.generators.crossing(n, seed)``, default setting):
the case is solved once, and every call the pipeline made to the pairwise stages is recorded with
its arguments: the first round's near pairs, each round's certification and near pairs, the
refinement checks (``polynomial_violations``) and the final separation check. Then each
call is timed again with the index and with the all-pairs peer (:mod:`modelgen.trajectory.allpairs`,
``index=False``) in the same run, and the two results are compared (they must be identical). Printed
per stage: calls, seconds with the index, seconds over all pairs, and their ratio; then the case's
wall time, solver time and the share of the wall time spent outside the solver, as run (with the
index) and as it would have been with the all-pairs stages (the run's time outside the solver plus
the stages' extra seconds). ``--at-guess N ...``: the same stages, once each, on crossing traffic
of N at its straight-line initial guess, without solving (sizes whose solve would take too long
here). The last line sums the last solved case up:
``all pairs / index at crossing <N>: <r>x; outside the solver <a>% of the wall time (all pairs <b>%)``
(without one, the last guess: ``all pairs / index at crossing <N>'s guess: <r>x``).
``--smoke``: crossing traffic of 8. The machine is shared: compare ratios and shares, not seconds.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import numpy as np

from modelgen.scenarios.generators import build
from modelgen.trajectory import SolveOptions, allpairs, checks, problem, rounds, solve_scenario
from modelgen.trajectory.pipeline import initial_guesses

STAGES = ("near_pairs", "certification", "polynomial_violations", "separation")


def _peers() -> dict[str, tuple[Callable[..., Any], Callable[..., Any]]]:
    """Per stage: the pipeline's function (with the index) and its all-pairs peer."""
    return {
        "near_pairs": (rounds.near_pairs, allpairs.near_pairs),
        "certification": (rounds.certification, allpairs.certification),
        "polynomial_violations": (checks.polynomial_violations,
                                  lambda *args, **kw: checks.polynomial_violations(*args, **kw, index=False)),
        "separation": (checks.separation, lambda *args, **kw: checks.separation(*args, **kw, index=False)),
    }


def solve_recording(n: int, seed: int) -> tuple[Any, list[tuple[str, tuple, dict]]]:
    """Solve crossing traffic of ``n`` and record every call of the pairwise stages, in order."""
    calls: list[tuple[str, tuple, dict]] = []
    modules = {"near_pairs": rounds, "certification": rounds, "polynomial_violations": checks, "separation": checks}
    originals = {name: getattr(module, name) for name, module in modules.items()}

    def recorder(name: str) -> Callable[..., Any]:
        def call(*args: Any, **kw: Any) -> Any:
            calls.append((name, args, kw))
            return originals[name](*args, **kw)
        return call

    for name, module in modules.items():
        setattr(module, name, recorder(name))
    try:
        with tempfile.TemporaryDirectory(prefix="outside-solver-") as out:
            result = solve_scenario(build("crossing", n=n, seed=seed), SolveOptions(out_dir=out))
    finally:
        for name, module in modules.items():
            setattr(module, name, originals[name])
    return result, calls


def guess_calls(n: int, seed: int) -> list[tuple[str, tuple, dict]]:
    """The pairwise stages' calls of a round at the straight-line guess of crossing traffic of ``n``."""
    scenario = build("crossing", n=n, seed=seed)
    guesses = initial_guesses(scenario)
    skeleton = problem.build(scenario, pairs=np.zeros((0, 4)))
    pairs = rounds.near_pairs(skeleton, guesses, scenario.avoidance.initial_margin)
    prob = problem.build(scenario, pairs=pairs)
    return [("near_pairs", (skeleton, guesses, scenario.avoidance.initial_margin), {}),
            ("certification", (prob, guesses), {}),
            ("near_pairs", (prob, guesses, scenario.avoidance.margin), {}),
            ("polynomial_violations", (guesses, scenario.separation, scenario.obstacles, scenario.refinement.threshold), {}),
            ("separation", (guesses, scenario.separation), {})]


def compare(calls: list[tuple[str, tuple, dict]], repeat: int) -> tuple[dict, dict, dict]:
    """Seconds per stage with the index and with the all-pairs peer, and calls per stage; exits if outputs differ."""
    peers = _peers()
    indexed, brute, count = defaultdict(float), defaultdict(float), defaultdict(int)
    for name, call_args, kw in calls:
        mine, peer = peers[name]
        seconds, out = _timed(mine, call_args, kw, repeat)
        peer_seconds, peer_out = _timed(peer, call_args, kw, repeat)
        if not _same(out, peer_out):
            raise SystemExit(f"{name} differs from its all-pairs peer")
        indexed[name] += seconds
        brute[name] += peer_seconds
        count[name] += 1
    return indexed, brute, count


def table(indexed: dict, brute: dict, count: dict) -> tuple[float, float]:
    """Print the per-stage table; the totals with the index and over all pairs."""
    print(f"  {'stage':<22} {'calls':>5} {'index s':>9} {'all pairs s':>12} {'ratio':>7}")
    for name in STAGES:
        if count[name]:
            print(f"  {name:<22} {count[name]:>5} {indexed[name]:>9.3f} {brute[name]:>12.3f} "
                  f"{brute[name] / indexed[name]:>6.2f}x")
    total, total_brute = sum(indexed.values()), sum(brute.values())
    print(f"  {'all of them':<22} {sum(count.values()):>5} {total:>9.3f} {total_brute:>12.3f} {total_brute / total:>6.2f}x")
    return total, total_brute


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, rounds.Certification):
        return ((a.in_nlp, a.proved, a.certified) == (b.in_nlp, b.proved, b.certified)
                and np.array_equal(a.uncertified, b.uncertified))
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b)
    return a == b


def _timed(function: Callable[..., Any], args: tuple, kw: dict, repeat: int) -> tuple[float, Any]:
    best, out = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        out = function(*args, **kw)
        best = min(best, time.perf_counter() - start)
    return best, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--crossing", type=int, nargs="*", default=[100, 200], help="vehicles of the cases")
    parser.add_argument("--at-guess", type=int, nargs="*", default=[], help="vehicles of cases measured unsolved")
    parser.add_argument("--seed", type=int, default=0, help="seed of the crossing traffic")
    parser.add_argument("--repeat", type=int, default=1, help="timings per call (the best is kept)")
    parser.add_argument("--smoke", action="store_true", help="crossing traffic of 8: the smallest useful run")
    args = parser.parse_args()
    if args.smoke:
        args.crossing, args.at_guess = [8], [8]
    summary = ""
    for n in args.at_guess:
        indexed, brute, count = compare(guess_calls(n, args.seed), args.repeat)
        print(f"crossing traffic of {n} (seed {args.seed}) at its straight-line guess, not solved; "
              f"every stage identical to its peer")
        total, total_brute = table(indexed, brute, count)
        summary = f"all pairs / index at crossing {n}'s guess: {total_brute / total:.2f}x"
    for n in args.crossing:
        result, calls = solve_recording(n, args.seed)
        indexed, brute, count = compare(calls, args.repeat)
        print(f"crossing traffic of {n} (seed {args.seed}): {result.status}, {len(result.rounds)} rounds, "
              f"final NLP with {result.n_pair_intervals} interval pairs; every stage identical to its peer")
        total, total_brute = table(indexed, brute, count)
        wall, solver = result.wall_time_s, result.times.get("solve", 0.0)
        extra = total_brute - total
        share, share_brute = (wall - solver) / wall, (wall - solver + extra) / (wall + extra)
        print(f"  wall {wall:.1f} s, solver {solver:.1f} s; outside the solver: {share:.1%} of the "
              f"wall time as run, {share_brute:.1%} with the all-pairs stages")
        summary = (f"all pairs / index at crossing {n}: {total_brute / total:.2f}x; outside the solver {share:.1%} "
                   f"of the wall time (all pairs {share_brute:.1%})")
    print(summary)


if __name__ == "__main__":
    main()

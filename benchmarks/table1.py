"""Table I, each case repeated: median and spread of our solver time and pipeline time, and the
ratio of the paper's reported time to our median solver time.

    python benchmarks/table1.py [--repeat 5] [-- MODELGEN-SOLVE-ARGS...]

The paper's times were measured with AMPL + IPOPT on a 3.4 GHz quad-core desktop of about 2013;
ours on this machine, so the ratio says how far past the paper the whole stack is here, not a
like-for-like hardware comparison. Last line: ``Table I speedup vs paper (geometric mean): <n>x``.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from encounters import solve  # noqa: E402

from modelgen.report.table1 import CASES  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5, help="solves per case")
    parser.add_argument("solve_args", nargs=argparse.REMAINDER,
                        help="extra `modelgen solve` arguments after --, e.g. -- --dual-time-bound 5")
    args = parser.parse_args()
    extra = [a for a in args.solve_args if a != "--"]
    if extra:
        print(f"modelgen solve arguments: {' '.join(extra)}")
    ratios = []
    print(f"{'case':26} {'paper s':>8} {'solver median':>14} {'[min, max]':>18} {'pipeline median':>16} {'iters':>6} {'speedup':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        for case in CASES:
            runs = [solve(case.scenario, Path(tmp) / f"{case.scenario}-{i}", *extra) for i in range(args.repeat)]
            ok = [r for r in runs if r["status"] == "solved"]
            if not ok:
                print(f"{case.label:26} failed: {runs[0].get('message', '')[:80]}")
                continue
            solver = np.array([r["solver_time_s"] for r in ok])
            pipeline = np.array([r["pipeline_time_s"] for r in ok])
            med = float(np.median(solver))
            ratio = case.paper_time_s / med if case.paper_time_s else None
            if ratio:
                ratios.append(ratio)
            print(f"{case.label[:26]:26} {case.paper_time_s or float('nan'):8.3f} {med:14.3f} "
                  f"{f'[{solver.min():.3f}, {solver.max():.3f}]':>18} {float(np.median(pipeline)):16.3f} "
                  f"{ok[0]['iterations']:6d} {f'{ratio:.1f}x' if ratio else '–':>8}"
                  + ("" if len(ok) == len(runs) else f"  ({len(runs) - len(ok)} of {len(runs)} runs failed)"), flush=True)
    geo = float(np.exp(np.mean(np.log(ratios)))) if ratios else float("nan")
    print(f"worst case speedup vs paper: {min(ratios):.1f}x" if ratios else "no case solved")
    print(f"Table I speedup vs paper (geometric mean): {geo:.1f}x")


if __name__ == "__main__":
    main()

"""Scaling: rings of 2-20 vehicles swapping sides, and 7-30 evaluation points, with variables,
constraints, build / write / solve times and how they grow (log-log slope against the number of
vehicles or evaluation points). States the largest case that solves in under a minute.

    python benchmarks/scaling.py [--vehicles 2 4 8 12 16 20] [--eval-points 7 10 15 20 30] [--timeout 120]

The vehicle sweep uses 7 evaluation points; the evaluation-point sweep uses 4 vehicles.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from encounters import ring, solve, write  # noqa: E402


def _row(label: str, r: dict) -> str:
    t = r.get("times", {})
    return (f"{label:18} {r.get('status', 'error'):>9} {r.get('n_vars', 0):8d} {r.get('n_cons', 0):9d} "
            f"{t.get('build') or float('nan'):8.3f} {t.get('write') or float('nan'):8.3f} "
            f"{r.get('solver_time_s') or float('nan'):9.3f} {r.get('iterations') or 0:6d} "
            f"{r.get('min_separation_ratio') or float('nan'):6.3f}")


def _slope(xs: list[float], ys: list[float]) -> float:
    ok = [(x, y) for x, y in zip(xs, ys) if y and y > 0]
    if len(ok) < 2:
        return float("nan")
    lx, ly = np.log([x for x, _ in ok]), np.log([y for _, y in ok])
    return float(np.polyfit(lx, ly, 1)[0])


def sweep(label: str, values: list[int], make, tmp: Path, timeout: float) -> list[tuple[int, dict]]:
    print(f"\n{label}")
    print(f"{'case':18} {'status':>9} {'vars':>8} {'cons':>9} {'build s':>8} {'write s':>8} {'solver s':>9} {'iters':>6} {'sep':>6}")
    rows = []
    for v in values:
        name = f"{label.split()[0]}_{v}"
        r = solve(write(make(v), tmp / f"{name}.json"), tmp / name, "--timeout", str(timeout))
        rows.append((v, r))
        print(_row(name, r), flush=True)
    solved = [(v, r) for v, r in rows if r.get("status") == "solved"]
    for key, what in (("n_cons", "constraints"), ("solver_time_s", "solver time")):
        xs = [v for v, _ in solved]
        ys = [r[key] for _, r in solved]
        print(f"  growth of {what}: ~ {label.split()[0]}^{_slope(xs, ys):.2f}")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--vehicles", type=int, nargs="+", default=[2, 4, 8, 12, 16, 20])
    parser.add_argument("--eval-points", type=int, nargs="+", default=[7, 10, 15, 20, 30])
    parser.add_argument("--timeout", type=float, default=120.0, help="wall-clock limit per solve, seconds")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        by_vehicles = sweep("vehicles (7 evaluation points)", args.vehicles, lambda n: ring(n), Path(tmp), args.timeout)
        by_points = sweep("evaluation-points (4 vehicles)", args.eval_points, lambda ne: ring(4, ne), Path(tmp), args.timeout)
    fast = []
    for sweep_name, rows in (("vehicles", by_vehicles), ("evaluation points", by_points)):
        for v, r in rows:
            if r.get("status") == "solved" and r.get("pipeline_time_s", np.inf) < 60:
                fast.append((r["n_vars"], f"{sweep_name} = {v}", r["solver_time_s"]))
    if fast:
        n_vars, name, t = max(fast)
        print(f"largest case solved in under a minute: {name} ({n_vars} variables, solver {t:.1f} s)")
    else:
        print("no case solved in under a minute")


if __name__ == "__main__":
    main()

"""Build and write a large avoidance-style model with modelgen and with Pyomo, side by side.

The model: 200,000 bilinear separating-hyperplane constraints
``y·(r_a − r_b) + y_t·(c_a·T_a − c_b·T_b) ≥ 1`` and 200,000 polar-set constraints
``y_1² + y_2² ≤ 1``, over random vehicle/evaluation-point pairs (seeded). Each tool runs in its
own subprocess so that peak memory (VmHWM) is its own; the tools alternate, ``--repeat`` times, and
the medians are reported. Prints build time, write time, file size, peak memory and the ratios; the
last line is ``build+write speedup vs Pyomo: <number>x``.

    python benchmarks/nl_write.py [--n 200000] [--repeat 3] [--out DIR] [--smoke]

``--smoke`` is 2,000 constraints per family, one run per tool (explicit flags win).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

VEHICLES, POINTS = 40, 30
SMOKE = {"n": 2000, "repeat": 1}


def instance(n: int, seed: int = 1):
    """Random interval pairs: vehicles a != b and evaluation points k, j for each constraint."""
    rng = np.random.default_rng(seed)
    a = rng.integers(0, VEHICLES, n)
    b = (a + rng.integers(1, VEHICLES, n)) % VEHICLES
    return a, b, rng.integers(0, POINTS, n), rng.integers(0, POINTS, n), np.linspace(0.0, 1.0, POINTS)


def run_modelgen(n: int, stub: Path) -> dict:
    import modelgen as mg

    a, b, k, j, c = instance(n)
    t0 = time.perf_counter()
    m = mg.Model("avoidance")
    r = m.var("r", (VEHICLES, POINTS, 2), init=0.5)
    T = m.var("T", VEHICLES, lb=0.1, ub=10.0, init=1.0)
    y = m.var("y", (n, 2), init=0.1)
    yt = m.var("yt", n, init=0.1)
    m.minimize(mg.sum(T))
    m.subject_to("sep", mg.sum(y * (r[a, k] - r[b, j]), axis=1) + yt * (c[k] * T[a] - c[j] * T[b]) >= 1)
    m.subject_to("polar", y[:, 0] ** 2 + y[:, 1] ** 2 <= 1)
    t1 = time.perf_counter()
    mg.write_nl(m, stub, names=False)
    t2 = time.perf_counter()
    return {"build_s": t1 - t0, "write_s": t2 - t1, "path": str(stub.with_suffix(".nl"))}


def run_pyomo(n: int, stub: Path) -> dict:
    import pyomo.environ as pyo

    a, b, k, j, c = instance(n)
    a, b, k, j, c = a.tolist(), b.tolist(), k.tolist(), j.tolist(), c.tolist()
    t0 = time.perf_counter()
    m = pyo.ConcreteModel()
    m.V, m.P, m.D, m.N = pyo.RangeSet(0, VEHICLES - 1), pyo.RangeSet(0, POINTS - 1), pyo.RangeSet(0, 1), pyo.RangeSet(0, n - 1)
    m.r = pyo.Var(m.V, m.P, m.D, initialize=0.5)
    m.T = pyo.Var(m.V, bounds=(0.1, 10.0), initialize=1.0)
    m.y = pyo.Var(m.N, m.D, initialize=0.1)
    m.yt = pyo.Var(m.N, initialize=0.1)
    m.obj = pyo.Objective(expr=sum(m.T[v] for v in m.V))
    m.sep = pyo.Constraint(m.N, rule=lambda m, i: sum(m.y[i, d] * (m.r[a[i], k[i], d] - m.r[b[i], j[i], d]) for d in m.D)
                           + m.yt[i] * (c[k[i]] * m.T[a[i]] - c[j[i]] * m.T[b[i]]) >= 1)
    m.polar = pyo.Constraint(m.N, rule=lambda m, i: m.y[i, 0] ** 2 + m.y[i, 1] ** 2 <= 1)
    t1 = time.perf_counter()
    path = stub.with_suffix(".nl")
    m.write(str(path), format="nl", io_options={"symbolic_solver_labels": False})
    t2 = time.perf_counter()
    return {"build_s": t1 - t0, "write_s": t2 - t1, "path": str(path)}


def peak_rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def child(tool: str, n: int, stub: str) -> None:
    result = (run_modelgen if tool == "modelgen" else run_pyomo)(n, Path(stub))
    result["peak_mb"] = peak_rss_mb()
    result["size_mb"] = os.path.getsize(result["path"]) / 1e6
    print(json.dumps(result))


def measure(tool: str, n: int, out: Path) -> dict:
    stub = out / tool
    proc = subprocess.run([sys.executable, __file__, "--child", tool, "--n", str(n), "--stub", str(stub)],
                          capture_output=True, text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def parse_arguments() -> argparse.Namespace:
    """The command line; ``--smoke`` replaces the size defaults with ``SMOKE``."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=200_000, help="constraints per family")
    parser.add_argument("--out", type=Path, default=None, help="folder for the written files (default: a temporary one)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per tool, interleaved; medians are reported")
    parser.add_argument("--smoke", action="store_true", help="2,000 constraints per family, once: the smallest useful run")
    parser.add_argument("--child", choices=("modelgen", "pyomo"), help=argparse.SUPPRESS)
    parser.add_argument("--stub", help=argparse.SUPPRESS)
    known, _ = parser.parse_known_args()
    if known.smoke:
        parser.set_defaults(**SMOKE)
    return parser.parse_args()


def main() -> None:
    args = parse_arguments()
    if args.child:
        child(args.child, args.n, args.stub)
        return
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        print(f"model: {args.n} bilinear + {args.n} quadratic constraints, {VEHICLES} vehicles x {POINTS} points", flush=True)
        runs: dict[str, list[dict]] = {"modelgen": [], "pyomo": []}
        for i in range(args.repeat):
            for tool in runs:
                print(f"run {i + 1}/{args.repeat}: {tool} ...", flush=True)
                runs[tool].append(measure(tool, args.n, out))
        results = {tool: {key: float(np.median([r[key] for r in rs])) for key in ("build_s", "write_s", "size_mb", "peak_mb")}
                   for tool, rs in runs.items()}
    print(f"medians of {args.repeat} runs")
    print(f"{'tool':10} {'build s':>9} {'write s':>9} {'total s':>9} {'file MB':>9} {'peak MB':>9}")
    for tool, r in results.items():
        print(f"{tool:10} {r['build_s']:9.2f} {r['write_s']:9.2f} {r['build_s'] + r['write_s']:9.2f} {r['size_mb']:9.1f} {r['peak_mb']:9.0f}")
    mg, po = results["modelgen"], results["pyomo"]
    print(f"build speedup: {po['build_s'] / mg['build_s']:.1f}x, write speedup: {po['write_s'] / mg['write_s']:.1f}x")
    print(f"peak memory ratio modelgen/Pyomo: {mg['peak_mb'] / po['peak_mb']:.2f}")
    print(f"build+write speedup vs Pyomo: {(po['build_s'] + po['write_s']) / (mg['build_s'] + mg['write_s']):.1f}x")


if __name__ == "__main__":
    main()

"""JuMP's benchmark models (clnlbeam, lqcp, facility, AC OPF) built and written by modelgen and by
Pyomo, side by side, then both files solved by our driver.

    python benchmarks/peer_models.py [--models clnlbeam lqcp facility opf] [--sizes small|large|both]
                                     [--repeat 3] [--no-solve] [--solve-repeat 1] [--solve-timeout 600]
                                     [--out DIR] [--smoke]

The modelgen models are ``modelgen/examples/<model>.py``; the Pyomo ones
``benchmarks/peer_models_pyomo.py``, written as Pyomo's ``examples/performance/jump/`` files write
them. Each build + write runs in its own process (Pyomo's default ``.nl`` writer, no names; ours
with ``names=False``), the two tools alternating which goes first, ``--repeat`` times; medians are
reported, with the peak memory of the process (VmHWM), the file's size and its header's
variable and constraint counts. Then the bundled driver (its defaults: MUMPS) solves each file
``--solve-repeat`` times, interleaved: status, iterations, objective (our evaluator on the returned
point) and Ipopt's CPU time (median). The OPF data are read from ``../shared/peer-data/opf/``
relative to the repository; OPF is skipped, saying so, when they are absent. ``--smoke`` runs one
small size per model (smaller than the table's), once. The last line compares the ratios at the
largest size run of each model with the targets: ``targets met: <k> of <n> (...)``.
"""
from __future__ import annotations

import argparse
import functools
import importlib
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

REPO = Path(__file__).resolve().parents[1]
OPF_DATA = REPO / ".." / "shared" / "peer-data" / "opf"
TOOLS = ("modelgen", "pyomo")


@dataclass(frozen=True)
class Benchmark:
    """A model, its size parameter's name, the table's two sizes, the smoke size and its build+write target."""

    name: str
    parameter: str
    sizes: tuple[int, int]
    smoke: int
    speed_target: float


BENCHMARKS = {b.name: b for b in (
    Benchmark("clnlbeam", "N", (5_000, 50_000), 500, 20.0),
    Benchmark("lqcp", "n", (500, 1_000), 40, 50.0),
    Benchmark("facility", "G", (25, 50), 4, 50.0),
    Benchmark("opf", "buses", (662, 6_620), 662, 20.0),
)}
SIZE_TARGET, SOLVE_TARGET = 1.1, 1.0
SMOKE = {"repeat": 1, "sizes": "smoke"}


def builder(tool: str, model: str) -> Callable[[int], Any]:
    """The function building ``model`` with ``tool`` from its size, imported before any timing starts."""
    if tool == "modelgen":
        build = importlib.import_module(f"modelgen.examples.{model}").build
        importlib.import_module("modelgen.model.model")   # modelgen loads its modules on first use
        importlib.import_module("modelgen.nl.writer")
    else:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import peer_models_pyomo

        build = getattr(peer_models_pyomo, model)
    return functools.partial(build, OPF_DATA) if model == "opf" else build


def peak_rss_mb() -> float:
    """This process's peak resident memory, MB. VmHWM starts afresh at exec; ``ru_maxrss`` does not,
    so a child would report its parent's peak whenever that was higher."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def header_counts(path: Path) -> tuple[int, int]:
    """Variables and constraints from the second line of an ``.nl`` header."""
    with open(path, "rb") as f:
        f.readline()
        words = f.readline().split()
    return int(words[0]), int(words[1])


def child(tool: str, model: str, size: int, path: Path) -> None:
    """Build and write one model with one tool; print the measurements as one JSON line."""
    build = builder(tool, model)
    start = time.perf_counter()
    built = build(size)
    middle = time.perf_counter()
    if tool == "modelgen":
        import modelgen as mg

        mg.write_nl(built, path.with_suffix(""), names=False)
    else:
        built.write(str(path), format="nl")
    end = time.perf_counter()
    n_vars, n_cons = header_counts(path)
    print(json.dumps({"build_s": middle - start, "write_s": end - middle, "size_mb": path.stat().st_size / 1e6,
                      "peak_mb": peak_rss_mb(),
                      "n_vars": n_vars, "n_cons": n_cons}))


def measure(tool: str, model: str, size: int, path: Path) -> dict:
    """One build + write in a fresh process; raises with the child's error output when it fails."""
    run = subprocess.run([sys.executable, __file__, "--child", tool, model, str(size), str(path)],
                         capture_output=True, text=True, cwd=REPO)
    if run.returncode != 0:
        raise RuntimeError(f"{tool} {model} {size} failed:\n{run.stderr.strip()[-1500:]}")
    return json.loads(run.stdout.strip().splitlines()[-1])


def solve(path: Path, timeout: float) -> dict:
    """Our driver on one file: status, iterations, objective and Ipopt's CPU seconds."""
    from modelgen.solvers import solve_nl

    with open(os.devnull, "w") as log:
        result = solve_nl(path, timeout=timeout, log=log)
    return {"status": result.status.word, "iterations": result.iterations, "objective": result.objective,
            "solver_s": result.solver_time_s}


def median(runs: list[dict], key: str) -> float:
    values = [r[key] for r in runs if r[key] is not None]
    return float(np.median(values)) if values else math.nan


def relative_difference(a: float | None, b: float | None) -> float:
    if a is None or b is None:
        return math.nan
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


def run_size(benchmark: Benchmark, size: int, args: argparse.Namespace, out: Path) -> dict | None:
    """Measure one model at one size with both tools and print its block; None when a tool failed."""
    label = f"{benchmark.name} {benchmark.parameter}={size:,}"
    paths = {tool: out / f"{benchmark.name}_{size}_{tool}.nl" for tool in TOOLS}
    runs: dict[str, list[dict]] = {tool: [] for tool in TOOLS}
    for i in range(args.repeat):
        for tool in (TOOLS if i % 2 == 0 else TOOLS[::-1]):
            print(f"{label}: run {i + 1}/{args.repeat} {tool} ...", flush=True)
            try:
                runs[tool].append(measure(tool, benchmark.name, size, paths[tool]))
            except RuntimeError as error:
                print(f"{label}: {error}", flush=True)
                return None
    row = {tool: {key: median(rs, key) for key in ("build_s", "write_s", "size_mb", "peak_mb")} for tool, rs in runs.items()}
    for tool in TOOLS:
        row[tool]["total_s"] = row[tool]["build_s"] + row[tool]["write_s"]
        row[tool]["n_vars"], row[tool]["n_cons"] = runs[tool][-1]["n_vars"], runs[tool][-1]["n_cons"]
    print(f"\n{label}, medians of {args.repeat} runs")
    print(f"  {'tool':9} {'build s':>9} {'write s':>9} {'b+w s':>9} {'peak MB':>8} {'.nl MB':>8} {'variables':>10} {'constraints':>12}")
    for tool in TOOLS:
        r = row[tool]
        print(f"  {tool:9} {r['build_s']:9.3f} {r['write_s']:9.3f} {r['total_s']:9.3f} {r['peak_mb']:8.0f} "
              f"{r['size_mb']:8.2f} {r['n_vars']:10,} {r['n_cons']:12,}")
    ours, theirs = row["modelgen"], row["pyomo"]
    row["speed"] = theirs["total_s"] / ours["total_s"]
    row["size"] = ours["size_mb"] / theirs["size_mb"]
    row["counts"] = (ours["n_vars"], ours["n_cons"]) == (theirs["n_vars"], theirs["n_cons"])
    print(f"  build+write Pyomo/modelgen {row['speed']:.1f}x; .nl ours/Pyomo's {row['size']:.2f}; "
          f"counts {'the same' if row['counts'] else 'differ'}", flush=True)
    if not args.no_solve:
        solves: dict[str, list[dict]] = {tool: [] for tool in TOOLS}
        for i in range(args.solve_repeat):
            for tool in (TOOLS if i % 2 == 0 else TOOLS[::-1]):
                solves[tool].append(solve(paths[tool], args.solve_timeout))
        print(f"  {'driver on':14} {'status':>8} {'iter':>5} {'objective':>22} {'Ipopt CPU s':>12}")
        for tool, file in zip(TOOLS, ("our file", "Pyomo's file")):
            last = solves[tool][-1]
            row[tool]["solve"] = {**last, "solver_s": median(solves[tool], "solver_s")}
            objective = "" if last["objective"] is None else f"{last['objective']:.15g}"
            print(f"  {file:14} {last['status']:>8} {last['iterations'] or 0:5d} {objective:>22} "
                  f"{row[tool]['solve']['solver_s']:12.3f}")
        a, b = row["modelgen"]["solve"], row["pyomo"]["solve"]
        row["statuses"] = f"{a['status']} / {b['status']}"
        row["both_solved"] = a["status"] == b["status"] == "solved"
        row["solve"] = a["solver_s"] / b["solver_s"] if b["solver_s"] else math.nan
        row["same_iterations"] = a["iterations"] == b["iterations"]
        row["objective_difference"] = relative_difference(a["objective"], b["objective"])
        if row["both_solved"]:
            print(f"  driver time ours/Pyomo's {row['solve']:.2f}x (median of {args.solve_repeat}); iterations "
                  f"{'the same' if row['same_iterations'] else 'differ'}; objectives differ by "
                  f"{row['objective_difference']:.1e} (relative)", flush=True)
        else:
            print(f"  not both solved ({row['statuses']}): no time ratio", flush=True)
    return row


def summary(rows: dict[str, dict]) -> str:
    """The targets, checked at the largest size run of each model."""
    met, checked, speeds, sizes, solves = 0, 0, [], [], []
    for name, row in rows.items():
        target = BENCHMARKS[name].speed_target
        checked += 2
        met += row["speed"] >= target
        met += row["size"] <= SIZE_TARGET and row["counts"]
        speeds.append(f"{name} {row['speed']:.1f}x (>= {target:.0f}x)")
        sizes.append(f"{name} {row['size']:.2f}{'' if row['counts'] else ', counts differ'}")
        if "solve" in row:
            checked += 1
            if not row["both_solved"]:
                solves.append(f"{name} {row['statuses']}")
                continue
            met += row["solve"] <= SOLVE_TARGET and row["same_iterations"] and row["objective_difference"] <= 1e-8
            solves.append(f"{name} {row['solve']:.2f}x{'' if row['same_iterations'] else ', iterations differ'}"
                          f"{'' if row['objective_difference'] <= 1e-8 else ', objectives differ'}")
    parts = [f"build+write Pyomo/modelgen: {', '.join(speeds)}",
             f".nl size ours/Pyomo's (<= {SIZE_TARGET}, same counts): {', '.join(sizes)}"]
    if solves:
        parts.append(f"driver time ours/Pyomo's (<= {SOLVE_TARGET:.1f}x, same iterations, objectives to 1e-8): "
                     f"{', '.join(solves)}")
    return f"targets met: {met} of {checked} ({'; '.join(parts)})"


def parse_arguments() -> argparse.Namespace:
    """The command line; ``--smoke`` replaces the size and repeat defaults with ``SMOKE``."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--models", nargs="+", choices=list(BENCHMARKS), default=list(BENCHMARKS), help="only these models")
    parser.add_argument("--sizes", choices=("small", "large", "both", "smoke"), default="both",
                        help="the table's smaller size, its larger one, or both (smoke: the smoke run's size)")
    parser.add_argument("--repeat", type=int, default=3, help="build+write runs per tool, interleaved; medians are reported")
    parser.add_argument("--no-solve", action="store_true", help="only build and write")
    parser.add_argument("--solve-repeat", type=int, default=1, help="solves per file, interleaved; the median time is reported")
    parser.add_argument("--solve-timeout", type=float, default=600.0, help="wall-clock limit per solve, seconds")
    parser.add_argument("--out", type=Path, help="keep the written files in DIR (default: a temporary folder)")
    parser.add_argument("--smoke", action="store_true", help="one small size per model, once: the smallest useful run")
    parser.add_argument("--child", nargs=4, metavar=("TOOL", "MODEL", "SIZE", "PATH"), help=argparse.SUPPRESS)
    known, _ = parser.parse_known_args()
    if known.smoke:
        parser.set_defaults(**SMOKE)
    return parser.parse_args()


def sizes_of(benchmark: Benchmark, which: str) -> list[int]:
    return {"small": [benchmark.sizes[0]], "large": [benchmark.sizes[1]], "both": list(benchmark.sizes),
            "smoke": [benchmark.smoke]}[which]


def main() -> None:
    args = parse_arguments()
    if args.child:
        tool, model, size, path = args.child
        child(tool, model, int(size), Path(path))
        return
    rows: dict[str, dict] = {}
    failed = False
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        for name in args.models:
            benchmark = BENCHMARKS[name]
            if name == "opf" and not all((OPF_DATA / f"IEEE{n}.{kind}").is_file()
                                         for n in sizes_of(benchmark, args.sizes) for kind in ("bus", "branch")):
                print(f"opf: skipped, its data are not in {OPF_DATA.resolve()} "
                      "(IEEE<n>.bus and IEEE<n>.branch, see the README beside that folder)", flush=True)
                continue
            for size in sizes_of(benchmark, args.sizes):
                row = run_size(benchmark, size, args, out)
                if row is None:
                    failed = True
                else:
                    rows[name] = row
    print(summary(rows))
    if failed:
        sys.exit(1)


if __name__ == "__main__":
    main()

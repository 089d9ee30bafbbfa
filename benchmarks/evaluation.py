"""Evaluation time per call of our driver against another build of it, on the same .nl files.

The files: Table I cases 1-3 in the paper's setting (written here by the pipeline, as `modelgen solve
table1_caseN --paper` writes them) and corpus files. Both drivers solve each file ``--repeat`` times,
interleaved, with the trajectory default ``linear_solver=ldlt`` on Table I and Ipopt's defaults on the
corpus; from ``--stats`` the best time per call of constraints, Jacobian and Hessian is kept, and
printed with its ratio ours / baseline, beside iterations and objectives.

    python benchmarks/evaluation.py (--baseline-commit COMMIT | --baseline-driver PATH) [--repeat 3]
                                    [--files marine.nl ...] [--smoke]

``--baseline-commit`` builds ``solver_bin`` of that commit of this repository in a temporary folder
(``make bin/ipopt``); ``--baseline-driver`` takes a built one. ``--smoke``: Table I case 1 once, our
driver against itself. The last line is
``Table I case 3 per call, ours / baseline: constraints <r>x, Jacobian <r>x, Hessian <r>x``.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from modelgen.trajectory import SolveOptions, solve_scenario

REPO = Path(__file__).resolve().parents[1]
DRIVER = REPO / "solver_bin" / "bin" / "ipopt"
CORPUS = REPO / ".." / "shared" / "nl-corpus"
CORPUS_FILES = ["marine.nl", "elec100.nl", "srosenbr.nl", "mancino.nl", "camshape100.nl", "chain100.nl"]
TABLE1 = ["table1_case1", "table1_case2", "table1_case3"]
PARTS = {"g": "constraints", "jac": "Jacobian", "hess": "Hessian"}
SMOKE = {"repeat": 1, "files": [], "cases": TABLE1[:1]}


def parse_arguments() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    base = parser.add_mutually_exclusive_group()
    base.add_argument("--baseline-commit", help="a commit of this repository whose driver is built and timed")
    base.add_argument("--baseline-driver", type=Path, help="a built driver to time beside ours")
    parser.add_argument("--repeat", type=int, default=3, help="solves per file and driver (the best is kept)")
    parser.add_argument("--files", nargs="*", default=CORPUS_FILES, help="files of the corpus to run")
    parser.add_argument("--smoke", action="store_true", help="Table I case 1 once, our driver against itself")
    parser.set_defaults(cases=TABLE1)
    known, _ = parser.parse_known_args()
    if known.smoke:
        parser.set_defaults(**SMOKE)
    args = parser.parse_args()
    if not (args.smoke or args.baseline_commit or args.baseline_driver):
        parser.error("give --baseline-commit or --baseline-driver (or --smoke)")
    return args


def build_baseline(commit: str, folder: Path) -> Path:
    """``solver_bin`` of ``commit``, extracted into ``folder`` and built there; the path of its driver."""
    archive = subprocess.run(["git", "-C", str(REPO), "archive", commit, "solver_bin"], capture_output=True,
                             check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    print(f"building the driver of {commit} ...", flush=True)
    build = subprocess.run(["make", "-j2", "bin/ipopt"], cwd=folder / "solver_bin", capture_output=True, text=True)
    if build.returncode != 0:
        sys.exit(f"the driver of {commit} did not build:\n{build.stderr[-2000:]}")
    return folder / "solver_bin" / "bin" / "ipopt"


def table1_file(name: str, folder: Path) -> Path:
    """The case's ``.nl`` in the paper's setting, as ``modelgen solve NAME --paper`` writes it."""
    outcome = solve_scenario(name, SolveOptions(out_dir=folder / name, paper=True))
    return Path(outcome.files["nl"])


def timed(driver: Path, nl: Path, options: list[str], folder: Path) -> dict:
    """One solve of ``nl`` by ``driver`` in ``folder``: iterations, objective and milliseconds per call."""
    folder.mkdir(parents=True, exist_ok=True)
    local = folder / nl.name
    if not local.exists():
        shutil.copyfile(nl, local)
    stats = folder / f"{nl.stem}.stats.json"
    stats.unlink(missing_ok=True)
    run = subprocess.run([str(driver), str(local), "-AMPL", "sb=yes", "print_level=0", "max_iter=3000", *options,
                          f"--stats={stats}"], capture_output=True, text=True)
    if run.returncode != 0 or not stats.exists():
        raise RuntimeError(f"{driver} on {nl.name}: {run.stderr[-1000:]}")
    data = json.loads(stats.read_text())
    calls = {part: 1e3 * data[f"t_{part}"] / data[f"n_{part}"] if data[f"n_{part}"] else None for part in PARTS}
    return {"iterations": data["iterations"], "objective": data["objective"], **calls}


def best_of(runs: list[dict]) -> dict:
    best = dict(runs[0])
    for part in PARTS:
        values = [run[part] for run in runs if run[part] is not None]
        best[part] = min(values) if values else None
    return best


def main() -> None:
    args = parse_arguments()
    with tempfile.TemporaryDirectory(prefix="modelgen-evaluation-") as scratch:
        work = Path(scratch)
        if not os.access(DRIVER, os.X_OK):
            sys.exit(f"{DRIVER} is not built: run `bash solver_bin/setup.sh`")
        if args.baseline_commit:
            baseline = build_baseline(args.baseline_commit, work)
        elif args.baseline_driver:
            baseline = args.baseline_driver.resolve()
        else:   # --smoke: our driver against itself
            baseline = DRIVER
        if not os.access(baseline, os.X_OK):
            sys.exit(f"{baseline} is not an executable driver")
        files = [(table1_file(name, work), ["linear_solver=ldlt"]) for name in args.cases]
        files += [(CORPUS / name, []) for name in args.files if (CORPUS / name).exists()]
        drivers = {"ours": DRIVER, "baseline": baseline}
        runs: dict[tuple[str, str], list[dict]] = {}
        for _ in range(args.repeat):
            for nl, options in files:
                for label, driver in drivers.items():
                    runs.setdefault((nl.name, label), []).append(timed(driver, nl, options, work / label))
        ratios = {}
        print(f"{'file':18} {'driver':9} {'iter':>5} {'objective':>16} " + " ".join(f"{PARTS[p]:>20}" for p in PARTS))
        for nl, _ in files:
            base = best_of(runs[(nl.name, "baseline")])
            for label in drivers:
                best = best_of(runs[(nl.name, label)])
                cells = []
                for part in PARTS:
                    if best[part] is None:
                        cells.append(f"{'-':>20}")
                        continue
                    ratio = best[part] / base[part] if base[part] else float("nan")
                    if label == "ours":
                        ratios[(nl.stem, part)] = ratio
                    cells.append(f"{best[part]:9.3f} ms {ratio:5.2f}x")
                print(f"{nl.name:18} {label:9} {best['iterations']:5d} {best['objective']:16.10g} " + " ".join(cells))
        last = args.cases[-1]
        print(f"Table I case {last[-1]} per call, ours / baseline: "
              + ", ".join(f"{PARTS[p]} {ratios[(last, p)]:.2f}x" for p in PARTS))


if __name__ == "__main__":
    main()

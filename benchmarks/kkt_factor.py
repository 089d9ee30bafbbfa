"""Ipopt's KKT matrices of large trajectory problems, factorized offline by ldlt, MUMPS, SPRAL and PARDISO.

The matrices: the pipeline's first round of crossing traffic (``generators.crossing(n, seed=0)``)
and of a ring, in its default setting, with the driver's ``kkt_dump`` writing the ``--at``-th
factorization of that round (the round's iteration limit is set to ``--at``, which ends the
pipeline there; ``--dump-time`` seconds bound it). Each matrix is then factorized by
``solver_bin/bin/kktfactor`` with every solver and ordering below, in a process of its own, best of
``--repeat``: MUMPS (Debian's sequential build, no METIS) on one core; ``ldlt`` (``ldlt_threads``),
SPRAL SSIDS (``cmeel-spral``) and MKL PARDISO (``mkl``, symmetric indefinite) on 1 and 2 threads.
``ldlt`` chooses its order on the round's first matrix and factorizes the dumped one in that order,
as in a solve (the first factorization decides which diagonals are zero); ``ldlt*`` is the same
with the order chosen on the dumped matrix itself, which a solve does not do.

Per matrix and solver: the analysis and the numeric factorization seconds (the second
factorization of the analysed pattern, which Ipopt repeats every iteration), their ratio to the
faster of ``ldlt``'s two orderings on one thread, measured in the same run, the entries of L (with D), the negative eigenvalues
less the constraints (0 when the inertia is that of a regular KKT system; every solver that
factorizes accurately finds the same number) and the relative residual of one solve without
refinement.

    python benchmarks/kkt_factor.py [--cases crossing_100 crossing_200 crossing_400 ring_50] [--at 10]
                                    [--repeat 3] [--work DIR] [--dump-time 60] [--smoke]

The last line is ``fastest numeric factorization: <solver> on <k> of <n> matrices; best other / ldlt
(geometric mean, where ldlt factorizes): <r>x`` (``ldlt*`` is not counted). ``--smoke``: crossing
traffic of 4, factorization 3, once, in a temporary folder (explicit flags win).
"""
from __future__ import annotations

import argparse
import glob
import json
import math
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

from modelgen.scenarios.generators import build as generate
from modelgen.trajectory import SolveOptions
from modelgen.trajectory.pipeline import solve_scenario

REPO = Path(__file__).resolve().parents[1]
KKTFACTOR = REPO / "solver_bin" / "bin" / "kktfactor"
CASES = ["crossing_100", "crossing_200", "crossing_400", "ring_50"]
# (solver, ordering, threads); MUMPS is sequential here
CONFIGURATIONS = ([("ldlt", o, t) for t in (1, 2) for o in ("metis", "amd")]
                  + [("ldlt*", o, 1) for o in ("metis", "amd")]
                  + [("mumps", o, 1) for o in ("amd", "amf", "pord", "scotch")]
                  + [(s, o, t) for t in (1, 2) for s, orders in (("spral", ("metis", "amd", "matching")),
                                                                ("pardiso", ("metis", "amd"))) for o in orders])
REFERENCES = [("ldlt", "metis", 1), ("ldlt", "amd", 1)]   # ratios are to the faster of the two, on one thread


def parse_arguments() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", nargs="+", default=CASES, help="crossing_N and ring_N")
    parser.add_argument("--at", type=int, default=10, help="factorization of the first round to dump")
    parser.add_argument("--repeat", type=int, default=3, help="factorizations per solver, the best kept")
    parser.add_argument("--work", type=Path, default=REPO / "results" / "kkt_factor",
                        help="folder of the runs and dumps (dumps already there are used again)")
    parser.add_argument("--dump-time", type=float, default=60.0, help="seconds the pipeline runs per case")
    parser.add_argument("--smoke", action="store_true", help="crossing traffic of 4, factorization 3, once")
    known, _ = parser.parse_known_args()
    if known.smoke:
        parser.set_defaults(cases=["crossing_4"], at=3, repeat=1,
                            work=Path(tempfile.mkdtemp(prefix="kkt_factor_smoke_")))
    return parser.parse_args()


def libraries() -> dict[str, str]:
    """Where the SPRAL and MKL wheels put their shared libraries, as kktfactor's environment."""
    site = Path(sysconfig.get_paths()["purelib"])
    spral = site / "cmeel.prefix" / "lib" / "libspral.so"
    mkl = sorted(glob.glob(os.path.join(sys.prefix, "lib", "libmkl_rt.so*")))
    if not spral.exists() or not mkl:
        sys.exit("kkt_factor: SPRAL or MKL missing: install the bench extras (bash setup.sh)")
    return {"SPRAL_LIBRARY": str(spral), "MKL_LIBRARY": mkl[0],
            "LD_LIBRARY_PATH": os.path.join(sys.prefix, "lib"),
            "MKL_THREADING_LAYER": "GNU", "MKL_INTERFACE_LAYER": "LP64",
            "OMP_CANCELLATION": "TRUE", "OMP_PROC_BIND": "TRUE"}


def dump(case: str, at: int, work: Path, seconds: float) -> Path:
    """The dump of factorization ``at`` of the case's first round, made by the pipeline if missing
    (with the round's first factorization beside it, ``-1.kkt``)."""
    folder = work / case
    path = folder / f"{case}-{at}.kkt"
    if path.exists():
        return path
    folder.mkdir(parents=True, exist_ok=True)
    kind, n = case.rsplit("_", 1)
    scenario = generate(kind, n=int(n), **({"seed": 0} if kind == "crossing" else {}))
    # every iteration factorizes at least once, so the first round reaches factorization `at` by
    # iteration `at`, and its iteration limit ends the pipeline there
    options = {"linear_solver": "ldlt", "kkt_dump": str(folder / case), "kkt_dump_at": f"1,{at}", "max_iter": at}
    solve_scenario(scenario, SolveOptions(out_dir=folder / "run", solver_options=options, time_limit=seconds))
    if not path.exists():
        sys.exit(f"kkt_factor: {case}: the first round ended before factorization {at} or took more than "
                 f"{seconds:g} s to reach it (no {path})")
    return path


def factorize(path: Path, first: Path, solver: str, ordering: str, threads: int, repeat: int,
              env: dict[str, str]) -> dict:
    """One kktfactor run: its JSON line (``ldlt`` ordered on ``first``, ``ldlt*`` on ``path``)."""
    environment = {**os.environ, **env, "OMP_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads),
                   "OPENBLAS_NUM_THREADS": "1"}
    command = [str(KKTFACTOR), str(path), solver.rstrip("*"), ordering, str(repeat)]
    if solver == "ldlt":
        command.append(str(first))
    run = subprocess.run(command, capture_output=True, text=True, env=environment)
    if run.returncode != 0:
        return {"solver": solver, "ordering": ordering, "failed": run.stderr.strip()[-200:] or f"exit {run.returncode}"}
    return json.loads(run.stdout)


def table(case: str, rows: dict[tuple, dict]) -> list[str]:
    """The lines of one matrix's table."""
    reference = min((rows[c] for c in REFERENCES if rows[c].get("ok")), key=lambda r: r["factor_s"],
                    default={"ok": False, "factor_s": math.nan, "analyse_s": math.nan})
    first = next(iter(rows.values()))
    lines = [f"\n{case}: {first.get('n', '?')} rows, {first.get('entries_a', '?')} entries, "
             f"{first.get('constraints', '?')} constraints",
             f"{'solver':<8} {'order':<9} {'thr':>3} {'analyse s':>10} {'factor s':>10} {'factor/ldlt':>11} "
             f"{'a+f/ldlt':>9} {'entries L':>11} {'neg-m':>6} {'residual':>9}  note"]
    for (solver, ordering, threads), r in rows.items():
        if "failed" in r:
            lines.append(f"{solver:<8} {ordering:<9} {threads:>3}  failed: {r['failed']}")
            continue
        ratio = f"{r['factor_s'] / reference['factor_s']:.2f}x" if reference["ok"] else "-"
        total = (f"{(r['analyse_s'] + r['factor_s']) / (reference['analyse_s'] + reference['factor_s']):.2f}x"
                 if reference["ok"] else "-")
        negatives = r["negatives"] - r["constraints"] if r["negatives"] >= 0 else "-"
        residual = f"{r['residual']:.1e}" if r["residual"] >= 0 else "-"
        note = ("" if r["ok"] else "not factorized; ") + r["note"]
        lines.append(f"{solver:<8} {ordering:<9} {threads:>3} {r['analyse_s']:>10.4f} {r['factor_s']:>10.4f} "
                     f"{ratio:>11} {total:>9} {r['entries_l']:>11,} {negatives!s:>6} {residual:>9}  {note}")
    return lines


def main() -> None:
    args = parse_arguments()
    if not KKTFACTOR.exists():
        sys.exit(f"kkt_factor: {KKTFACTOR} missing: run bash solver_bin/setup.sh")
    env = libraries()
    winners, others = [], []
    for case in args.cases:
        path = dump(case, args.at, args.work, args.dump_time)
        first = path.with_name(f"{case}-1.kkt")
        rows = {c: factorize(path, first, *c, args.repeat, env) for c in CONFIGURATIONS}
        print("\n".join(table(f"{case}, factorization {args.at} of round 1", rows)), flush=True)
        good = {c: r for c, r in rows.items() if "failed" not in r and r["ok"] and c[0] != "ldlt*"}
        fastest = min(good, key=lambda c: good[c]["factor_s"])
        winners.append(fastest[0])
        ldlt = [good[c]["factor_s"] for c in REFERENCES if c in good]
        if ldlt:
            others.append(min(r["factor_s"] for c, r in good.items() if c[0] != "ldlt") / min(ldlt))
    counts = {s: winners.count(s) for s in set(winners)}
    leader = max(counts, key=counts.get) if counts else "none"
    mean = math.exp(sum(map(math.log, others)) / len(others)) if others else math.nan
    if args.smoke:
        shutil.rmtree(args.work, ignore_errors=True)
    print(f"\nfastest numeric factorization: {leader} on {counts.get(leader, 0)} of {len(winners)} matrices; "
          f"best other / ldlt (geometric mean, where ldlt factorizes): {mean:.2f}x")


if __name__ == "__main__":
    main()

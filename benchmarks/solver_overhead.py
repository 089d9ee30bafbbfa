"""Overhead of our AMPL driver (solver_bin/bin/ipopt) against CasADi's Ipopt on the same .nl files.

For the large files of ../shared/nl-corpus (marine, mancino, srosenbr, elec100) and a large model generated
with modelgen (tens of thousands of nonlinear constraints), side by side:
  * set-up: reading the file and building the derivative structure (ours: the driver's t_read + t_setup;
    CasADi: NlpBuilder.import_nl + nlpsol construction, which builds its derivative functions);
  * evaluation time per Ipopt iteration: time in f, g, grad f, Jacobian and Hessian evaluations divided by
    the iteration count (ours: timed inside the driver's TNLP; CasADi: its t_wall_nlp_* statistics).
Both solve with max_iter 3000 and otherwise default options (Debian's Ipopt 3.11.9 for us, CasADi's
bundled 3.14 for CasADi).  Ours is the best of --repeat runs (default 3), CasADi's the best of
--casadi-repeat runs (default 1: elec100 alone costs CasADi about 35 s).

    python benchmarks/solver_overhead.py [--repeat 3] [--casadi-repeat 1] [--files marine.nl ...]
                                         [--n-gen 20000] [--skip-casadi] [--smoke]

``--files`` picks corpus files (default the four above); ``--smoke`` is the generated model alone,
with 500 constraints, one run each (explicit flags win). The driver must be built
(``bash solver_bin/setup.sh``); this script does not build it. The last line is
``eval speedup vs CasADi (geometric mean): <number>x``.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DRIVER = REPO / "solver_bin" / "bin" / "ipopt"
CORPUS = REPO / ".." / "shared" / "nl-corpus"
CORPUS_FILES = ["marine.nl", "mancino.nl", "srosenbr.nl", "elec100.nl"]
SMOKE = {"repeat": 1, "files": [], "n_gen": 500}


def require_driver() -> None:
    """Stop with a hint when the driver is not built: a benchmark measures the driver, it does not build it."""
    if not os.access(DRIVER, os.X_OK):
        sys.exit(f"{DRIVER} is not built: run `bash solver_bin/setup.sh`")


def generate_model(path: Path, n: int) -> Path:
    """A discretised control problem: x[k+1] = x[k] + h (sin x[k] + u[k] exp(-x[k]^2/10)), n nonlinear
    equality constraints, 2n+1 variables, written by modelgen."""
    import numpy as np
    import modelgen as mg
    h = 1.0 / n
    m = mg.Model(f"gen{n}")
    x = m.var("x", shape=n + 1, lb=-10, ub=10, init=np.linspace(0, 1, n + 1))
    u = m.var("u", shape=n, lb=-2, ub=2, init=0.0)
    m.minimize(h * mg.sum(u ** 2) + h * mg.sum((x[1:] - 1) ** 2))
    m.subject_to("dyn", x[1:] - x[:-1] - h * (mg.sin(x[:-1]) + u * mg.exp(-x[:-1] ** 2 / 10)) == 0)
    m.subject_to("x0", x[0] == 0)
    nlmap = mg.write_nl(m, path.with_suffix(""), names=False)
    return Path(nlmap.nl_path)


def ours(nl: Path, repeat: int, workdir: Path) -> dict:
    best = None
    for k in range(repeat):
        stats = workdir / f"{nl.stem}.stats{k}.json"
        local = workdir / nl.name
        if not local.exists():
            os.symlink(nl.resolve(), local)
        r = subprocess.run([str(DRIVER), str(local), "-AMPL", "sb=yes", "max_iter=3000", "print_timing_statistics=yes",
                            f"--stats={stats}"], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(r.stderr)
        d = json.loads(stats.read_text())
        d["hessian_nnz"] = int(HESSIAN_NNZ.search(r.stdout).group(1))
        kkt, overall = (float(p.search(r.stdout).group(1)) for p in (KKT, OVERALL))
        d["kkt_share"] = kkt / overall if overall else math.nan
        d["per_call_ms"] = {part: 1e3 * d[f"t_{part}"] / max(1, d[f"n_{part}"]) for part in ("g", "jac", "hess")}
        best = _keep_best(best, d, d["t_read"] + d["t_setup"])
    return best


HESSIAN_NNZ = re.compile(r"Number of nonzeros in Lagrangian Hessian\.*:\s*(\d+)")
KKT = re.compile(r"StdAugSystemSolverMultiSolve\.*:.*wall:\s*([0-9.]+)\)")
OVERALL = re.compile(r"OverallAlgorithm\.*:.*wall:\s*([0-9.]+)\)")


def _keep_best(best: dict | None, run: dict, setup: float) -> dict:
    """The run's set-up time and evaluation time per iteration, keeping the minimum over repeats."""
    run["setup"] = setup
    run["per_iter"] = run["t_eval"] / max(1, run["iterations"])
    if best is None:
        return run
    best["setup"] = min(best["setup"], run["setup"])
    best["per_iter"] = min(best["per_iter"], run["per_iter"])
    if "per_call_ms" in run:
        best["per_call_ms"] = {k: min(v, run["per_call_ms"][k]) for k, v in best["per_call_ms"].items()}
    return best


CASADI_ONE = r"""
import casadi, json, sys, time, re
src, tmp = sys.argv[1], sys.argv[2]
data = open(src, 'rb').read()
if data[:1] != b'b':   # CasADi cannot read '#' comments
    text = data.decode()
    open(tmp, 'w').write('\n'.join(re.sub(r'\s*#.*$', '', ln) for ln in text.split('\n')))
else:
    open(tmp, 'wb').write(data)
t0 = time.perf_counter()
nl = casadi.NlpBuilder(); nl.import_nl(tmp)
t1 = time.perf_counter()
x = casadi.vertcat(*nl.x)
g = casadi.vertcat(*nl.g) if nl.g else casadi.MX(0, 1)
s = casadi.nlpsol('s', 'ipopt', {'x': x, 'f': nl.f, 'g': g},
                  {'ipopt.print_level': 0, 'print_time': False, 'ipopt.sb': 'yes', 'ipopt.max_iter': 3000})
t2 = time.perf_counter()
r = s(x0=nl.x_init, lbx=nl.x_lb, ubx=nl.x_ub, lbg=nl.g_lb, ubg=nl.g_ub)
st = s.stats()
ev = sum(v for k, v in st.items() if k.startswith('t_wall_nlp_'))
print(json.dumps({'import': t1 - t0, 'nlpsol': t2 - t1, 'iterations': st['iter_count'], 't_eval': ev,
                  'objective': float(r['f']), 'status': st['return_status']}))
"""


def casadi_run(nl: Path, repeat: int, workdir: Path) -> dict:
    best = None
    for _ in range(repeat):
        tmp = workdir / ("cas_" + nl.name)
        r = subprocess.run([sys.executable, "-c", CASADI_ONE, str(nl), str(tmp)], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(r.stderr[-2000:])
        d = json.loads(r.stdout.strip().splitlines()[-1])
        best = _keep_best(best, d, d["import"] + d["nlpsol"])
    return best


def parse_arguments() -> argparse.Namespace:
    """The command line; ``--smoke`` replaces the size defaults with ``SMOKE``."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3, help="runs of our driver per file (the best is kept)")
    parser.add_argument("--casadi-repeat", type=int, default=1, help="runs of CasADi per file (the best is kept)")
    parser.add_argument("--files", nargs="*", default=CORPUS_FILES, help="files of the corpus to run")
    parser.add_argument("--n-gen", type=int, default=20000, help="nonlinear constraints of the generated model")
    parser.add_argument("--skip-casadi", action="store_true", help="time our driver only")
    parser.add_argument("--smoke", action="store_true", help="one small corpus file and a small generated model, once")
    known, _ = parser.parse_known_args()
    if known.smoke:
        parser.set_defaults(**SMOKE)
    return parser.parse_args()


def main() -> int:
    args = parse_arguments()
    require_driver()
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)
        files = []
        for name in args.files:
            p = CORPUS / name
            if p.exists():
                files.append((name, p))
            else:
                print(f"# {name}: corpus not found, skipped")
        try:
            t = time.perf_counter()
            gen = generate_model(work / f"gen{args.n_gen}.nl", args.n_gen)
            files.append((f"generated ({args.n_gen} nl cons)", gen))
            print(f"# generated model written by modelgen in {time.perf_counter() - t:.2f} s")
        except Exception as exc:   # modelgen not importable
            print(f"# generated model skipped: {exc}")
        header = (f"{'file':<28}{'n':>7}{'m':>7} | {'setup ours':>10} {'CasADi':>9} {'ratio':>7} | "
                  f"{'eval/iter ours':>14} {'CasADi':>10} {'speedup':>8} | {'iters':>9} | obj ours / CasADi")
        print(header)
        print("-" * len(header))
        speedups, details = [], []
        for label, path in files:
            o = ours(path, args.repeat, work)
            details.append((label, o))
            n = m = "?"
            ev = subprocess.run([str(DRIVER), str(path), "--eval-only"], capture_output=True, text=True)
            if ev.returncode == 0:
                e = json.loads(ev.stdout)
                n, m = e["n"], e["m"]
            if args.skip_casadi:
                print(f"{label:<28}{n:>7}{m:>7} | {o['setup']:>9.3f}s {'-':>9} {'-':>7} | "
                      f"{o['per_iter'] * 1e3:>12.3f}ms {'-':>10} {'-':>8} | {o['iterations']:>9} | {o['objective']:.8g}")
                continue
            c = casadi_run(path, args.casadi_repeat, work)
            sp = c["per_iter"] / o["per_iter"]
            speedups.append(sp)
            print(f"{label:<28}{n:>7}{m:>7} | {o['setup']:>9.3f}s {c['setup']:>8.3f}s {c['setup'] / o['setup']:>6.1f}x | "
                  f"{o['per_iter'] * 1e3:>12.3f}ms {c['per_iter'] * 1e3:>8.3f}ms {sp:>7.1f}x | "
                  f"{o['iterations']:>4}/{c['iterations']:<4} | {o['objective']:.8g} / {c['objective']:.8g}")
        print("# ours per file: Hessian nonzeros (as Ipopt prints them), evaluation per call (constraints, "
              "Jacobian, Hessian; best of the repeats) and the KKT systems' share of Ipopt's time "
              "(factorizations and back-solves)")
        for label, o in details:
            calls = o["per_call_ms"]
            print(f"#   {label:<28} hessian nnz {o['hessian_nnz']:>8}  per call g {calls['g']:.3f} ms, "
                  f"jac {calls['jac']:.3f} ms, hess {calls['hess']:.3f} ms  KKT {100 * o['kkt_share']:.1f}%")
        if not speedups:
            print("eval speedup vs CasADi (geometric mean): n/a")
            return 0
        gm = math.exp(sum(math.log(s) for s in speedups) / len(speedups))
        print(f"# min per-file eval speedup {min(speedups):.1f}x; setup ratio = CasADi set-up / ours")
        print(f"eval speedup vs CasADi (geometric mean): {gm:.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())

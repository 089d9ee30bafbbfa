"""Every benchmark script runs to its documented last line at its ``--smoke`` size.

Each script runs as a user runs it, in a subprocess from the project's root; the Pyomo and CasADi
peers are skipped only where those packages are not installed (the ``test``/``bench`` extras).
"""
from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from modelgen.runner import BUNDLED_SOLVER

REPO = Path(__file__).resolve().parents[1]
SMOKE_TIMEOUT_S = 120

# script, the regular expression its last line matches, the packages it needs beyond modelgen,
# and whether it runs the bundled driver
SCRIPTS = [
    ("nl_write.py", r"build\+write speedup vs Pyomo: \d+\.\dx", ("pyomo",), False),
    ("solver_overhead.py", r"eval speedup vs CasADi \(geometric mean\): \d+\.\dx", ("casadi",), True),
    ("table1.py", r"Table I speedup vs paper \(geometric mean\): \d+\.\dx", (), True),
    ("peers.py", r"build\+write Pyomo/modelgen \(geometric mean\): \d+\.\dx", ("casadi", "pyomo"), True),
    ("robustness.py", r"best initialisation: (straight|potential), 3/3 solved and separated", (), True),
    ("evaluation.py", r"Table I case 1 per call, ours / baseline: constraints \d+\.\d\dx, Jacobian \d+\.\d\dx, "
                      r"Hessian \d+\.\d\dx", (), True),
    ("scaling.py", r"largest N solved and certified in under 60 s: (\d+|none)", (), True),
    ("plots.py", r"plots / solves: \d+\.\d\dx \(plots \d+\.\d\d s, \d+\.\d\d s of CPU, solves \d+\.\d\d s, 0 warnings\)", ("matplotlib",), True),
    ("linear_solvers.py", r"ldlt / MUMPS Ipopt time \(geometric mean, both optimal\): trajectories \d+\.\d\dx, "
                          r"corpus (\d+\.\d\d|nan)x", (), True),
    ("peer_models.py", r"targets met: \d+ of \d+ \(build\+write Pyomo/modelgen: .*\)", ("pyomo",), True),
    ("outside_solver.py", r"all pairs / index at crossing \d+: \d+\.\d\dx; outside the solver \d+\.\d% of the wall "
                          r"time \(all pairs \d+\.\d%\)", (), True),
]


@pytest.mark.parametrize(("script", "last_line", "packages", "driver"), SCRIPTS, ids=[s[0] for s in SCRIPTS])
def test_smoke_run(script: str, last_line: str, packages: tuple[str, ...], driver: bool) -> None:
    missing = [name for name in packages if importlib.util.find_spec(name) is None]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed (pip install -e '.[test,bench]')")
    if driver and not os.access(BUNDLED_SOLVER, os.X_OK):
        pytest.skip("solver_bin/bin/ipopt not built (bash solver_bin/setup.sh)")
    run = subprocess.run([sys.executable, f"benchmarks/{script}", "--smoke"], cwd=REPO, capture_output=True,
                         text=True, timeout=SMOKE_TIMEOUT_S)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    lines = run.stdout.strip().splitlines()
    assert lines and re.fullmatch(last_line, lines[-1]), run.stdout[-2000:]


def test_scaling_prints_each_round_the_stages_outside_the_solver_and_the_prioritized_baseline() -> None:
    if not os.access(BUNDLED_SOLVER, os.X_OK):
        pytest.skip("solver_bin/bin/ipopt not built (bash solver_bin/setup.sh)")
    run = subprocess.run([sys.executable, "benchmarks/scaling.py", "--smoke"], cwd=REPO, capture_output=True,
                         text=True, timeout=SMOKE_TIMEOUT_S)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    cases = re.findall(r"^(ring|crossing)_\d+ ", run.stdout, flags=re.M)
    rounds = re.findall(r"^    round +1: +\d+ pairs +\d+ iters +\d+\.\d\d fact/it +\d+\.\d\d ms/fact +L +[\d,]+ ",
                        run.stdout, flags=re.M)
    outside = re.findall(r"^    outside the solver: build .* s; \d+\.\d\d s, \d+\.\d% of the wall time$", run.stdout, flags=re.M)
    baseline = re.findall(r"^    prioritized: solved, objective \d+\.\d\d s \(\d\.\d{4}x the coupled", run.stdout, flags=re.M)
    assert len(cases) == 4 and len(rounds) == len(outside) == len(baseline) == 4, run.stdout[-3000:]

"""The linear-algebra benchmarks (benchmarks/kkt_factor.py, benchmarks/first_round.py) run to their
documented last lines at their ``--smoke`` size, as a user runs them, from the project's root."""
from __future__ import annotations

import re
import subprocess
import sys

import pytest

from sb_common import REPO

SCRIPTS = [
    ("kkt_factor.py", r"fastest numeric factorization: (ldlt|mumps|spral|pardiso) on 1 of 1 matrices; best other / ldlt "
                      r"\(geometric mean, where ldlt factorizes\): (\d+\.\d\d|nan)x"),
    ("first_round.py", r"first round, Ipopt time / ldlt \(geometric mean\): spral \d+\.\d\dx, spral_metis \d+\.\d\dx, "
                       r"mumps \d+\.\d\dx"),
]


@pytest.mark.parametrize(("script", "last_line"), SCRIPTS, ids=[s[0] for s in SCRIPTS])
def test_smoke_run(driver, script, last_line):
    run = subprocess.run([sys.executable, f"benchmarks/{script}", "--smoke"], cwd=REPO, capture_output=True,
                         text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    lines = run.stdout.strip().splitlines()
    assert lines and re.fullmatch(last_line, lines[-1]), run.stdout[-2000:]
    # every configuration factorized or solved (a failed run prints "failed:")
    assert "failed" not in run.stdout, run.stdout[-2000:]

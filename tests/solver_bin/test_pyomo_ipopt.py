"""Pyomo's own Ipopt tests, run with our driver first on PATH as Pyomo's ``ipopt``.

Pyomo (pinned in the test extras) runs five of its test files in a child pytest. The tests that fail
must be exactly those listed below, each with its reason, and every one of them must also fail with
Ipopt's own ASL-based AMPL driver on the same Debian library (``../shared/pyomo-ipopt/``).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import parameterized  # noqa: F401  (Pyomo's test_solvers.py needs it; the test setup installs it)
import pyomo
import pyomo.version
import pytest

REPO = Path(__file__).resolve().parents[2]
DRIVER_DIR = REPO / "solver_bin" / "bin"
ASL_FAILURES = REPO.parent / "shared" / "pyomo-ipopt" / "fail-with-ipopt-ampl-driver.txt"
PYOMO_VERSION = "6.11.0"

# (test file inside the pyomo package, -k selection or None for every test)
RUNS = (
    (("contrib/solver/tests/solvers/test_ipopt.py", "solvers/tests/checks/test_ipopt.py",
      "solvers/tests/checks/test_no_solution_behavior.py", "solvers/tests/checks/test_writers.py"), None),
    (("contrib/solver/tests/solvers/test_solvers.py",), "ipopt"),
)

BASELINE_MISSING = ("the writer test compares with a baseline (tests/models/<model>.json) that the Pyomo "
                    "wheel does not ship, so it fails before any solver runs")
COMMAND_LINE_LIST = ("compares `ipopt -=` with the keyword list of Ipopt 3.14's AMPL driver; Debian's "
                     "Ipopt 3.11.9 registers other options, and Pyomo takes the list from its own source, "
                     "not from the executable")
WRITER_MODELS = (
    "LP_block", "LP_compiled", "LP_constant_objective1", "LP_constant_objective2", "LP_duals_maximize",
    "LP_duals_minimize", "LP_inactive_index", "LP_piecewise", "LP_piecewise_nosuffixes", "LP_simple",
    "LP_trivial_constraints", "LP_unused_vars", "QCP_simple", "QCP_simple_nosuffixes",
    "QP_constant_objective", "QP_simple", "QP_simple_nosuffixes",
)
WRITER_KERNEL_MODELS = (
    "LP_block", "LP_compiled_dense", "LP_compiled_sparse", "LP_constant_objective1", "LP_constant_objective2",
    "LP_duals_maximize", "LP_duals_minimize", "LP_inactive_index", "LP_simple", "LP_trivial_constraints",
    "LP_unused_vars", "QCP_simple", "QCP_simple_nosuffixes", "QP_constant_objective", "QP_simple",
    "QP_simple_nosuffixes",
)


def known_failures() -> dict[str, str]:
    """Every Pyomo test id expected to fail with our driver, with its reason."""
    failures = {"contrib/solver/tests/solvers/test_ipopt.py::TestIpoptInterface::test_command_line_options":
                COMMAND_LINE_LIST}
    classes = [f"Test_{m}" for m in WRITER_MODELS] + [f"Test_{m}_kernel" for m in WRITER_KERNEL_MODELS]
    for cls in classes:
        for test in ("test_ipopt_nl_nonsymbolic_labels", "test_ipopt_nl_symbolic_labels"):
            failures[f"solvers/tests/checks/test_writers.py::{cls}::{test}"] = BASELINE_MISSING
    return failures


def run_pyomo_tests(out: Path) -> tuple[set[str], set[str]]:
    """Run the selected Pyomo tests with our driver as ``ipopt``; (passed, failed) test ids."""
    package = Path(pyomo.__file__).parent
    env = dict(os.environ, PATH=f"{DRIVER_DIR}{os.pathsep}{os.environ.get('PATH', '')}")
    assert shutil.which("ipopt", path=env["PATH"]) == str(DRIVER_DIR / "ipopt")
    (out / "pytest.ini").write_text("[pytest]\n")   # neither our pyproject's settings nor Pyomo's
    passed, failed = set(), set()
    for k, (files, select) in enumerate(RUNS):
        report = out / f"run{k}.xml"
        cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-W", "ignore",
               "-c", str(out / "pytest.ini"), "--rootdir", str(package), "-o", "junit_family=xunit1",
               f"--junitxml={report}", *files]
        if select:
            cmd += ["-k", select]
        subprocess.run(cmd, cwd=package, env=env, capture_output=True, text=True, timeout=900)
        assert report.is_file(), f"Pyomo's tests wrote no report: {' '.join(cmd)}"
        for case in ET.parse(report).getroot().iter("testcase"):
            test_id = f"{case.get('file')}::{case.get('classname').rsplit('.', 1)[-1]}::{case.get('name')}"
            if case.find("failure") is not None or case.find("error") is not None:
                failed.add(test_id)
            elif case.find("skipped") is None:
                passed.add(test_id)
    return passed, failed


@pytest.fixture(scope="module")
def outcome(tmp_path_factory, driver):
    return run_pyomo_tests(tmp_path_factory.mktemp("pyomo"))


def test_pyomo_is_the_pinned_version():
    assert pyomo.version.version == PYOMO_VERSION


def test_only_the_listed_tests_fail(outcome):
    passed, failed = outcome
    assert len(passed) > 130, f"only {len(passed)} Pyomo tests passed: was our driver found?"
    known = known_failures()
    assert sorted(failed - set(known)) == [], "Pyomo tests failing with our driver and not listed here"
    assert sorted(set(known) - failed) == [], "listed as failing but passing now: take them off the list"


def test_the_listed_tests_fail_with_ipopts_own_driver_too():
    if not ASL_FAILURES.is_file():
        pytest.skip("skipped: corpus not found (../shared/pyomo-ipopt)")
    asl = {line.strip() for line in ASL_FAILURES.read_text().splitlines() if line.strip()}
    assert sorted(set(known_failures()) - asl) == []

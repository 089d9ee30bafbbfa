"""The files `modelgen table1` leaves in its output are the answers it reports, readable by others.

SCIP (pyscipopt) and CasADi read every `.nl` of the output, and each `.sol` beside a `.nl` is
feasible for it, as CasADi evaluates that file: the folder's files and its `results.json` are of
the same solution. A refined NLP that fails keeps its files under names that say so.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from modelgen import solvers
from modelgen.errors import SolverNotFoundError
from modelgen.sol import read_sol
from modelgen.trajectory import SolveOptions, solve_scenario

pyscipopt = pytest.importorskip("pyscipopt", reason="pyscipopt is installed by the test setup (bash setup.sh)")
casadi = pytest.importorskip("casadi", reason="casadi is installed by the test setup (bash setup.sh)")

try:
    solvers.find_solver()
except SolverNotFoundError:
    pytest.skip("solver_bin/bin/ipopt not built (bash solver_bin/setup.sh)", allow_module_level=True)

# Ipopt's final violations here are below 1e-9 in scaled units; the refined attempt that fails is off by 0.1 and more
FEASIBLE = 1e-6


def for_casadi(path: Path, folder: Path) -> Path:
    """A copy of a text `.nl` without what CasADi's reader does not take: `#` comments, and the suffix
    segments of a warm start (the bound multipliers Ipopt starts from, not part of the problem)."""
    lines = [line.split("#")[0].rstrip() for line in path.read_text().split("\n")]
    kept, skip = [], 0
    for line in lines:
        if skip:
            skip -= 1
        elif line.startswith("S"):
            skip = int(line.split()[1])
        else:
            kept.append(line)
    copy = folder / f"casadi_{path.parent.name}_{path.name}"
    copy.write_text("\n".join(kept))
    return copy


def evaluated(nl_path: Path, sol_path: Path, folder: Path) -> tuple[float, float]:
    """The largest bound or constraint violation of the `.sol`'s primals in the `.nl`, and the objective
    there, both as CasADi evaluates the file."""
    builder = casadi.NlpBuilder()
    builder.import_nl(str(for_casadi(nl_path, folder)), {"verbose": False})
    x = np.asarray(read_sol(sol_path).primals, dtype=float)
    function = casadi.Function("fg", [casadi.vertcat(*builder.x)], [builder.f, casadi.vertcat(*builder.g)])
    f, g = (np.asarray(value, dtype=float).reshape(-1) for value in function(x))
    worst = [np.max(np.maximum(np.asarray(builder.x_lb) - x, x - np.asarray(builder.x_ub)), initial=0.0),
             np.max(np.maximum(np.asarray(builder.g_lb) - g, g - np.asarray(builder.g_ub)), initial=0.0)]
    return float(max(worst)), float(f[0])


def violation(nl_path: Path, sol_path: Path, folder: Path) -> float:
    return evaluated(nl_path, sol_path, folder)[0]


def scip_reads(nl_path: Path) -> tuple[int, int]:
    model = pyscipopt.Model()
    model.hideOutput()
    model.readProblem(str(nl_path))
    return model.getNVars(), model.getNConss()


@pytest.fixture(scope="module")
def table1_output(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("table1")
    subprocess.run([sys.executable, "-m", "modelgen", "table1", "--out", str(out), "--no-plots"], check=True,
                   capture_output=True, text=True, timeout=1200)
    return out


def test_every_case_folder_holds_the_files_of_its_answer(table1_output, tmp_path):
    summary = json.loads((table1_output / "results.json").read_text())
    folders = [table1_output / case["scenario"] for case in summary["cases"]]
    folders += [folder / "default" for folder in folders]
    for folder in folders:
        result = json.loads((folder / "results.json").read_text())
        nl_path, sol_path = Path(result["files"]["nl"]), Path(result["files"]["sol"])
        assert nl_path.parent == folder and sol_path.with_suffix(".nl") == nl_path
        assert read_sol(sol_path).solve_result_num == result["solve_result_num"] < 100, folder   # solved, maybe to the acceptable level
        worst, objective = evaluated(nl_path, sol_path, tmp_path)
        assert worst <= FEASIBLE, folder
        assert objective == pytest.approx(result["objective_scaled"], rel=1e-9), folder
    nl_files = sorted(table1_output.rglob("*.nl"))
    assert len(nl_files) == len(folders)   # no file of an attempt that was not kept
    for nl_path in nl_files:
        n_vars, n_cons = scip_reads(nl_path)
        assert n_vars > 0 and n_cons > 0, nl_path
        sol_path = nl_path.with_suffix(".sol")
        assert sol_path.exists(), nl_path
        assert violation(nl_path, sol_path, tmp_path) <= FEASIBLE, nl_path


def test_a_failed_refinement_keeps_the_reported_answer_under_the_case_name(tmp_path):
    """The double-integrator case 3 cannot keep 10 m between its polynomials (a4 starts at rest 14 m ahead
    of a1), so its second refined NLP is infeasible and the answer from before refinement is reported:
    `NAME.nl` / `.sol` / `.log` are that answer's, the failed attempt's are `roundN-refined.*`."""
    outcome = solve_scenario("table1_double_integrator_case3", SolveOptions(out_dir=tmp_path))
    assert outcome.status == "solved_doubtful" and outcome.refinement_note
    name = "table1_double_integrator_case3"
    kept_nl, kept_sol = tmp_path / f"{name}.nl", tmp_path / f"{name}.sol"
    rejected = sorted(tmp_path.glob("round*-refined.nl"))
    assert len(rejected) == 1 and not list(tmp_path.glob("round*-unrefined.*"))
    assert outcome.files["refined_attempt_nl"] == str(rejected[0])
    assert read_sol(kept_sol).solve_result_num == 0 and read_sol(rejected[0].with_suffix(".sol")).solve_result_num != 0
    assert "Optimal Solution Found" in (tmp_path / f"{name}.log").read_text()
    assert violation(kept_nl, kept_sol, tmp_path) <= FEASIBLE
    assert violation(rejected[0], rejected[0].with_suffix(".sol"), tmp_path) > 100 * FEASIBLE
    assert np.asarray(read_sol(kept_sol).primals).size == outcome.n_vars

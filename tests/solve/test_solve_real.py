"""Solving with the real AMPL Ipopt driver (solver_bin/bin/ipopt): known optima, statuses, warm starts, the CLI."""

import argparse
import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import modelgen as mg
from modelgen.cli import run as run_cli
from modelgen.cli import sol as sol_cli
from modelgen.nl.writer import write_nl
from modelgen.sol import read_sol
from modelgen.solvers import Status, read_run_sol, run_solver, solve

REPO = Path(__file__).resolve().parents[2]
DRIVER = REPO / "solver_bin" / "bin" / "ipopt"


@pytest.fixture(scope="session")
def driver() -> Path:
    """Build the driver (idempotent) and hand back its path; a build failure fails every test here."""
    subprocess.run(["bash", str(REPO / "solver_bin" / "setup.sh")], cwd=REPO, check=True, timeout=1800,
                   stdout=subprocess.DEVNULL)
    assert DRIVER.is_file() and os.access(DRIVER, os.X_OK), f"{DRIVER} was not built"
    return DRIVER


def hs071() -> mg.Model:
    m = mg.Model("hs071")
    x = m.var("x", shape=4, lb=1.0, ub=5.0, init=[1, 5, 5, 1])
    m.minimize(x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2])
    m.subject_to("prod", x[0] * x[1] * x[2] * x[3] >= 25)
    m.subject_to("norm", mg.sum(x ** 2) == 40)
    return m


def test_hs071_known_optimum_values_and_duals(driver):
    model = hs071()
    result = solve(model, solver=driver, stream=False)
    assert result.status is Status.SOLVED and result.solve_result_num == 0
    assert result.objective == pytest.approx(17.0140173, rel=1e-7)
    np.testing.assert_allclose(result.value("x"), [1.0, 4.7429996, 3.8211500, 1.3794083], atol=1e-6)
    assert result.value(model.variables["x"]).shape == (4,)
    assert result.dual("prod").shape == () and result.dual("prod") == pytest.approx(0.55229366, rel=1e-6)
    assert result.dual("norm") == pytest.approx(-0.16146856, rel=1e-6)
    assert result.iterations and result.iterations > 0 and result.solver_time_s is not None
    assert "Optimal Solution Found" in result.message and "EXIT: Optimal Solution Found." in result.log
    assert set(result.times) == {"build", "write", "solve", "read"}
    assert all(result.times[k] > 0 for k in ("write", "solve", "read"))
    assert result.run_dir is None


@pytest.mark.parametrize("sense, expected", [("minimize", 2.0), ("maximize", -2.0)])
def test_dual_sign_convention_on_a_problem_known_by_hand(driver, sense, expected):
    """min x0² + x1² s.t. x0 + x1 >= b has optimum b²/2: d(optimum)/db = b = 2; maximising the negative flips it."""
    m = mg.Model("byhand")
    x = m.var("x", shape=2, init=0.0)
    objective = mg.sum(x ** 2)
    m.minimize(objective) if sense == "minimize" else m.maximize(-objective)
    m.subject_to("c", x[0] + x[1] >= 2)
    result = solve(m, solver=driver, stream=False)
    assert result.status.ok
    np.testing.assert_allclose(result.value("x"), [1.0, 1.0], atol=1e-6)
    assert result.dual("c") == pytest.approx(expected, rel=1e-6)


def test_matrix_variables_and_families_map_back_in_shape(driver):
    """min ‖X − T‖² s.t. each row of X sums to b: X = T + (b − rowsum T)/3, dual of row i = 2(b_i − rowsum_i T)/3."""
    target = np.arange(6.0).reshape(2, 3)
    b = np.array([1.0, 20.0])
    m = mg.Model("rows")
    X = m.var("X", shape=(2, 3), init=0.0)
    m.minimize(mg.sum((X - target) ** 2))
    m.subject_to("rowsum", mg.sum(X, axis=1) == b)
    result = solve(m, solver=driver, stream=False)
    gap = b - target.sum(axis=1)
    np.testing.assert_allclose(result.value(X), target + gap[:, None] / 3, atol=1e-7)
    np.testing.assert_allclose(result.dual("rowsum"), 2 * gap / 3, rtol=1e-6)


def test_infeasible_model_gives_the_infeasible_status(driver):
    m = mg.Model("infeasible")
    z = m.var("z", shape=2, init=0.5)
    m.minimize(z[0] + z[1])
    m.subject_to("disk", z[0] ** 2 + z[1] ** 2 <= 1)
    m.subject_to("far", z[0] + z[1] >= 3)
    result = solve(m, solver=driver, stream=False)
    assert result.status is Status.INFEASIBLE and 200 <= result.solve_result_num < 300
    assert "infeasible" in result.message


def test_unbounded_model_gives_the_unbounded_status(driver):
    m = mg.Model("unbounded")
    u = m.var("u", shape=2, init=0.0)
    m.minimize(-u[0] - u[1])
    m.subject_to("line", u[0] - u[1] == 0)
    result = solve(m, solver=driver, stream=False)
    assert result.status is Status.UNBOUNDED and 300 <= result.solve_result_num < 400


def test_iteration_limit_gives_the_limit_status(driver):
    result = solve(hs071(), solver=driver, options={"max_iter": 3}, stream=False)
    assert result.status is Status.LIMIT and result.solve_result_num == 400
    assert result.iterations == 3


def test_wall_limit_is_passed_to_the_driver_which_returns_its_point(driver):
    result = solve(hs071(), solver=driver, timeout=1e-4, stream=False)
    assert result.status is Status.LIMIT and result.solve_result_num == 402
    assert not result.timed_out and np.isfinite(result.x_flat).all()


def test_warm_start_cuts_the_iterations_of_a_re_solve(driver):
    m = mg.Model("warm")
    w = m.var("w", shape=2, init=[-1.2, 1.0])
    m.minimize((1 - w[0]) ** 2 + 100 * (w[1] - w[0] ** 2) ** 2)
    m.subject_to("circle", w[0] ** 2 + w[1] ** 2 == 1.5)
    cold = solve(m, solver=driver, stream=False)
    warm = solve(m, solver=driver, warm_start=cold, stream=False)
    assert cold.status.ok and warm.status.ok
    assert warm.iterations < cold.iterations
    assert warm.objective == pytest.approx(cold.objective, rel=1e-9)
    np.testing.assert_array_equal(w.init, [-1.2, 1.0])


def test_kept_run_folder_holds_every_file_and_lists_with_names(driver, tmp_path, capsys):
    result = solve(hs071(), solver=driver, run_dir=tmp_path / "run", stream=True)
    assert "EXIT: Optimal Solution Found." in capsys.readouterr().out
    files = sorted(p.name for p in result.run_dir.iterdir())
    assert files == ["hs071.col", "hs071.log", "hs071.nl", "hs071.row", "hs071.sol"]
    code, out, _ = cli(["sol", str(result.run_dir / "hs071.sol"), "--nl", str(result.run_dir / "hs071.nl")], capsys)
    assert code == 0
    assert "solved (solve_result_num 0)" in out and "objective    17.014017" in out
    assert "  x[1]  4.742999" in out and "  prod  0.552293" in out and "  norm  -0.161468" in out


def test_binary_solve_with_a_warm_start(driver):
    cold = solve(hs071(), solver=driver, binary=True, stream=False)
    assert cold.sol.binary and cold.objective == pytest.approx(17.0140173, rel=1e-7)
    warm = solve(hs071(), solver=driver, binary=True, warm_start=cold, stream=False)
    assert warm.sol.binary and warm.iterations < cold.iterations


def test_binary_nl_gives_a_binary_sol_with_the_same_answer(driver, tmp_path):
    text_map = write_nl(hs071(), tmp_path / "text", binary=False)
    binary_map = write_nl(hs071(), tmp_path / "bin", binary=True)
    answers = []
    for nlmap in (text_map, binary_map):
        run = run_solver(nlmap.nl_path, driver)
        answers.append(read_run_sol(run, nlmap.n_vars, nlmap.n_cons))
    assert not answers[0].binary and answers[1].binary
    np.testing.assert_allclose(answers[1].primals, answers[0].primals, rtol=1e-12)
    np.testing.assert_allclose(answers[1].duals, answers[0].duals, rtol=1e-9)
    assert answers[1].solve_result_num == 0


def cli(argv: list[str], capsys) -> tuple[int, str, str]:
    parser = argparse.ArgumentParser(prog="modelgen")
    subparsers = parser.add_subparsers(required=True)
    run_cli.register(subparsers)
    sol_cli.register(subparsers)
    args = parser.parse_args(argv)
    code = args.func(args)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize("folder, name", [(".", "hs071.nl"), (".", "hs104.nl"), (".", "hs118.nl"), (".", "polak1.nl"),
                                          (".", "biggsc4.nl"), ("binary", "expfitc.nl")])
def test_run_json_on_corpus_files_reaches_the_known_optimum(driver, corpus, manifest, tmp_path, capsys, folder, name):
    nl = tmp_path / name
    shutil.copy(corpus / folder / name, nl)
    code, out, err = cli(["run", str(nl), "--solver", str(driver), "--json"], capsys)
    assert code == 0, err
    summary = json.loads(out)
    assert {"status", "solve_result_num", "message", "objective", "iterations", "solve_time_s"} <= summary.keys()
    assert summary["status"] == "solved" and summary["solve_result_num"] == 0
    optimum = next(f for f in manifest["files"] if f["name"] == name)["known_optimum"]
    assert summary["objective"] == pytest.approx(optimum["value"], abs=optimum["agreement_tolerance"])
    assert summary["iterations"] > 0 and summary["solve_time_s"] > 0
    assert "EXIT: Optimal Solution Found." in err
    assert read_sol(tmp_path / (nl.stem + ".sol")).binary == (folder == "binary")


def test_run_summary_and_options_and_limit(driver, tmp_path, capsys, corpus):
    nl = tmp_path / "hs071.nl"
    shutil.copy(corpus / "hs071.nl", nl)
    code, out, _ = cli(["run", str(nl), "--solver", str(driver), "--option", "max_iter=2", "-q"], capsys)
    assert code == 0
    assert out.splitlines()[0] == "status       limit (solve_result_num 400)"
    assert "iterations   2" in out


def test_run_json_reports_errors_as_status_error(tmp_path, capsys):
    nl = tmp_path / "p.nl"
    nl.write_text("g3 1 1 0\n")
    code, out, _ = cli(["run", str(nl), "--solver", str(tmp_path / "no-such-solver"), "--json"], capsys)
    summary = json.loads(out)
    assert code == 2 and summary["status"] == "error" and "does not exist" in summary["message"]


def test_integer_variables_are_relaxed_with_one_warning(driver, tmp_path):
    """As Ipopt's own AMPL driver does: the continuous relaxation, and one warning line that counts
    the binary and the other integer variables. The relaxed optimum comes from scipy's LP solver."""
    from scipy.optimize import linprog

    weights, values, capacity = np.array([12, 7, 11, 8, 9]), np.array([24, 13, 23, 15, 16]), 26
    m = mg.Model("knapsack_relaxed")
    take = m.var("take", len(weights), binary=True)
    extra = m.var("extra", 1, lb=0, ub=2, integer=True)
    m.maximize(mg.sum(values * take) + 3 * extra[0])
    m.subject_to("capacity", mg.sum(weights * take) + 4 * extra[0] <= capacity)
    r = solve(m, solver=driver, run_dir=tmp_path, options={"tol": 1e-10})
    lp = linprog(-np.append(values, 3), A_ub=[np.append(weights, 4)], b_ub=[capacity],
                 bounds=[(0, 1)] * len(weights) + [(0, 2)])
    assert r.status is Status.SOLVED
    assert r.objective == pytest.approx(-lp.fun, rel=1e-7)
    warnings = [line for line in r.log.splitlines() if "Warning" in line]
    assert warnings == ["==> Warning: Treating 5 binary and 1 integer variables as continuous."]


def _final_scaled_unscaled(log: str, label: str) -> tuple[float, float]:
    line = next(line for line in log.splitlines() if line.startswith(label))
    scaled, unscaled = line.split(":", 1)[1].split()
    return float(scaled), float(unscaled)


@pytest.mark.parametrize("maximize", [False, True])
def test_scaling_factor_suffixes_with_user_scaling(driver, tmp_path, maximize):
    """scaling_factor on the objective, the constraints and the variables reaches Ipopt with
    nlp_scaling_method=user-scaling (Ipopt's final report shows the scaled values), and is ignored
    otherwise. Stopped after 3 iterations, so that the violation is far from zero."""
    def model(with_variable_scaling: bool) -> mg.Model:
        m = mg.Model("hs071_scaled")
        x = m.var("x", shape=4, lb=1.0, ub=5.0, init=[1, 5, 5, 1])
        f = x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]
        objective = m.maximize(-f) if maximize else m.minimize(f)
        m.subject_to("prod", x[0] * x[1] * x[2] * x[3] >= 25)
        m.subject_to("norm", mg.sum(x ** 2) == 40)
        m.suffix("scaling_factor", objective, 0.5)
        m.suffix("scaling_factor", "prod", 0.01)
        m.suffix("scaling_factor", "norm", 0.01)
        if with_variable_scaling:
            m.suffix("scaling_factor", x, [10.0, 1.0, 1.0, 0.1])
        return m

    def run(m: mg.Model, folder: str, method: str) -> mg.Result:
        return solve(m, solver=driver, run_dir=tmp_path / folder, stream=False,
                     options={"nlp_scaling_method": method, "max_iter": 3})

    plain = run(model(False), "plain", "user-scaling")
    objective = _final_scaled_unscaled(plain.log, "Objective")
    violation = _final_scaled_unscaled(plain.log, "Constraint violation")
    assert objective[0] == pytest.approx(0.5 * objective[1], rel=1e-12)
    assert violation[0] == pytest.approx(0.01 * violation[1], rel=1e-12) and violation[1] > 0.1
    ignored = run(model(False), "ignored", "none")
    assert _final_scaled_unscaled(ignored.log, "Constraint violation")[0] == pytest.approx(
        _final_scaled_unscaled(ignored.log, "Constraint violation")[1], rel=1e-12)
    scaled_x = run(model(True), "scaled_x", "user-scaling")
    assert not np.allclose(scaled_x.x_flat, plain.x_flat, rtol=1e-6)


def test_kkt_time_from_ipopts_timing_statistics(driver, tmp_path):
    """With print_timing_statistics=yes the result carries the CPU seconds in the KKT systems, part
    of the solver's time; without it, None."""
    m = hs071()
    timed = solve(m, solver=driver, run_dir=tmp_path / "timed", stream=False,
                  options={"print_timing_statistics": "yes"})
    assert timed.kkt_s is not None and 0 <= timed.kkt_s <= timed.solver_time_s + 0.01
    assert "StdAugSystemSolverMultiSolve" in timed.log
    plain = solve(m, solver=driver, run_dir=tmp_path / "plain", stream=False)
    assert plain.kkt_s is None and plain.summary()["kkt_s"] is None

"""Comparison with CasADi (PyPI casadi, NlpBuilder.import_nl and its bundled Ipopt 3.14) on the same .nl files:
 - exact first and second derivatives at the starting point agree with CasADi's AD (an exact reference,
   unlike finite differences, which drown in rounding on badly scaled files such as lakes or qpcboei2);
 - CasADi's Ipopt and the driver reach the same optimum on our generated models and on corpus files.
CasADi cannot read '#' comments, so it gets a comment-stripped copy."""
from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

import modelgen as mg
from modelgen.trajectory import initial, problem, scenario
from sb_common import CORPUS, FIXTURES, SOLVER_DIR, solve, strip_comments
from problems import PROBLEMS

casadi = pytest.importorskip("casadi")

MANIFEST = json.loads((CORPUS / "MANIFEST.json").read_text()) if CORPUS.is_dir() else {"files": []}
AD_FILES = [e for e in MANIFEST["files"]
            if e.get("dir") != "extra" and e["n_vars"] <= 1000 and e["size_bytes"] < 400_000
            and e["name"] != "bigbank.nl"]          # CasADi misreads bigbank's 'l' constants (corpus README)
SOLVE_FILES = ["hs071.nl", "hs114.nl", "hs107.nl", "weeds.nl", "minsurf.nl", "aircrftb.nl", "hs070.nl",
               "s365mod.nl", "lakes.nl", "robot.nl", "chain100.nl", "hanging.nl", "camshape100.nl",
               "nuffield_continuum.nl", "ex6.nl", "binary/ngone.nl", "binary/catenary.nl", "binary/ksip.nl"]


def load_casadi(path, tmp_path):
    src = strip_comments(path, tmp_path / ("cas_" + path.name))
    nl = casadi.NlpBuilder()
    nl.import_nl(str(src))
    x = casadi.vertcat(*nl.x)
    return nl, x


def casadi_solve(path, tmp_path):
    nl, x = load_casadi(path, tmp_path)
    g = casadi.vertcat(*nl.g) if nl.g else casadi.MX(0, 1)
    s = casadi.nlpsol("s", "ipopt", {"x": x, "f": nl.f, "g": g},
                      {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": 3000})
    r = s(x0=nl.x_init, lbx=nl.x_lb, ubx=nl.x_ub, lbg=nl.g_lb, ubg=nl.g_ub)
    return float(r["f"]), np.array(r["x"]).ravel(), s.stats()["success"]


def assert_derivatives_match_casadi(path, tmp_path, sense=1.0):
    """The driver's gradient, Jacobian and Lagrangian Hessian at x0 (``nlcheck --derivs``) equal CasADi's AD."""
    ours = json.loads(subprocess.run([str(SOLVER_DIR / "bin" / "nlcheck"), "--derivs", str(path)],
                                     capture_output=True, text=True, check=True, timeout=120).stdout)
    nl, x = load_casadi(path, tmp_path)
    n = x.shape[0]
    f = sense * nl.f   # CasADi negates maximisation
    g = casadi.vertcat(*nl.g) if nl.g else casadi.MX(0, 1)
    lag = f + casadi.sum1(g) if nl.g else f
    fun = casadi.Function("d", [x], [casadi.gradient(f, x), casadi.jacobian(g, x), casadi.hessian(lag, x)[0]])
    gr, jac, hes = fun(nl.x_init)
    gr = np.array(gr).ravel()
    jac = np.array(casadi.densify(jac)) if nl.g else np.zeros((0, n))
    hes = np.array(casadi.densify(hes))

    def close(a, b):
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        both_nan = np.isnan(a) & np.isnan(b)
        return np.all(both_nan | (np.abs(a - b) <= 1e-9 * np.maximum(1.0, np.abs(b))))

    ours_grad = np.array([np.nan if v is None else v for v in ours["grad"]])
    assert close(ours_grad, gr), "gradient"
    J = np.zeros_like(jac)
    for i, j, v in ours["jac"]:
        J[i, j] = np.nan if v is None else v
    assert close(J, jac), "Jacobian"
    H = np.zeros((n, n))
    for i, j, v in ours["hess"]:
        assert i >= j, "Hessian entries must be in the lower triangle"
        H[i, j] = np.nan if v is None else v
    assert close(H, np.tril(hes)), "Hessian"


@pytest.mark.parametrize("entry", AD_FILES, ids=[f"{e['dir']}/{e['name']}".replace("./", "") for e in AD_FILES])
def test_derivatives_match_casadi_ad(driver, tmp_path, entry):
    sense = -1.0 if entry["objective_sense"] == "maximize" else 1.0
    assert_derivatives_match_casadi(CORPUS / entry["dir"] / entry["name"], tmp_path, sense)


@pytest.mark.parametrize("name", ["table1_case1", "fig3_obstacles"])
def test_derivatives_match_casadi_ad_on_trajectory_files(driver, tmp_path, name):
    """Collocation files are mostly products of affine forms, which skip the tape (``product_terms``)."""
    sc = scenario.load(name)
    prob = problem.build(sc)
    problem.initialise(prob, [initial.straight_line(v, prob.grid) for v in sc.vehicles])
    path = tmp_path / f"{name}.nl"
    mg.write_nl(prob.model, path)
    counts, _ = solve(driver, path, tmp_path, "max_iter=0")
    assert counts["product_terms"] > counts["terms"] / 2, counts
    assert_derivatives_match_casadi(path, tmp_path)


@pytest.mark.parametrize("fmt", ["text", "binary"])
@pytest.mark.parametrize("prob", PROBLEMS, ids=[p.name for p in PROBLEMS])
def test_same_optimum_as_casadi_on_generated_models(driver, tmp_path, prob, fmt):
    path = FIXTURES / (f"{prob.name}.nl" if fmt == "text" else f"{prob.name}_bin.nl")
    st, sol = solve(driver, path, tmp_path, "tol=1e-10")
    f_cas, x_cas, ok = casadi_solve(path, tmp_path)
    assert ok and sol.solve_result_num == 0
    sense = -1.0 if "max" in prob.name else 1.0
    assert st["objective"] == pytest.approx(sense * f_cas, rel=1e-6, abs=1e-7)
    assert np.asarray(sol.primals) == pytest.approx(x_cas, abs=1e-4)


@pytest.mark.parametrize("name", SOLVE_FILES)
def test_same_optimum_as_casadi_on_corpus(driver, tmp_path, name):
    path = CORPUS / name
    if not path.exists():
        pytest.skip("corpus not found")
    st, sol = solve(driver, path, tmp_path, "max_iter=3000")
    f_cas, x_cas, ok = casadi_solve(path, tmp_path)
    assert ok and sol.solve_result_num == 0
    entry = next(e for e in MANIFEST["files"] if f"{e['dir']}/{e['name']}".replace("./", "") == name)
    sense = -1.0 if entry["objective_sense"] == "maximize" else 1.0
    assert st["objective"] == pytest.approx(sense * f_cas, rel=1e-6, abs=1e-7)

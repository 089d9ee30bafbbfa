"""Independent readers of our files: SCIP (pyscipopt) reads and solves them, CasADi evaluates them."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

import modelgen as mg
from nl_test_models import KNOWN_OPTIMA, every_function

pyscipopt = pytest.importorskip("pyscipopt", reason="pyscipopt is installed by the test setup (bash setup.sh)")
casadi = pytest.importorskip("casadi", reason="casadi is installed by the test setup (bash setup.sh)")

VARIANTS = list(itertools.product([False, True], [False, True]))


def scip_functions_model() -> mg.Model:
    """The operators SCIP's .nl reader supports (it has no tan, atan, atan2 or tanh)."""
    m = mg.Model("scipfunctions")
    x = m.var("x", 3, lb=0.5, ub=2.0, init=1.0)
    y = m.var("y", 2, lb=-1.0, ub=1.0)
    m.minimize(mg.exp(x[0]) + mg.log(x[1]) * 0.5 + mg.sqrt(x[2]) + mg.abs(y[0]) + y[1] ** 2 / x[0])
    m.subject_to("trig", mg.sin(x[:2]) + mg.cos(y) >= -2)
    m.subject_to("ratio", x[0] / x[1] - y[0] * y[1], lb=-3, ub=3)
    m.subject_to("lin", mg.sum(x) + y[0] == 3)
    return m


def _scip(path) -> "pyscipopt.Model":
    model = pyscipopt.Model()
    model.hideOutput()
    model.readProblem(str(path))
    return model


@pytest.mark.parametrize("binary,comments", VARIANTS)
@pytest.mark.parametrize("name", sorted(KNOWN_OPTIMA))
def test_scip_reads_and_finds_the_optimum(tmp_path, name, binary, comments):
    model, optimum = KNOWN_OPTIMA[name]()
    nlmap = mg.write_nl(model, tmp_path / name, binary=binary, comments=comments)
    scip = _scip(nlmap.nl_path)
    scip.setParam("limits/time", 30)
    scip.optimize()
    assert scip.getStatus() == "optimal"
    assert scip.getObjVal() == pytest.approx(optimum, rel=1e-5, abs=1e-6)


@pytest.mark.parametrize("binary,comments", VARIANTS)
def test_scip_reads_every_supported_operator(tmp_path, binary, comments):
    model = scip_functions_model()
    scip = _scip(mg.write_nl(model, tmp_path / "f", binary=binary, comments=comments).nl_path)
    assert scip.getNVars() >= model.n_vars
    assert scip.getNConss() >= model.n_cons


def _casadi_functions(path):
    builder = casadi.NlpBuilder()
    builder.import_nl(str(path), {"verbose": False})
    x = casadi.vertcat(*builder.x)
    return casadi.Function("fg", [x], [builder.f, casadi.vertcat(*builder.g)]), builder


@pytest.mark.parametrize("make", [every_function, scip_functions_model] + [lambda f=f: f()[0] for f in KNOWN_OPTIMA.values()])
def test_casadi_evaluates_what_we_evaluate(tmp_path, make):
    model = make()
    nlmap = mg.write_nl(model, tmp_path / model.name)
    problem = mg.read_nl(nlmap.nl_path)
    fg, builder = _casadi_functions(nlmap.nl_path)
    rng = np.random.default_rng(3)
    lo = np.where(np.isfinite(problem.var_lb), problem.var_lb, -2.0)
    hi = np.where(np.isfinite(problem.var_ub), problem.var_ub, 2.0)
    for _ in range(5):
        x = lo + (hi - lo) * rng.random(problem.n_vars)
        f, g = (np.asarray(v, dtype=float).reshape(-1) for v in fg(x))
        ours = mg.evaluate_objective(problem, x)
        sign = -1.0 if problem.obj_sense[0] else 1.0  # CasADi negates maximise objectives
        assert sign * f[0] == pytest.approx(ours, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(g, mg.evaluate_constraints(problem, x), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(np.asarray(builder.x_lb), problem.var_lb)
    np.testing.assert_array_equal(np.asarray(builder.g_ub), problem.con_ub)

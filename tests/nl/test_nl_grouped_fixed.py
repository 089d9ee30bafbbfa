"""Grouped (ragged) sums, sparse matrices, fixed variables written as constants and unused
variables left out: what reaches the file is exactly the model's terms, and it evaluates the same."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import sparse

import modelgen as mg
from modelgen.model.evaluate import constraint_values, objective_values
from modelgen.nl.evaluate import postfix
from nl_test_models import grouped_functions, network_flow

VARIANTS = list(itertools.product([False, True], [False, True]))


def _point(model: mg.Model, rng: np.random.Generator) -> np.ndarray:
    """A random point inside the bounds, fixed variables at their values."""
    lb, ub, _ = model.flat_bounds()
    lo, hi = np.where(np.isfinite(lb), lb, -2.0), np.where(np.isfinite(ub), ub, 2.0)
    return lo + (hi - lo) * rng.random(model.n_vars)


def _assert_same_problem(model: mg.Model, nlmap: mg.NLMap, p: mg.NLProblem) -> None:
    """Each row's distance to its finite bounds, and each objective, agree with the model's."""
    lo = np.concatenate([f.lo for f in model.constraints.values()])[nlmap.con_perm]
    hi = np.concatenate([f.hi for f in model.constraints.values()])[nlmap.con_perm]
    rng = np.random.default_rng(11)
    for _ in range(3):
        x = _point(model, rng)
        ours = constraint_values(model, x)[nlmap.con_perm]
        theirs = mg.evaluate_constraints(p, x[nlmap.var_perm])
        for bound, file_bound in ((lo, p.con_lb), (hi, p.con_ub)):
            finite = np.isfinite(bound)
            np.testing.assert_allclose(theirs[finite] - file_bound[finite], ours[finite] - bound[finite],
                                       rtol=1e-12, atol=1e-12)
        for i in range(p.n_objs):
            assert mg.evaluate_objective(p, x[nlmap.var_perm], i) == pytest.approx(objective_values(model, x)[i], rel=1e-12)


@pytest.mark.parametrize("binary,comments", VARIANTS)
@pytest.mark.parametrize("make", [grouped_functions, lambda: network_flow()[0]], ids=["grouped", "network"])
def test_grouped_sums_and_fixed_variables_round_trip(tmp_path, make, binary, comments):
    model = make()
    nlmap = mg.write_nl(model, tmp_path / model.name, binary=binary, comments=comments)
    p = mg.read_nl(nlmap.nl_path)
    assert p.n_vars == nlmap.n_vars < model.n_vars == nlmap.n_model_vars
    assert p.n_cons == model.n_cons
    _assert_same_problem(model, nlmap, p)


def test_fixed_and_unused_variables_are_not_in_the_file(tmp_path):
    model = grouped_functions()
    nlmap = mg.write_nl(model, tmp_path / "g")
    p = mg.read_nl(nlmap.nl_path)
    names = (tmp_path / "g.col").read_text().split()
    assert not [n for n in names if n.startswith("unused")]
    assert sorted(n for n in names if n.startswith("tap")) == ["tap[1]", "tap[4]"]
    assert p.n_vars == 6 + 6 + 2
    fixed_taps = model.variables["tap"].fixed
    start = model.variables["tap"].start
    assert set(nlmap.absent) == set(start + np.flatnonzero(fixed_taps)) | set(model.variables["unused"].index)
    values = nlmap.to_model_order(np.zeros(p.n_vars))
    np.testing.assert_array_equal(values[model.variables["unused"].index], 2.0)
    np.testing.assert_array_equal(values[start:start + 7][fixed_taps], model.variables["tap"].lb[fixed_taps])


def test_a_sub_tree_of_fixed_variables_is_one_number(tmp_path):
    m = mg.Model("fold")
    x = m.var("x", 3, init=1.0)
    d = m.var("d", 3, init=0.1)
    d.fix([0.1, 0.2, 0.3], mask=[True, False, True])
    m.subject_to("c", x * (mg.cos(d) * 2 + mg.sin(d) ** 2) >= 1)
    m.minimize(mg.sum(x ** 2))
    p = mg.read_nl(mg.write_nl(m, tmp_path / "fold").nl_path)
    variables = [[t[1] for t in postfix(e) if t[0] == "v"] for e in p.con_exprs]
    numbers = [[t[1] for t in postfix(e) if t[0] == "n"] for e in p.con_exprs]
    assert [len(v) for v in variables] == [1, 3, 1]
    assert numbers[0] == [pytest.approx(2 * np.cos(0.1) + np.sin(0.1) ** 2)]
    assert numbers[2] == [pytest.approx(2 * np.cos(0.3) + np.sin(0.3) ** 2)]


def test_sparse_matrix_rows_hold_exactly_their_nonzeros(tmp_path):
    rng = np.random.default_rng(5)
    a = sparse.random(40, 30, density=0.1, random_state=rng, format="csr")
    m = mg.Model("sparse")
    x = m.var("x", 30, lb=0.1, ub=2, init=1.0)
    m.subject_to("linear", mg.dot(a, x) <= 5)
    m.subject_to("nonlinear", a @ mg.exp(x) <= 50)
    m.minimize(mg.sum(x ** 2))
    nlmap = mg.write_nl(m, tmp_path / "sparse")
    p = mg.read_nl(nlmap.nl_path)
    per_row = np.diff(a.indptr)
    order = nlmap.con_perm
    rows_nonlinear = order[:p.header["nlc"]] - 40
    assert [len(p.jacobian[i]) for i in range(p.header["nlc"])] == list(per_row[rows_nonlinear])
    assert [len([t for t in postfix(p.con_exprs[i]) if t[0] == "v"]) for i in range(p.header["nlc"])] == list(per_row[rows_nonlinear])
    assert [len(p.jacobian[i]) for i in range(p.header["nlc"], p.n_cons)] == list(per_row[order[p.header["nlc"]:]])
    x0 = rng.random(30) + 0.5
    np.testing.assert_allclose(mg.evaluate_constraints(p, x0[nlmap.var_perm])[order.argsort()],
                               np.concatenate([a @ x0, a @ np.exp(x0)]), rtol=1e-13)


def test_grouped_sum_is_indexed_like_any_family():
    m = mg.Model("index")
    x = m.var("x", 5)
    total = mg.sum(x ** 2, by=np.array([2, 0, 2, 1, 2]), size=4)
    from modelgen.model.evaluate import evaluate
    point = np.arange(5.0)
    np.testing.assert_array_equal(evaluate(total, point), [1, 9, 0 + 4 + 16, 0])
    np.testing.assert_array_equal(evaluate(total[[3, 2, 2]], point), [0, 20, 20])
    np.testing.assert_array_equal(evaluate(total[None, :] + np.ones((2, 1)), point), [[2, 10, 21, 1]] * 2)
    grid = m.var("grid", (3, 5))
    rows = mg.sum(grid, by=np.array([1, 1, 0, 0, 0]), size=2)
    values = np.arange(20.0)
    np.testing.assert_array_equal(evaluate(rows, values), values[5:].reshape(3, 5) @ np.array([[0, 1], [0, 1], [1, 0], [1, 0], [1, 0]]))
    with pytest.raises(ValueError, match="group numbers must lie in 0 .. 1"):
        mg.sum(x, by=np.array([0, 1, 2, 0, 0]), size=2)


def test_long_nonlinear_sum_in_one_row(tmp_path):
    n = 20_000
    m = mg.Model("long")
    x = m.var("x", n, lb=-1, ub=1, init=np.linspace(-1, 1, n))
    m.minimize(mg.sum(mg.cos(x[1:]) * x[:-1]) + mg.sum(x ** 2 * 0.5 + x))
    m.subject_to("c", x[:-1] - x[1:] <= 0.01)
    for binary in (False, True):
        nlmap = mg.write_nl(m, tmp_path / f"long{binary}", binary=binary)
        p = mg.read_nl(nlmap.nl_path)
        point = np.random.default_rng(0).uniform(-1, 1, n)
        assert mg.evaluate_objective(p, point[nlmap.var_perm]) == pytest.approx(objective_values(m, point)[0], rel=1e-12)
        assert len(p.gradients[0]) == n


def test_scip_finds_the_network_optimum(tmp_path):
    pyscipopt = pytest.importorskip("pyscipopt", reason="pyscipopt is installed by the test setup (bash setup.sh)")
    model, optimum = network_flow()
    scip = pyscipopt.Model()
    scip.hideOutput()
    scip.readProblem(str(mg.write_nl(model, tmp_path / "network").nl_path))
    scip.setParam("limits/time", 60)
    scip.optimize()
    assert scip.getStatus() == "optimal"
    assert scip.getObjVal() == pytest.approx(optimum, rel=1e-6)


def test_solved_values_and_duals_of_a_model_with_absent_variables(tmp_path):
    model, optimum = network_flow()
    result = mg.solve(model, run_dir=tmp_path, stream=False)
    assert result.status.word == "solved"
    assert result.objective == pytest.approx(optimum, rel=1e-8)
    flow = result.value("flow")
    assert flow[4] == 0.7
    np.testing.assert_array_equal(result.value("spare"), [0.25, 0.25])
    assert result.dual("balance").shape == (4,)
    lower, upper = result.bound_multipliers("spare")
    np.testing.assert_array_equal(lower, 0.0)
    again = mg.solve(model, run_dir=tmp_path / "warm", stream=False, warm_start=result)
    assert again.status.word == "solved" and again.iterations <= 2


def test_grouped_sum_errors_name_the_problem():
    m = mg.Model("errors")
    x = m.var("x", 3)
    with pytest.raises(ValueError, match="integer group numbers"):
        mg.sum(x, by=np.array([0.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="3 group numbers for an axis of length 4"):
        mg.sum(m.var("y", 4), by=np.array([0, 1, 1]))


def test_a_fixed_value_that_makes_a_term_undefined_is_refused(tmp_path):
    m = mg.Model("undefined")
    x = m.var("x", 2, lb=0, init=1.0)
    y = m.var("y", 2, init=1.0)
    x.fix(0.0, mask=[True, False])
    m.subject_to("c", y * mg.log(x) >= -5)
    with pytest.raises(mg.ModelError, match="not finite at their fixed values"):
        mg.write_nl(m, tmp_path / "undefined")
    assert not list(tmp_path.iterdir())

"""The modelling layer: shapes, folding, indexing, sums, splitting, and vectorised families."""
from __future__ import annotations

import gc

import numpy as np
import pytest

import modelgen as mg
from modelgen.model.evaluate import constraint_values, evaluate
from modelgen.model.expr import Apply, Const, Expr, Sum, VarRef


def _point(model: mg.Model, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.5, 1.5, model.n_vars)


def test_shapes_broadcast_like_numpy():
    m = mg.Model()
    x = m.var("x", (3, 4))
    p = np.arange(4.0)
    assert (x * p).shape == (3, 4)
    assert (x[:, :1] + p).shape == (3, 4)
    assert (x[None] - x[:, None, 0, None]).shape == (3, 3, 4)
    assert x.T.shape == (4, 3)
    assert mg.sum(x, axis=0).shape == (4,) and mg.sum(x).shape == ()
    assert mg.dot(np.ones((2, 4)), x).shape == (3, 2)
    assert len(x) == 3


def test_constants_fold_and_identities_vanish():
    m = mg.Model()
    x = m.var("x", 2)
    assert isinstance(mg.Expr.__add__(x, 0), VarRef)
    assert isinstance(x * 1, VarRef) and isinstance(1 * x, VarRef) and isinstance(x / 1, VarRef)
    assert isinstance(x ** 1, VarRef) and isinstance(x - 0, VarRef)
    zero = x * 0
    assert isinstance(zero, Const) and zero.shape == (2,)
    folded = mg.sin(Const(np.array(0.5))) + 2 * Const(np.array(3.0))
    assert isinstance(folded, Const) and float(folded.value) == pytest.approx(np.sin(0.5) + 6)
    assert isinstance(-(-x), VarRef)


def test_functions_accept_numbers_and_expressions():
    assert mg.sin(0.5) == pytest.approx(np.sin(0.5))
    np.testing.assert_allclose(mg.atan2(np.ones(3), 2.0), np.arctan2(1, 2))
    assert mg.sum(np.arange(4)) == 6
    m = mg.Model()
    x = m.var("x", 3)
    for f in (mg.sin, mg.cos, mg.tan, mg.atan, mg.exp, mg.log, mg.sqrt, mg.tanh, mg.abs):
        node = f(x)
        assert isinstance(node, Apply) and node.shape == (3,)
    assert isinstance(mg.atan2(x, 1.0), Apply)


def test_numpy_arrays_on_the_left_defer_to_expressions():
    m = mg.Model()
    x = m.var("x", 3)
    for e in (np.ones(3) + x, np.ones(3) * x, np.ones(3) - x, np.ones(3) / x, np.ones(3) ** x):
        assert isinstance(e, Expr) and e.shape == (3,)
    rel = np.ones(3) <= x
    assert rel.body.shape == (3,)


@pytest.mark.parametrize("build", [
    lambda x, y: mg.sum(x * y, axis=1),
    lambda x, y: mg.sum(x, axis=0) * y[0],
    lambda x, y: mg.sum(mg.sin(x) * np.arange(4.0), axis=(0, 1)),
    lambda x, y: mg.dot(np.arange(8.0).reshape(2, 4), x ** 2)[:, 1],
    lambda x, y: (x.T * y.T)[1:3, ::2],
    lambda x, y: mg.sum(x[:, None, :] * y[None, :, :], axis=-1),
    lambda x, y: mg.sum(mg.sum(x[:, None, :] * y[None, :, :], axis=-1) ** 2, axis=1),
    lambda x, y: x[[0, 2, 2], [1, 3, 0]] * 3 - y[1, 1:4] / 2 + 1,
    lambda x, y: mg.sum((x - y) ** 2, axis=1)[np.array([True, False, True])],
])
def test_templates_evaluate_like_numpy(build):
    m = mg.Model()
    x = m.var("x", (3, 4))
    y = m.var("y", (3, 4))
    point = _point(m)
    xv, yv = point[:12].reshape(3, 4), point[12:].reshape(3, 4)
    expected = build(xv, yv)
    got = evaluate(build(x, y), point)
    np.testing.assert_allclose(got, expected, rtol=1e-14)
    family = m.subject_to("c", build(x, y) >= 0)
    np.testing.assert_allclose(constraint_values(m, point) - family.lo, np.ravel(expected), rtol=1e-13, atol=1e-13)
    assert family.shape == np.shape(expected)


def test_split_keeps_linear_terms_out_of_the_nonlinear_part():
    m = mg.Model()
    x = m.var("x", 3)
    c = np.array([1.0, 2.0, 3.0])
    family = m.subject_to("c", c * x + 2 * (x - 1) + x ** 2 - 4 >= 0)
    body = family.body
    assert len(body.nonlinear) == 1
    np.testing.assert_array_equal(body.coef, (c + 2.0)[:, None])  # c*x and 2*x name the same x: one column
    np.testing.assert_array_equal(body.var, x.index[:, None])
    np.testing.assert_array_equal(family.lo, np.full(3, 6.0))
    linear = m.subject_to("lin", mg.sum(x * c) - 3 == 0)
    assert not linear.body.is_nonlinear and linear.lo[0] == 3.0


def test_a_large_family_is_a_few_nodes_not_one_object_per_instance():
    n = 200_000
    m = mg.Model()
    y = m.var("y", (n, 2))
    r = m.var("r", (50, 2))
    idx = np.random.default_rng(0).integers(0, 50, (2, n))
    gc.collect()
    before = sum(isinstance(o, Expr) for o in gc.get_objects())
    family = m.subject_to("sep", mg.sum(y * (r[idx[0]] - r[idx[1]]), axis=1) >= 1)
    m.subject_to("polar", y[:, 0] ** 2 + y[:, 1] ** 2 <= 1)
    gc.collect()
    after = sum(isinstance(o, Expr) for o in gc.get_objects())
    assert family.size == n and m.n_cons == 2 * n
    assert after - before < 50


def test_variables_bounds_init_and_fixing():
    m = mg.Model()
    x = m.var("x", 3, lb=[0, -1, 2], ub=5)
    np.testing.assert_array_equal(x.init, [0, 0, 2])
    x.init = 4
    np.testing.assert_array_equal(x.init, [4, 4, 4])
    x.fix([1, 2, 3], mask=[True, False, True])
    np.testing.assert_array_equal(x.lb, [1, -1, 3])
    np.testing.assert_array_equal(x.ub, [1, 5, 3])
    np.testing.assert_array_equal(x.fixed, [True, False, True])
    with pytest.raises(mg.ModelError, match="lower bound exceeds"):
        m.var("z", 2, lb=3, ub=1)
    with pytest.raises(mg.ModelError, match="already used"):
        m.var("x", 2)
    with pytest.raises(mg.ModelError, match="finite"):
        x.init = np.inf


def test_objectives_must_be_scalar_and_relations_have_no_truth_value():
    m = mg.Model()
    x = m.var("x", 2)
    with pytest.raises(mg.ModelError, match="scalar"):
        m.minimize(x ** 2)
    with pytest.raises(TypeError):
        bool(x >= 1)
    with pytest.raises(mg.ModelError, match="lb and/or ub"):
        m.subject_to("c", x)
    with pytest.raises(TypeError, match="array of expressions"):
        x + np.array([x[0], x[1]], dtype=object)


def test_sum_over_an_empty_axis_is_zero():
    m = mg.Model()
    x = m.var("x", (2, 0))
    s = mg.sum(x, axis=1)
    assert isinstance(s, Const) and s.shape == (2,)
    assert isinstance(mg.sum(m.var("w", (3, 2)), axis=1), Sum)


def test_dot_leaves_structural_zeros_out():
    m = mg.Model()
    x = m.var("x", (3, 5))
    a = np.array([[1.0, 0, 2, 0, 0], [0, 0, 0, 3, 0], [0, 0, 0, 0, 0]])
    family = m.subject_to("c", mg.dot(a, x) >= 0)
    assert family.body.coef.shape == (9, 2)
    point = _point(m, 4)
    np.testing.assert_allclose(constraint_values(m, point), (point.reshape(3, 5) @ a.T).reshape(-1))
    assert isinstance(mg.dot(np.zeros((2, 5)), x), Const)

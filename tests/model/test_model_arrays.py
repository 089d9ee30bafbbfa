"""numpy on families: @, ufuncs, concatenate/stack/where/reshape build templates that evaluate like
numpy and stay as compact as their pieces; what cannot be one template is refused by name."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse

import modelgen as mg
from modelgen.model.evaluate import constraint_values, evaluate
from modelgen.model.expr import Apply, Const, Expr, Sum, VarRef

A = np.arange(6.0).reshape(2, 3) - 2.0
B = np.array([[1.0, 0.0], [0.0, 2.0], [3.0, 0.0], [0.0, -1.0]])
MASK = np.array([True, False, True, False])


def _families():
    m = mg.Model()
    x = m.var("x", (3, 4))
    y = m.var("y", (3, 4))
    point = np.random.default_rng(7).uniform(0.5, 1.5, m.n_vars)
    return m, x, y, point, point[:12].reshape(3, 4), point[12:].reshape(3, 4)


def _nodes(node: Expr) -> int:
    if isinstance(node, Apply):
        return 1 + sum(_nodes(a) for a in node.args)
    if isinstance(node, Sum):
        return 1 + _nodes(node.arg)
    return 1


# Each build runs on numpy arrays (the expected values) and on families (the template under test).
BUILDS = {
    "matrix @ family": lambda x, y: A @ x[:, :3].T,
    "matrix @ 2-D family": lambda x, y: A @ x[:, 1:],
    "family @ vector": lambda x, y: x @ np.arange(4.0),
    "vector @ family": lambda x, y: np.arange(3.0) @ x,
    "family @ matrix": lambda x, y: x @ B,
    "family @ family": lambda x, y: x @ y.T,
    "vector family @ vector family": lambda x, y: x[0] @ y[1],
    "np.matmul": lambda x, y: np.matmul(A, x[:, 2]),
    "np.dot": lambda x, y: np.dot(A, x[:, 0]) + np.dot(x, B)[0],
    "ufuncs": lambda x, y: np.cos(x) * np.exp(y) + np.sqrt(x) - np.log(y) / np.tanh(x),
    "more ufuncs": lambda x, y: np.arctan2(x, y) + np.power(x, 3) + np.square(y) + np.reciprocal(x) + np.abs(x - y),
    "ufunc arithmetic": lambda x, y: np.add(np.ones(4), x) * np.multiply(x, y) - np.subtract(y, 2) / np.divide(x, 3),
    "numpy scalar and array on the left": lambda x, y: np.float64(2.0) * x + np.arange(4.0) ** y - np.ones((3, 1)) / y,
    "concatenate": lambda x, y: np.concatenate([x * np.arange(4.0), y * 2.0], axis=0),
    "concatenate axis 1 of sums": lambda x, y: np.concatenate([np.sum(x * y, axis=1)[:, None], np.sum(y * x[0], axis=1)[:, None]], axis=1),
    "concatenate flat": lambda x, y: np.concatenate([x ** 2, y[1:] ** 3], axis=None),
    "stack": lambda x, y: np.stack([np.sin(x[0]) * y[1], np.sin(y[2]) * x[1]], axis=-1),
    "hstack and vstack": lambda x, y: np.hstack([x, y]) + np.vstack([x[0], y[1:]]).sum(),
    "hstack of scalars": lambda x, y: np.hstack([x[0, 0] * y[0, 0], x[1, 1] * y[2, 2]]),
    "where": lambda x, y: np.where(MASK, x ** 2 * 3.0, y ** 2 * np.arange(4.0)),
    "where broadcast": lambda x, y: np.where(MASK[None, :] & np.array([[True], [False], [True]]), x[0] * y, y[1] * x),
    "where of sums": lambda x, y: np.where(MASK[:3], np.sum(x * y, axis=1), np.sum(y * y, axis=1)),
    "reshape": lambda x, y: np.reshape(np.sum(x[:, None, :] * y[None, :, :], axis=-1) * x[:, :3], (-1, 3)),
    "ravel and transpose": lambda x, y: np.ravel(np.transpose(x * y)) + np.sum(x, axis=0).reshape(2, 2).ravel()[0],
    "method reshape and sum": lambda x, y: (x * y).reshape(2, 6).sum(axis=1),
}


@pytest.mark.parametrize("build", BUILDS.values(), ids=BUILDS.keys())
def test_numpy_operations_on_families_evaluate_like_numpy(build):
    m, x, y, point, xv, yv = _families()
    expected = build(xv, yv)
    family = build(x, y)
    assert isinstance(family, Expr) and family.shape == np.shape(expected)
    np.testing.assert_allclose(evaluate(family, point), expected, rtol=1e-13)
    declared = m.subject_to("c", family >= 0)
    np.testing.assert_allclose(constraint_values(m, point) - declared.lo, np.ravel(expected), rtol=1e-12, atol=1e-12)


def test_joined_families_are_written_and_read_back(tmp_path):
    m, x, y, point, xv, yv = _families()
    for number, build in enumerate(BUILDS.values()):
        m.subject_to(f"c{number}", build(x, y) >= 0)
    nlmap = mg.write_nl(m, tmp_path / "arrays")
    problem = mg.read_nl(nlmap.nl_path)
    in_file = mg.evaluate_constraints(problem, point[nlmap.var_perm])
    np.testing.assert_allclose(nlmap.to_model_order(in_file, "con"), constraint_values(m, point), rtol=1e-12, atol=1e-12)


def test_joining_and_choosing_keep_one_template():
    m, x, y, *_ = _families()
    piece = np.sin(x) * np.arange(4.0) + y ** 2
    joined = np.concatenate([piece, np.sin(y) * 2.0 + x ** 2], axis=0)
    assert _nodes(joined) == _nodes(piece) and joined.shape == (6, 4)
    chosen = np.where(MASK, x ** 2, y ** 2)
    assert isinstance(chosen, Apply) and isinstance(chosen.args[0], VarRef) and _nodes(chosen) == 3
    assert isinstance(chosen.args[1], Const) and chosen.args[1].is_scalar()  # the shared exponent stays one number
    sums = np.stack([mg.sum(x * y, axis=1), mg.sum(y * y, axis=1)])
    assert isinstance(sums, Sum) and sums.terms == 4 and sums.shape == (2, 3)


def test_variables_join_as_variables():
    m, x, y, point, xv, yv = _families()
    joined = mg.concatenate([x, y], axis=1)
    assert type(joined) is VarRef and joined.owner is m
    np.testing.assert_array_equal(evaluate(joined, point), np.concatenate([xv, yv], axis=1))
    np.testing.assert_array_equal(evaluate(mg.stack([x[0], y[0]]), point), np.stack([xv[0], yv[0]]))
    np.testing.assert_array_equal(evaluate(mg.where(MASK, x, y), point), np.where(MASK, xv, yv))
    np.testing.assert_array_equal(mg.concatenate([np.ones(2), np.zeros(1)]), [1, 1, 0])
    np.testing.assert_array_equal(mg.where(MASK, 1.0, 0.0), MASK)


def test_a_sparse_matrix_on_the_left_hands_matmul_to_the_family():
    _, x, *_ = _families()
    for matrix in (scipy.sparse.csr_matrix(A), scipy.sparse.csr_array(A)):
        assert matrix.__matmul__(x[:, 0]) is NotImplemented


@pytest.mark.parametrize("build, error, message", [
    (lambda x, y: x < 1, TypeError, r"strict inequalities .* write >= or <="),
    (lambda x, y: 1 > x, TypeError, r"strict inequalities"),
    (lambda x, y: np.ones(4) < x, TypeError, r"strict inequalities"),
    (lambda x, y: np.greater(x, y), TypeError, r"strict inequalities"),
    (lambda x, y: x != y, TypeError, r"!= is not a constraint"),
    (lambda x, y: np.floor(x), TypeError, r"numpy\.floor is not an operation of the \.nl model.*mg\.cos"),
    (lambda x, y: np.add.reduce(x), TypeError, r"numpy\.add\.reduce .*mg\.sum"),
    (lambda x, y: np.cos(x, out=np.zeros((3, 4))), TypeError, r"a = a \+ expr"),
    (lambda x, y: np.linalg.norm(x), TypeError, r"numpy\.linalg\.norm does not take modelgen expressions.*np\.concatenate"),
    (lambda x, y: np.sum(x, keepdims=True), TypeError, r"numpy\.sum on modelgen expressions takes \(a, axis\)"),
    (lambda x, y: np.asarray(x, dtype=float), TypeError, r"no numeric value"),
    (lambda x, y: np.concatenate([x, np.zeros((3, 4))]), mg.ModelError, r"one template .* var \(first\) and const"),
    (lambda x, y: np.concatenate([x ** 2, np.sin(y)]), mg.ModelError, r"pow\(var, const\) \(first\) and sin\(var\)"),
    (lambda x, y: np.concatenate([mg.sum(x, axis=1), mg.sum(y[:, :2], axis=1)]), mg.ModelError, r"sum\[4\]\(var\).*sum\[2\]\(var\)"),
    (lambda x, y: np.concatenate([x, y[:, :2]], axis=0), ValueError, r"piece 2 has shape \(3, 2\)"),
    (lambda x, y: np.stack([x, y[:2]]), ValueError, r"same shape"),
    (lambda x, y: np.where(MASK, x, 0.0), mg.ModelError, r"differ: var and const.*np\.flatnonzero"),
    (lambda x, y: np.where(x >= 0, x, y), TypeError, r"condition must be constant"),
    (lambda x, y: np.reshape(x, (5, 3)), ValueError, r"shape \(3, 4\) cannot be reshaped into \(5, 3\)"),
    (lambda x, y: x.reshape(4, 3, order="F"), ValueError, r"order='C'"),
    (lambda x, y: B @ x, ValueError, r"matmul: shapes \(4, 2\) and \(3, 4\) do not align"),
    (lambda x, y: x @ 2.0, ValueError, r"use \*"),
])
def test_what_cannot_be_a_template_is_refused_by_name(build, error, message):
    _, x, y, *_ = _families()
    with pytest.raises(error, match=message):
        build(x, y)


def test_an_array_operand_of_in_place_arithmetic_is_refused():
    _, x, *_ = _families()
    values = np.ones((3, 4))
    with pytest.raises(TypeError, match=r"a = a \+ expr"):
        values += x


def test_an_array_on_the_left_of_a_comparison_keeps_the_family_in_the_body():
    m = mg.Model()
    x = m.var("x", 3)
    for relation, lo, hi in ((np.ones(3) <= x, 0.0, np.inf), (np.float64(2.0) >= x, -np.inf, 0.0), (np.zeros(3) == x, 0.0, 0.0)):
        assert isinstance(relation.body, Apply) and relation.body.op == "sub" and relation.body.args[0] is x
        assert (relation.lo, relation.hi) == (lo, hi)

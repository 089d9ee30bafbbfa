"""Bounds a new user gets wrong: expression bounds of a family, initial values and fixings outside the
variable bounds (warned, naming the variable and the first instance), and the declared bounds kept."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

import modelgen as mg
from modelgen.model.evaluate import constraint_values


def test_an_expression_bound_moves_into_the_body():
    m = mg.Model()
    x = m.var("x", 3)
    y = m.var("y", 3)
    lower = m.subject_to("lower", x * 2, lb=y ** 2 + 1)
    upper = m.subject_to("upper", mg.sum(x), ub=y[0] * y[1])
    point = np.random.default_rng(1).uniform(0.5, 1.5, m.n_vars)
    xv, yv = point[:3], point[3:]
    values = constraint_values(m, point)
    np.testing.assert_allclose(values[:3] - lower.lo, 2 * xv - yv ** 2 - 1, rtol=1e-14)
    np.testing.assert_array_equal(lower.hi, np.inf)
    np.testing.assert_allclose(values[3] - upper.hi, xv.sum() - yv[0] * yv[1], rtol=1e-14)
    assert upper.lo[0] == -np.inf


@pytest.mark.parametrize("bounds, message", [
    ({"lb": "expression", "ub": 2.0}, r"constraint c: lb is an expression, and a range .* subject_to\('c_lo', expr >= lb\)"),
    ({"lb": 0.0, "ub": "expression"}, r"constraint c: ub is an expression"),
    ({"lb": "list"}, r"constraint c: lb must be numbers or one expression, got list \(join expressions with mg\.stack"),
    ({"ub": "relation"}, r"constraint c: ub must be numbers or one expression, got Relation"),
])
def test_bounds_that_are_not_one_expression_or_numbers_are_refused(bounds, message):
    m = mg.Model()
    x = m.var("x", 2)
    given = {"expression": x ** 2, "list": [x[0], 1.0], "relation": x >= 0}
    with pytest.raises(mg.ModelError, match=message):
        m.subject_to("c", x, **{k: given.get(v, v) for k, v in bounds.items()})


def test_an_initial_value_outside_the_bounds_is_warned_where_it_was_given():
    m = mg.Model()
    with pytest.warns(mg.ModelWarning, match=r"variable z\[1,0\]: initial value 7 is outside its bounds \[0, 1\]$") as record:
        z = m.var("z", (2, 2), lb=0, ub=1, init=[[0, 1], [7, 0.5]])
    assert record[0].filename == __file__
    with pytest.warns(mg.ModelWarning, match=r"variable z\[0,1\]: initial value -2 is outside its bounds \[0, 1\] \(2 values are outside\)"):
        z.init = [[0.5, -2], [3, 1]]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        z.init = 1.0
        m.var("free", 3, init=[1e30, -5, 0])


def test_fixing_outside_the_declared_bounds_is_warned_and_the_bounds_come_back():
    m = mg.Model()
    x = m.var("x", 4, lb=[0, 0, -1, 1], ub=[1, 2, 1, 3], init=[0.5, 0.5, 0.5, 2])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        x.fix(0.25, mask=[True, False, False, False])
    with pytest.warns(mg.ModelWarning, match=r"variable x\[3\]: fixed at 5, outside its declared bounds \[1, 3\]; .*unfix\(\)") as record:
        x.fix([0.25, 1.0, 0.0, 5.0], mask=[False, True, True, True])
    assert record[0].filename == __file__
    np.testing.assert_array_equal(x.lb, [0.25, 1, 0, 5])  # what the .nl file gets: the fixed values
    np.testing.assert_array_equal(x.ub, [0.25, 1, 0, 5])
    np.testing.assert_array_equal(x.fixed, [True, True, True, True])
    np.testing.assert_array_equal(x.declared_lb, [0, 0, -1, 1])
    np.testing.assert_array_equal(x.declared_ub, [1, 2, 1, 3])
    with pytest.warns(mg.ModelWarning, match=r"variable x\[0\]: fixed at 9, outside its declared bounds \[0, 1\]"):
        x.fix(9.0, mask=[True, False, False, False])  # fixed again: checked against the declared bounds
    x.unfix(mask=[True, False, False, True])
    np.testing.assert_array_equal(x.lb, [0, 1, 0, 1])
    np.testing.assert_array_equal(x.ub, [1, 1, 0, 3])
    np.testing.assert_array_equal(x.fixed, [False, True, True, False])
    x.unfix()
    np.testing.assert_array_equal(x.lb, [0, 0, -1, 1])
    assert not x.fixed.any()

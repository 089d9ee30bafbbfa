"""SCIP (through pyscipopt) reads our integer and binary variables and solves small MILP, MIQCP and
MINLP models to optima known by hand or by enumerating every integer point."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import modelgen as mg
from nl_test_models import ex1222

pyscipopt = pytest.importorskip("pyscipopt", reason="pyscipopt is installed by the test setup (bash setup.sh)")

WEIGHTS = np.array([12, 7, 11, 8, 9, 6, 5])
VALUES = np.array([24, 13, 23, 15, 16, 11, 9])
CAPACITY = 26


def knapsack() -> tuple[mg.Model, float]:
    """A 0-1 knapsack (MILP) with a suffix beside it, which SCIP must ignore; optimum by enumeration."""
    m = mg.Model("knapsack")
    take = m.var("take", len(WEIGHTS), binary=True)
    m.maximize(mg.sum(VALUES * take))
    m.subject_to("capacity", mg.sum(WEIGHTS * take) <= CAPACITY)
    m.suffix("priority", take, np.arange(1, len(WEIGHTS) + 1))
    best = max(VALUES @ np.array(bits) for bits in itertools.product([0, 1], repeat=len(WEIGHTS))
               if WEIGHTS @ np.array(bits) <= CAPACITY)
    return m, float(best)


def circle_lattice() -> tuple[mg.Model, float]:
    """MIQCP: max 3x + 2y + 4b with x, y integer in 0..5, b binary, x² + y² + 6b <= 14; by enumeration 14."""
    m = mg.Model("miqcp")
    v = m.var("v", 2, lb=0, ub=5, integer=True)
    b = m.var("b", binary=True)
    m.maximize(3 * v[0] + 2 * v[1] + 4 * b)
    m.subject_to("disk", v[0] ** 2 + v[1] ** 2 + 6 * b <= 14)
    best = max(3 * x + 2 * y + 4 * z for x, y, z in itertools.product(range(6), range(6), range(2))
               if x * x + y * y + 6 * z <= 14)
    return m, float(best)


def integer_in_both() -> tuple[mg.Model, float]:
    """MINLP with an integer nonlinear in both the objective and a constraint:
    min (n - 2.6)² + (z - 1)² with n·z >= 3: n = 3, z = 1 gives 0.16 (n = 2 needs z >= 1.5: 0.61)."""
    m = mg.Model("minlp")
    n = m.var("n", lb=0, ub=5, integer=True)
    z = m.var("z", lb=0, ub=3, init=1)
    m.minimize((n - 2.6) ** 2 + (z - 1) ** 2)
    m.subject_to("product", n * z >= 3)
    return m, 0.16


def ex1222_known() -> tuple[mg.Model, float]:
    """MINLPLib's ex1222: b = 0 is infeasible (x0 <= 0); with b = 1, x1 <= -2.1 needs exp(x0 - 0.2) >= 2.1."""
    return ex1222(), 5 * (math.log(2.1) - 0.3) ** 2 + 0.1


MODELS = {"knapsack": knapsack, "miqcp": circle_lattice, "minlp": integer_in_both, "ex1222": ex1222_known}


@pytest.mark.parametrize("binary", [False, True])
@pytest.mark.parametrize("name", sorted(MODELS))
def test_scip_solves_discrete_models_to_known_optima(tmp_path, name, binary):
    model, optimum = MODELS[name]()
    nlmap = mg.write_nl(model, tmp_path / name, binary=binary)
    scip = pyscipopt.Model()
    scip.hideOutput()
    scip.readProblem(str(nlmap.nl_path))
    scip.setParam("limits/time", 30)
    kinds = {v.name: v.vtype() for v in scip.getVars()}
    for array in model.variables.values():
        names = [f"{array.name}[{i}]" for i in range(array.size)] if array.shape else [array.name]
        expected = {"CONTINUOUS"} if not array.integer else {"BINARY"} if (array.lb >= 0).all() and (array.ub <= 1).all() else {"INTEGER"}
        assert {kinds[n] for n in names} == expected, array.name
    scip.optimize()
    assert scip.getStatus() == "optimal"
    assert scip.getObjVal() == pytest.approx(optimum, rel=1e-6, abs=1e-6)
    for array in model.variables.values():
        if array.integer:
            names = [f"{array.name}[{i}]" for i in range(array.size)] if array.shape else [array.name]
            values = np.array([scip.getVal(v) for v in scip.getVars() if v.name in names])
            np.testing.assert_allclose(values, np.round(values), atol=1e-9)

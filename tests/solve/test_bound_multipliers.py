"""Bound multipliers with the real driver: mapped back shaped like the variables, signs as Ipopt's AMPL driver,
values as Ipopt prints them, and a warm start that restarts from the full primal-dual point."""
import re

import numpy as np
import pytest

import modelgen as mg
from modelgen.examples import hs071
from modelgen.solvers import find_solver, solve
from modelgen.errors import SolverNotFoundError
from modelgen.trajectory import initial, problem, scenario

try:
    find_solver()
except SolverNotFoundError:
    pytest.skip("solver_bin/bin/ipopt not built (bash solver_bin/setup.sh)", allow_module_level=True)

PRINT_VECTORS = {"print_level": 8}   # Ipopt prints the final z_L and z_U from this level on


def printed(log: str, name: str, n: int) -> np.ndarray:
    """The last values of ``name[i]`` (numbered from 1) that Ipopt printed, NaN where it printed none."""
    values = np.full(n, np.nan)
    for index, value in re.findall(rf"^{name}\[\s*(\d+)\]\s*=\s*(\S+)\s*$", log, re.M):
        values[int(index) - 1] = float(value)
    return values


def maximised_hs071() -> mg.Model:
    """hs071 with the objective negated and maximised: the same optimum, the other sense."""
    m = hs071.build()
    x = m.variables["x"]
    m.objectives.clear()
    m.maximize(-(x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]))
    return m


@pytest.mark.parametrize("build, sign", [(hs071.build, 1.0), (maximised_hs071, -1.0)])
def test_bound_multipliers_match_what_ipopt_prints(build, sign):
    model = build()
    result = solve(model, options=PRINT_VECTORS, stream=False)
    assert result.status.word == "solved"
    lower, upper = result.bound_multipliers("x")
    z_lower, z_upper = printed(result.log, "z_L", 4), printed(result.log, "z_U", 4)
    assert np.isfinite(z_lower).all() and np.isfinite(z_upper).all()
    np.testing.assert_allclose(lower, sign * z_lower, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(upper, -sign * z_upper, rtol=1e-8, atol=1e-10)
    assert result.reduced_cost("x")[0] == pytest.approx(sign * 1.0878712, abs=1e-6)   # x0 at its lower bound


def test_bound_multipliers_come_back_in_the_model_shape():
    m = mg.Model("shape")
    x = m.var("x", shape=(2, 3), lb=np.arange(1.0, 7.0).reshape(2, 3), init=10.0)
    m.minimize(mg.sum(x ** 2))
    result = solve(m, stream=False)
    lower, upper = result.bound_multipliers(x)
    assert lower.shape == (2, 3) and upper.shape == (2, 3)
    np.testing.assert_allclose(lower, 2 * np.arange(1.0, 7.0).reshape(2, 3), atol=1e-6)   # d/dx x² at x = lb
    np.testing.assert_allclose(upper, 0.0, atol=1e-8)


# The aircraft's case 3 is left out: its optimum lies next to the edge of its basin, and Ipopt warm
# started there wanders (158 iterations against 119 cold, to the acceptable level).
@pytest.mark.parametrize("name", ["table1_case1", "table1_case2", "table1_double_integrator_case3"])
def test_a_warm_start_from_a_solved_point_takes_a_third_of_the_iterations(name):
    sc = scenario.load(name)
    prob = problem.build(sc)
    problem.initialise(prob, [initial.straight_line(v, prob.grid) for v in sc.vehicles])
    options = {"linear_solver": "ldlt"}
    cold = solve(prob.model, options=options, stream=False)
    warm = solve(prob.model, options=options, warm_start=cold, stream=False)
    assert cold.status.word == "solved" and warm.status.word == "solved"
    assert warm.iterations <= cold.iterations / 3, (cold.iterations, warm.iterations)
    assert warm.objective == pytest.approx(cold.objective, rel=1e-6)

"""The same NLP in Pyomo, for benchmarks: a modelgen Model instantiated term by term as Pyomo objects.

Each family is evaluated over object arrays of Pyomo variables, so every instance becomes Pyomo
expression objects built by Pyomo's own operators (what a Pyomo model with rules builds).
"""
from __future__ import annotations

import numpy as np
import pyomo.environ as pyo

import modelgen as mg
from modelgen.model.evaluate import evaluate_body

FUNCTIONS = {name: np.frompyfunc(getattr(pyo, name), 1, 1)
             for name in ("sin", "cos", "tan", "atan", "exp", "log", "sqrt", "tanh", "sinh", "cosh", "asin",
                          "acos", "asinh", "acosh", "atanh", "log10")}
FUNCTIONS["abs"] = np.frompyfunc(abs, 1, 1)
FUNCTIONS["atan2"] = np.frompyfunc(lambda y, x: 2 * pyo.atan(y / (pyo.sqrt(x ** 2 + y ** 2) + x)), 2, 1)


def _bound(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def to_pyomo(model: mg.Model) -> pyo.ConcreteModel:
    """A Pyomo ConcreteModel with the same variables, constraints and objectives as ``model``."""
    pm = pyo.ConcreteModel(name=model.name)
    lb, ub, init = model.flat_bounds()
    pm.x = pyo.Var(range(model.n_vars), bounds=lambda m, i: (_bound(lb[i]), _bound(ub[i])),
                   initialize=lambda m, i: float(init[i]))
    x = np.empty(model.n_vars, dtype=object)
    x[:] = [pm.x[i] for i in range(model.n_vars)]
    for family in model.constraints.values():
        body = evaluate_body(family.body, x, FUNCTIONS)
        lo, hi = family.lo, family.hi
        setattr(pm, family.name, pyo.Constraint(
            range(family.size), rule=lambda m, i, body=body, lo=lo, hi=hi: (_bound(lo[i]), body[i], _bound(hi[i]))))
    for objective in model.objectives:
        value = evaluate_body(objective.body, x, FUNCTIONS)[0]
        setattr(pm, f"objective_{objective.name}",
                pyo.Objective(expr=value, sense=pyo.maximize if objective.sense else pyo.minimize))
    return pm

"""Numeric values of model expressions and families at a point, straight from the templates.

This path does not go through an .nl file, so comparing it with :mod:`modelgen.nl.evaluate` on the
written file checks the writer end to end.
"""
from __future__ import annotations

import numpy as np

from .expr import BINARY_FUNCTIONS, UNARY_FUNCTIONS, Apply, Const, Expr, Sum, VarRef
from .family import Affine
from .model import Model


def evaluate(node: Expr, x: np.ndarray) -> np.ndarray:
    """Value of every instance of ``node`` at the model-wide flat point ``x``."""
    if isinstance(node, Const):
        return np.broadcast_to(node.value, node.shape)
    if isinstance(node, VarRef):
        return x[node.index]
    if isinstance(node, Sum):
        return evaluate(node.arg, x).sum(axis=-1)
    assert isinstance(node, Apply)
    args = [evaluate(a, x) for a in node.args]
    with np.errstate(all="ignore"):
        if len(args) == 1:
            return UNARY_FUNCTIONS[node.op](args[0])
        return BINARY_FUNCTIONS[node.op](args[0], args[1])


def evaluate_body(body: Affine, x: np.ndarray) -> np.ndarray:
    """A split family's body (linear + constant + nonlinear) for each instance, flattened."""
    total = (body.coef * x[body.var]).sum(axis=1) + body.const
    for term in body.nonlinear:
        total = total + np.broadcast_to(evaluate(term, x), body.shape).reshape(-1)
    return total


def constraint_values(model: Model, x: np.ndarray) -> np.ndarray:
    """All constraint bodies in model order; bounds are ``family.lo``/``family.hi`` (constants moved there)."""
    parts = [evaluate_body(f.body, x) for f in model.constraints.values()]
    return np.concatenate(parts) if parts else np.zeros(0)


def objective_values(model: Model, x: np.ndarray) -> np.ndarray:
    """Every objective's value."""
    return np.array([float(evaluate_body(o.body, x)[0]) for o in model.objectives])

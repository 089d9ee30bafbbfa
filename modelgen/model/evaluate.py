"""Numeric values of model expressions and families at a point, straight from the templates.

This path does not go through an .nl file, so comparing it with :mod:`modelgen.nl.evaluate` on the
written file checks the writer end to end.
"""
from __future__ import annotations

from typing import Any, Callable, Mapping

import numpy as np

from .expr import BINARY_FUNCTIONS, UNARY_FUNCTIONS, Apply, Const, Expr, GroupSum, Sum, VarRef, group_totals
from .family import Affine
from .model import Model


def evaluate(node: Expr, x: np.ndarray, functions: Mapping[str, Callable[..., Any]] | None = None) -> np.ndarray:
    """Value of every instance of ``node`` at the model-wide flat point ``x``.

    ``functions`` replaces the numpy implementation of operators by name; with object arrays of
    another tool's variables as ``x`` this instantiates the model in that tool.
    """
    if isinstance(node, Const):
        return np.broadcast_to(node.value, node.shape)
    if isinstance(node, VarRef):
        return x[node.index]
    if isinstance(node, Sum):
        return evaluate(node.arg, x, functions).sum(axis=-1)
    if isinstance(node, GroupSum):
        return group_totals(np.broadcast_to(evaluate(node.arg, x, functions), node.arg.shape), node.indptr).reshape(node.shape)
    assert isinstance(node, Apply)
    args = [evaluate(a, x, functions) for a in node.args]
    table = {**UNARY_FUNCTIONS, **BINARY_FUNCTIONS, **(functions or {})}
    with np.errstate(all="ignore"):
        return table[node.op](*args)


def evaluate_body(body: Affine, x: np.ndarray, functions: Mapping[str, Callable[..., Any]] | None = None) -> np.ndarray:
    """A split family's body (linear + constant + nonlinear) for each instance, flattened."""
    total = (body.coef * x[body.var]).sum(axis=1) + body.const
    for term in body.nonlinear:
        total = total + np.broadcast_to(evaluate(term, x, functions), body.shape).reshape(-1)
    return total


def constraint_values(model: Model, x: np.ndarray) -> np.ndarray:
    """All constraint bodies in model order; bounds are ``family.lo``/``family.hi`` (constants moved there)."""
    parts = [evaluate_body(f.body, x) for f in model.constraints.values()]
    return np.concatenate(parts) if parts else np.zeros(0)


def objective_values(model: Model, x: np.ndarray) -> np.ndarray:
    """Every objective's value."""
    return np.array([float(evaluate_body(o.body, x)[0]) for o in model.objectives])

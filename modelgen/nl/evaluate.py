"""Numeric evaluation of a read .nl problem: objective and constraint bodies at given points.

Used to check files against values computed elsewhere (the corpus manifest, CasADi) and to compute
a solution's objective independently of the solver. ``x`` may be one point (shape ``(n,)``) or
several as columns (shape ``(n, P)``); all arithmetic is numpy's, so points evaluate together.
"""
from __future__ import annotations

import numpy as np

from .reader import Node, NLProblem

_UNARY = {
    15: np.abs, 16: np.negative, 37: np.tanh, 38: np.tan, 39: np.sqrt, 40: np.sinh, 41: np.sin,
    42: np.log10, 43: np.log, 44: np.exp, 45: np.cosh, 46: np.cos, 47: np.arctanh, 49: np.arctan,
    50: np.arcsinh, 51: np.arcsin, 52: np.arccosh, 53: np.arccos, 13: np.floor, 14: np.ceil,
    77: np.square,
}
_BINARY = {
    0: np.add, 1: np.subtract, 2: np.multiply, 3: np.divide, 5: np.power, 48: np.arctan2,
    76: np.power, 78: np.power,
}
_NARY = {54: lambda args: sum(args[1:], args[0]), 11: lambda args: np.minimum.reduce(args),
         12: lambda args: np.maximum.reduce(args)}


def postfix(node: Node) -> list[Node]:
    """The tree as a postfix token list (children before their operator), built without recursion."""
    out: list[Node] = []
    stack: list[tuple[Node, bool]] = [(node, False)]
    while stack:
        item, expanded = stack.pop()
        if item[0] != "o" or expanded:
            out.append(item)
            continue
        stack.append((item, True))
        stack.extend((arg, False) for arg in reversed(item[2]))
    return out


def evaluate_expression(node: Node, values: np.ndarray) -> np.ndarray:
    """Value of one expression; ``values`` holds the variables then the defined variables."""
    stack: list[np.ndarray] = []
    with np.errstate(all="ignore"):
        for token in postfix(node):
            kind = token[0]
            if kind == "n":
                stack.append(np.asarray(token[1]))
            elif kind == "v":
                stack.append(values[token[1]])
            else:
                code, nargs = token[1], len(token[2])
                args = stack[len(stack) - nargs:]
                del stack[len(stack) - nargs:]
                if code in _NARY:
                    stack.append(_NARY[code](args))
                elif nargs == 1:
                    stack.append(_UNARY[code](args[0]))
                else:
                    stack.append(_BINARY[code](args[0], args[1]))
    return stack[0]


def _with_defined(problem: NLProblem, x: np.ndarray) -> np.ndarray:
    """Variables followed by every defined variable's value, computed in file order."""
    x = np.asarray(x, dtype=float)
    if x.shape[0] != problem.n_vars:
        raise ValueError(f"{problem.path}: expected {problem.n_vars} variable values, got {x.shape[0]}")
    if not problem.defined:
        return x
    values = np.concatenate([x, np.zeros((len(problem.defined),) + x.shape[1:])])
    for dv in problem.defined:
        total = evaluate_expression(dv.expr, values)
        for j, coef in dv.linear:
            total = total + coef * values[j]
        values[dv.index] = total
    return values


def _linear(terms: dict[int, float], values: np.ndarray) -> np.ndarray:
    if not terms:
        return np.zeros(values.shape[1:])
    idx = np.fromiter(terms.keys(), dtype=np.int64, count=len(terms))
    coef = np.fromiter(terms.values(), dtype=float, count=len(terms))
    return np.tensordot(coef, values[idx], axes=1)


def evaluate_objective(problem: NLProblem, x: np.ndarray, i: int = 0) -> float | np.ndarray:
    """Objective ``i`` (in the file's own sense) at ``x``."""
    values = _with_defined(problem, x)
    result = evaluate_expression(problem.obj_exprs[i], values) + _linear(problem.gradients[i], values)
    return float(result) if np.ndim(result) == 0 else result


def evaluate_constraints(problem: NLProblem, x: np.ndarray) -> np.ndarray:
    """Every constraint body (nonlinear part plus linear part, bounds not subtracted) at ``x``."""
    values = _with_defined(problem, x)
    shape = (problem.n_cons,) + values.shape[1:]
    out = np.empty(shape)
    for i, expr in enumerate(problem.con_exprs):
        out[i] = evaluate_expression(expr, values) + _linear(problem.jacobian[i], values)
    return out

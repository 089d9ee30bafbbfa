"""numpy's array operations on expression families: ``@``, concatenate, stack, where and reshape,
and the tables that route numpy's own ufuncs and functions (``np.cos(x)``, ``np.concatenate``) here.

A family is one template whose leaves hold per-instance arrays, so joining or selecting families
works leaf by leaf: the pieces must be the same template (the same operators in the same places and
the same numbers of summed terms), and the result is one template again, as compact as its pieces.
Pieces of different templates are different families; each becomes a constraint family of its own.
"""
from __future__ import annotations

import inspect
import sys
from typing import Any, Callable, Sequence

import numpy as np

from ..errors import ModelError
from .expr import NOT_EQUAL, STRICT_INEQUALITY, Apply, ArrayLike, Const, Expr, Relation, Sum, VarRef, apply, as_expr, dot, map_leaves, sum_

MODELGEN_FUNCTIONS = (
    "mg.sin, mg.cos, mg.tan, mg.asin, mg.acos, mg.atan, mg.atan2, mg.sinh, mg.cosh, mg.tanh, mg.asinh, "
    "mg.acosh, mg.atanh, mg.exp, mg.log, mg.log10, mg.sqrt, mg.abs"
)

_UFUNC_OPS: dict[np.ufunc, str] = {
    np.add: "add", np.subtract: "sub", np.multiply: "mul", np.divide: "div", np.power: "pow",
    np.float_power: "pow", np.arctan2: "atan2", np.negative: "neg", np.absolute: "abs", np.fabs: "abs",
    np.sin: "sin", np.cos: "cos", np.tan: "tan", np.arcsin: "asin", np.arccos: "acos", np.arctan: "atan",
    np.sinh: "sinh", np.cosh: "cosh", np.tanh: "tanh", np.arcsinh: "asinh", np.arccosh: "acosh",
    np.arctanh: "atanh", np.exp: "exp", np.log: "log", np.log10: "log10", np.sqrt: "sqrt",
}


def _strict(left: ArrayLike, right: ArrayLike) -> Relation:
    raise TypeError(STRICT_INEQUALITY)


def _not_equal(left: ArrayLike, right: ArrayLike) -> Relation:
    raise TypeError(NOT_EQUAL)


_UFUNC_SPECIAL: dict[np.ufunc, Callable[..., Any]] = {
    np.positive: as_expr,
    np.square: lambda x: apply("pow", x, 2.0),
    np.reciprocal: lambda x: apply("div", 1.0, x),
    np.matmul: lambda a, b: matmul(a, b),  # defined below
    # `array <= x` is `x >= array`, as Python's reflected comparison made it: the body stays `x - array`
    np.greater_equal: lambda a, b: a >= b if isinstance(a, Expr) else b <= a,
    np.less_equal: lambda a, b: a <= b if isinstance(a, Expr) else b >= a,
    np.equal: lambda a, b: a == b if isinstance(a, Expr) else b == a,
    np.less: _strict,
    np.greater: _strict,
    np.not_equal: _not_equal,
}


def array_ufunc(ufunc: np.ufunc, method: str, *inputs: Any, **kwargs: Any) -> Any:
    """``Expr.__array_ufunc__``: a numpy ufunc on expressions as our node, or a TypeError naming ours."""
    name = f"numpy.{ufunc.__name__}"
    if "out" in kwargs:
        raise TypeError(
            f"{name}(..., out=...): a numpy array cannot hold an expression in place; "
            "write a = a + expr rather than a += expr"
        )
    if method != "__call__":
        raise TypeError(f"{name}.{method} does not take modelgen expressions: use mg.sum for sums over axes")
    if kwargs:
        raise TypeError(f"{name} on modelgen expressions takes no keyword arguments (got {', '.join(kwargs)})")
    if ufunc in _UFUNC_OPS:
        return apply(_UFUNC_OPS[ufunc], *inputs)
    if ufunc in _UFUNC_SPECIAL:
        return _UFUNC_SPECIAL[ufunc](*inputs)
    raise TypeError(
        f"{name} is not an operation of the .nl model, so it does not take modelgen expressions; "
        f"the functions on expressions are {MODELGEN_FUNCTIONS}, the arithmetic operators and @ "
        f"(numpy's ufuncs of the same names map to them)"
    )


def _template(node: Expr) -> str:
    """The shape of a template as text, ``mul(const, sum[4](pow(var, const)))``: equal text, same template."""
    if isinstance(node, Const):
        return "const"
    if isinstance(node, VarRef):
        return "var"
    if isinstance(node, Apply):
        return f"{node.op}({', '.join(_template(a) for a in node.args)})"
    if isinstance(node, Sum):
        return f"sum[{node.terms}]({_template(node.arg)})"
    return type(node).__name__


def _same_templates(nodes: Sequence[Expr], what: str) -> None:
    first = _template(nodes[0])
    for number, node in enumerate(nodes[1:], start=2):
        other = _template(node)
        if other != first:
            raise ModelError(
                f"{what}: a family is one template for all its instances, and these differ: "
                f"{first} (first) and {other} (piece {number}); declare a constraint family for each "
                "(or add their sums), or build both from the same template over index arrays"
            )


def _zip(nodes: Sequence[Expr], fulls: Sequence[tuple[int, ...]], extra: int,
         join: Callable[[list[np.ndarray], int], np.ndarray], what: str) -> Expr:
    """One template from same-template ``nodes``: each leaf is ``join`` of their leaves, broadcast to ``fulls``."""
    first = nodes[0]
    if isinstance(first, Const):
        if all(n.is_scalar() and float(n.value) == float(first.value) for n in nodes):
            return first
        return Const(join([np.broadcast_to(n.value, f) for n, f in zip(nodes, fulls)], extra))
    if isinstance(first, VarRef):
        if any(n.owner is not first.owner for n in nodes):
            raise ModelError(f"{what}: the pieces hold variables of different models")
        return VarRef(join([np.broadcast_to(n.index, f) for n, f in zip(nodes, fulls)], extra), first.owner)
    if isinstance(first, Apply):
        return Apply(first.op, tuple(_zip([n.args[i] for n in nodes], fulls, extra, join, what)
                                     for i in range(len(first.args))))
    if isinstance(first, Sum):
        return Sum(_zip([n.arg for n in nodes], [f + (first.terms,) for f in fulls], extra + 1, join, what))
    raise ModelError(f"{what}: templates holding {type(first).__name__} nodes cannot be joined")


def _leafwise(node: Expr, fn: Callable[[np.ndarray, int], np.ndarray]) -> Expr:
    """``map_leaves``, also for a scalar constant (which ``map_leaves`` leaves alone)."""
    if isinstance(node, Const):
        return Const(fn(np.asarray(node.value), 0))
    return map_leaves(node, fn)


def _axis(axis: int, ndim: int, what: str) -> int:
    if not -ndim <= axis < ndim:
        raise np.exceptions.AxisError(axis, ndim, what)
    return axis % ndim


def concatenate(arrays: Sequence[ArrayLike], axis: int | None = 0) -> Any:
    """Join families along ``axis`` (flattened first when None), as ``numpy.concatenate``.

    The pieces must be the same template (see the module's docstring); numbers and arrays join
    other numbers and arrays only, as a family of constants is a template of its own.
    """
    if not any(isinstance(a, Expr) for a in arrays):
        return np.concatenate(arrays, axis=axis)
    pieces = [as_expr(a) for a in arrays]
    if axis is None:
        pieces, axis = [reshape(p, -1) for p in pieces], 0
    if any(p.ndim == 0 for p in pieces):
        raise ValueError("concatenate: zero-dimensional expressions cannot be concatenated (mg.stack joins them)")
    ndim = pieces[0].ndim
    axis = _axis(axis, ndim, "concatenate")
    for number, piece in enumerate(pieces[1:], start=2):
        if piece.ndim != ndim or piece.shape[:axis] + piece.shape[axis + 1:] != pieces[0].shape[:axis] + pieces[0].shape[axis + 1:]:
            raise ValueError(
                f"concatenate: piece {number} has shape {piece.shape}, which does not match {pieces[0].shape} "
                f"outside axis {axis}"
            )
    _same_templates(pieces, "concatenate")
    return _zip(pieces, [p.shape for p in pieces], 0, lambda leaves, extra: np.concatenate(leaves, axis=axis),
                "concatenate")


def stack(arrays: Sequence[ArrayLike], axis: int = 0) -> Any:
    """Join same-shape families along a new ``axis``, as ``numpy.stack`` (same templates, as concatenate)."""
    if not any(isinstance(a, Expr) for a in arrays):
        return np.stack(arrays, axis=axis)
    pieces = [as_expr(a) for a in arrays]
    shape = pieces[0].shape
    if any(p.shape != shape for p in pieces):
        raise ValueError(f"stack: all pieces must have the same shape, got {[p.shape for p in pieces]}")
    axis = _axis(axis, len(shape) + 1, "stack")
    return concatenate([_leafwise(p, lambda a, extra: np.expand_dims(a, axis)) for p in pieces], axis=axis)


def hstack(arrays: Sequence[ArrayLike]) -> Any:
    """``numpy.hstack``: concatenate along axis 1, or axis 0 for one-dimensional pieces (and scalars)."""
    pieces = [reshape(p, 1) if p.ndim == 0 else p for p in map(as_expr, arrays)]
    return concatenate(pieces, axis=0 if all(p.ndim <= 1 for p in pieces) else 1)


def vstack(arrays: Sequence[ArrayLike]) -> Any:
    """``numpy.vstack``: one-dimensional pieces become rows, then concatenate along axis 0."""
    pieces = [as_expr(a) for a in arrays]
    return concatenate([reshape(p, (1, -1)) if p.ndim <= 1 else p for p in pieces], axis=0)


def where(condition: ArrayLike, a: ArrayLike, b: ArrayLike) -> Any:
    """``a`` where the constant boolean ``condition`` holds, ``b`` elsewhere, as ``numpy.where``.

    ``a`` and ``b`` must be the same template: each leaf is then chosen instance by instance, and
    every instance keeps only its own terms. Different templates are refused rather than written as
    ``condition * a + (1 - condition) * b``, which would put both forms, one weighted by zero, into
    every instance of the file.
    """
    if isinstance(condition, (Expr, Relation)):
        raise TypeError(
            "where: the condition must be constant (numbers or a boolean array); a condition on variables "
            "is not in the .nl model of a smooth problem"
        )
    if not isinstance(a, Expr) and not isinstance(b, Expr):
        return np.where(condition, a, b)
    condition = np.asarray(condition, dtype=bool)
    left, right = as_expr(a), as_expr(b)
    shape = np.broadcast_shapes(condition.shape, left.shape, right.shape)
    if _template(left) != _template(right):
        raise ModelError(
            f"where: a family is one template for all its instances, and the two choices differ: "
            f"{_template(left)} and {_template(right)}; declare a constraint family for each on the index "
            "arrays np.flatnonzero(condition) and np.flatnonzero(~condition), or write "
            "condition * a + (1 - condition) * b to write both forms into every instance"
        )

    def choose(leaves: list[np.ndarray], extra: int) -> np.ndarray:
        return np.where(condition.reshape(condition.shape + (1,) * extra), leaves[0], leaves[1])

    chosen = _zip([left, right], [shape, shape], 0, choose, "where")
    if isinstance(chosen, Const) and chosen.shape != shape:
        return Const(np.broadcast_to(chosen.value, shape))
    return chosen


def _resolve_shape(old: tuple[int, ...], shape: int | Sequence[int]) -> tuple[int, ...]:
    new = [int(shape)] if isinstance(shape, (int, np.integer)) else [int(s) for s in shape]
    size = int(np.prod(old, dtype=np.int64))
    unknown = [i for i, s in enumerate(new) if s == -1]
    known = int(np.prod([s for s in new if s != -1], dtype=np.int64))
    if len(unknown) > 1 or any(s < -1 for s in new):
        raise ValueError(f"reshape: {tuple(new)} is not a shape (at most one -1, no other negative size)")
    if unknown and known and size % known == 0:
        new[unknown[0]] = size // known
    if int(np.prod(new, dtype=np.int64)) != size or -1 in new:
        raise ValueError(f"reshape: a family of shape {old} cannot be reshaped into {tuple(new)}")
    return tuple(new)


def reshape(expr: ArrayLike, shape: int | Sequence[int], order: str = "C") -> Any:
    """The family with a new shape of the same size, as ``numpy.reshape`` (C order only)."""
    if not isinstance(expr, Expr):
        return np.reshape(expr, shape, order=order)
    if order != "C":
        raise ValueError(f"reshape: only order='C' is supported on expressions, got order={order!r}")
    new = _resolve_shape(expr.shape, shape)
    return _leafwise(expr, lambda a, extra: a.reshape(new + a.shape[a.ndim - extra:]))


def ravel(expr: ArrayLike, order: str = "C") -> Any:
    """``numpy.ravel``: the family as one axis, in C order."""
    return reshape(expr, -1, order)


def _swap_last(expr: Expr) -> Expr:
    order = tuple(range(expr.ndim - 2)) + (expr.ndim - 1, expr.ndim - 2)
    return expr.transpose(order)


def _constant_matrix(value: Any) -> Any:
    """A scipy.sparse matrix as it is (``dot`` takes it), anything else as a float array."""
    sparse = sys.modules.get("scipy.sparse")
    if sparse is not None and sparse.issparse(value):
        if value.ndim != 2:
            raise ValueError(f"matmul: a sparse operand must be two-dimensional, got shape {value.shape}")
        return value
    return np.asarray(value, dtype=float)


def _check_aligned(left_shape: tuple[int, ...], right_shape: tuple[int, ...]) -> None:
    if not left_shape or not right_shape:
        raise ValueError("matmul: an operand is a scalar; use * to multiply by a scalar")
    inner = right_shape[0] if len(right_shape) == 1 else right_shape[-2]
    if left_shape[-1] != inner:
        raise ValueError(
            f"matmul: shapes {left_shape} and {right_shape} do not align ({left_shape[-1]} against {inner})"
        )


def matmul(left: ArrayLike, right: ArrayLike) -> Any:
    """``left @ right`` as numpy defines it, with expressions on either side or both.

    A constant side (a dense array or a scipy.sparse matrix) goes to :func:`~modelgen.model.expr.dot`,
    which leaves structural zeros out; two expressions give sums of products.
    """
    if not isinstance(left, Expr) and not isinstance(right, Expr):
        return left @ right
    if isinstance(left, Expr) and isinstance(right, Expr):
        return _bilinear(left, right)
    if isinstance(right, Expr):
        matrix = _constant_matrix(left)
        _check_aligned(matrix.shape, right.shape)
        if matrix.ndim > 2:
            raise ValueError(f"matmul: a constant of shape {matrix.shape}: stacks of constant matrices are not supported")
        if matrix.ndim == 1:
            product = dot(matrix[None, :], right if right.ndim == 1 else _swap_last(right))
            return product[..., 0]
        return dot(matrix, right) if right.ndim == 1 else _swap_last(dot(matrix, _swap_last(right)))
    matrix = _constant_matrix(right)
    _check_aligned(left.shape, matrix.shape)
    if matrix.ndim > 2:
        raise ValueError(f"matmul: a constant of shape {matrix.shape}: stacks of constant matrices are not supported")
    if matrix.ndim == 1:
        return dot(matrix[None, :], left)[..., 0]
    return dot(matrix.T, left)


def _bilinear(left: Expr, right: Expr) -> Expr:
    _check_aligned(left.shape, right.shape)
    row, column = left.ndim == 1, right.ndim == 1
    a = left[None, :] if row else left
    b = right[:, None] if column else right
    product = sum_(a[..., :, :, None] * b[..., None, :, :], axis=-2)
    if row:
        product = product[..., 0, :]
    if column:
        product = product[..., 0]
    return product


def _numpy_dot(a: ArrayLike, b: ArrayLike) -> Any:
    """``numpy.dot`` for up to two dimensions (where it equals ``@``), and for scalars."""
    dims = [x.ndim if hasattr(x, "ndim") else np.ndim(x) for x in (a, b)]
    if 0 in dims:
        return apply("mul", a, b)
    if max(dims) > 2:
        raise ValueError("numpy.dot on expressions of more than two dimensions: use @ (numpy.matmul) or mg.dot")
    return matmul(a, b)


def _transpose(a: Expr, axes: Sequence[int] | None = None) -> Expr:
    return a.transpose() if axes is None else a.transpose(tuple(axes))


def _sum(a: Expr, axis: int | tuple[int, ...] | None = None) -> Expr:
    return sum_(a, axis)


def _shape(a: Expr) -> tuple[int, ...]:
    return a.shape


def _ndim(a: Expr) -> int:
    return a.ndim


def _size(a: Expr) -> int:
    return a.size


FUNCTIONS: dict[Callable[..., Any], Callable[..., Any]] = {
    np.concatenate: concatenate, np.stack: stack, np.hstack: hstack, np.vstack: vstack, np.where: where,
    np.reshape: reshape, np.ravel: ravel, np.transpose: _transpose, np.sum: _sum, np.dot: _numpy_dot,
    np.shape: _shape, np.ndim: _ndim, np.size: _size,
}


def array_function(func: Callable[..., Any], args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
    """``Expr.__array_function__``: numpy functions with a counterpart here, or a TypeError listing them."""
    name = f"{func.__module__}.{func.__name__}"
    implementation = FUNCTIONS.get(func)
    if implementation is None:
        supported = ", ".join(f"np.{f.__name__}" for f in FUNCTIONS)
        raise TypeError(
            f"{name} does not take modelgen expressions; on families use {supported}, indexing, "
            ".T/.transpose(), .reshape(), @ and the modelgen functions (mg.sum, mg.dot, mg.concatenate, "
            "mg.stack, mg.where)"
        )
    try:
        inspect.signature(implementation).bind(*args, **kwargs)
    except TypeError as error:
        parameters = ", ".join(inspect.signature(implementation).parameters)
        raise TypeError(f"{name} on modelgen expressions takes ({parameters}): {error}") from None
    return implementation(*args, **kwargs)

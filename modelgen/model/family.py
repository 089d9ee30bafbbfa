"""Constraint families and objectives: one template split into its linear and nonlinear parts.

The .nl format stores a constraint as a nonlinear expression (``C`` segment), a list of linear
coefficients (``J`` segment) and bounds with the constant moved into them (``r`` segment). The
split is done once on the template, with numpy arrays carrying every instance's coefficients, so
a family of 200,000 constraints is a handful of arrays and a few tree nodes.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ModelError
from .expr import Apply, Const, Expr, GroupSum, Sum, VarRef, apply, group_totals, leaves, map_leaves


@dataclass
class Parts:
    """``Σ coef·x[var] + const + Σ nonlinear`` for every instance of a family of ``shape``."""

    shape: tuple[int, ...]
    coef: np.ndarray  # shape + (L,)
    var: np.ndarray  # shape + (L,), model-wide flat variable indices
    const: np.ndarray  # broadcastable to shape
    nonlinear: list[Expr] = field(default_factory=list)


def _broadcast(parts: Parts, shape: tuple[int, ...]) -> Parts:
    terms = parts.coef.shape[-1]
    return Parts(
        shape,
        np.broadcast_to(parts.coef, shape + (terms,)),
        np.broadcast_to(parts.var, shape + (terms,)),
        parts.const,
        parts.nonlinear,
    )


def _combine(a: Parts, b: Parts, sign: float) -> Parts:
    shape = np.broadcast_shapes(a.shape, b.shape)
    a, b = _broadcast(a, shape), _broadcast(b, shape)
    nonlinear_b = b.nonlinear if sign > 0 else [apply("neg", t) for t in b.nonlinear]
    return Parts(
        shape,
        np.concatenate([a.coef, sign * b.coef], axis=-1),
        np.concatenate([a.var, b.var], axis=-1),
        a.const + sign * b.const,
        a.nonlinear + nonlinear_b,
    )


def _scale(parts: Parts, factor: np.ndarray) -> Parts:
    shape = np.broadcast_shapes(parts.shape, factor.shape)
    parts = _broadcast(parts, shape)
    return Parts(
        shape,
        parts.coef * factor[..., None],
        parts.var,
        parts.const * factor,
        [apply("mul", Const(factor), t) for t in parts.nonlinear],
    )


def _nonlinear(node: Expr) -> Parts:
    empty = np.zeros(node.shape + (0,))
    return Parts(node.shape, empty, empty.astype(np.int64), np.zeros(()), [node])


def split(node: Expr) -> Parts:
    """Separate ``node`` into linear terms, a constant and nonlinear terms."""
    if isinstance(node, Const):
        empty = np.zeros(node.shape + (0,))
        return Parts(node.shape, empty, empty.astype(np.int64), node.value, [])
    if isinstance(node, VarRef):
        return Parts(node.shape, np.ones(node.shape + (1,)), node.index[..., None], np.zeros(()), [])
    if isinstance(node, Sum):
        return _split_sum(node)
    if isinstance(node, GroupSum):
        return _split_group_sum(node)
    assert isinstance(node, Apply)
    op, args = node.op, node.args
    if op in ("add", "sub"):
        return _combine(split(args[0]), split(args[1]), 1.0 if op == "add" else -1.0)
    if op == "neg":
        return _scale(split(args[0]), np.asarray(-1.0))
    if op == "mul" and isinstance(args[0], Const):
        return _scale(split(args[1]), args[0].value)
    if op == "mul" and isinstance(args[1], Const):
        return _scale(split(args[0]), args[1].value)
    if op == "div" and isinstance(args[1], Const):
        with np.errstate(divide="ignore", invalid="ignore"):
            return _scale(split(args[0]), 1.0 / args[1].value)
    return _nonlinear(node)


def _split_sum(node: Sum) -> Parts:
    inner = _broadcast(split(node.arg), node.arg.shape)
    shape = node.shape
    full = node.arg.shape
    nonlinear = [Sum(t if t.shape == full else map_leaves(t, lambda a, extra: a, full)) for t in inner.nonlinear]
    return Parts(
        shape,
        inner.coef.reshape(shape + (-1,)),
        inner.var.reshape(shape + (-1,)),
        np.sum(np.broadcast_to(inner.const, full), axis=-1),
        nonlinear,
    )


def _split_group_sum(node: GroupSum) -> Parts:
    """Linear terms of each group side by side, padded with zero coefficients to the longest group
    (zero coefficients never reach the ``J`` segment); nonlinear terms stay grouped."""
    inner = _broadcast(split(node.arg), node.arg.shape)
    counts = node.counts
    width = int(counts.max(initial=0))
    size = len(counts)
    slot = np.arange(width)
    present = slot < counts[:, None]
    term = np.where(present, node.indptr[:-1, None] + slot, 0)
    linear = inner.coef.shape[-1]
    if inner.coef.shape[0]:
        coef = np.where(present[..., None], inner.coef[term], 0.0).reshape(size, width * linear)
        var = inner.var[term].reshape(size, width * linear)
    else:
        coef, var = np.zeros((size, 0)), np.zeros((size, 0), dtype=np.int64)
    totals = group_totals(np.broadcast_to(np.asarray(inner.const, dtype=float), node.arg.shape), node.indptr)
    return Parts(
        node.shape,
        coef.reshape(node.shape + (-1,)),
        var.reshape(node.shape + (-1,)),
        totals.reshape(node.shape),
        [GroupSum(t if t.shape == node.arg.shape else map_leaves(t, lambda a, extra: a, node.arg.shape),
                  node.indptr, node.shape) for t in inner.nonlinear],
    )


@dataclass
class Affine:
    """A split family flattened to ``size`` instances (C order) and ready for a writer."""

    shape: tuple[int, ...]
    coef: np.ndarray  # (size, L)
    var: np.ndarray  # (size, L)
    const: np.ndarray  # (size,)
    nonlinear: list[Expr]  # each of the family's shape

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))

    @property
    def is_nonlinear(self) -> bool:
        return bool(self.nonlinear)


def flatten(node: Expr, shape: tuple[int, ...], owner: Any, what: str) -> Affine:
    """Split, broadcast to ``shape`` and validate a family body; errors name ``what``."""
    _check_owner(node, owner, what)
    parts = _broadcast(split(node), shape)
    nonlinear = []
    const = np.broadcast_to(parts.const, shape).astype(float)
    for term in parts.nonlinear:
        if isinstance(term, Const):
            const = const + np.broadcast_to(term.value, shape)
        else:
            nonlinear.append(term if term.shape == shape else map_leaves(term, lambda a, extra: a, shape))
    size = int(np.prod(shape, dtype=np.int64))
    terms = parts.coef.shape[-1]
    coef = np.ascontiguousarray(parts.coef).reshape(size, terms)
    var = np.ascontiguousarray(parts.var).reshape(size, terms)
    _check_finite(coef, what, shape, "coefficient")
    _check_finite(const.reshape(-1), what, shape, "constant")
    for term in nonlinear:
        _check_constants(term, what)
    return Affine(shape, coef, var, np.ascontiguousarray(const).reshape(-1), nonlinear)


def _check_owner(node: Expr, owner: Any, what: str) -> None:
    for leaf, _ in leaves(node):
        if isinstance(leaf, VarRef) and leaf.owner is not owner:
            raise ModelError(f"{what} uses a variable that is not defined in this model")


def _check_constants(node: Expr, what: str) -> None:
    for leaf, _ in leaves(node):
        if isinstance(leaf, Const) and not np.isfinite(leaf.value).all():
            kind = "a NaN" if np.isnan(leaf.value).any() else "an infinite"
            raise ModelError(f"{what} has {kind} constant in a nonlinear term")


def instance_label(flat: int, shape: tuple[int, ...]) -> str:
    """``[i,j]`` of a flat C-order instance number (empty for a scalar family)."""
    if not shape:
        return ""
    return "[" + ",".join(str(int(i)) for i in np.unravel_index(flat, shape)) + "]"


def _check_finite(values: np.ndarray, what: str, shape: tuple[int, ...], kind: str) -> None:
    bad = ~np.isfinite(values)
    if bad.any():
        flat = int(np.flatnonzero(bad.reshape(values.shape[0], -1).any(axis=-1))[0])
        where = f"{what}{instance_label(flat, shape)}"
        value = values.reshape(values.shape[0], -1)[flat][bad.reshape(values.shape[0], -1)[flat]][0]
        raise ModelError(f"{where} has {'a NaN' if np.isnan(value) else 'an infinite'} {kind}")


@dataclass
class Family:
    """A declared constraint family: ``lo <= body <= hi`` for each of ``size`` instances."""

    name: str
    shape: tuple[int, ...]
    start: int
    body: Affine
    lo: np.ndarray  # (size,), the constant already moved into the bound
    hi: np.ndarray

    @property
    def size(self) -> int:
        return self.body.size


@dataclass
class Objective:
    """One objective: ``sense`` 0 minimise, 1 maximise; ``body`` has shape ()."""

    name: str
    sense: int
    body: Affine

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
    """``Σ coef·x[var] + const + Σ nonlinear`` for every instance of a family of ``shape``.

    The linear terms are kept as blocks of columns, each broadcastable to ``shape + (l,)``, and
    joined once when asked for, so a sum of many terms does not copy the columns at every ``+``.
    """

    shape: tuple[int, ...]
    blocks: list[tuple[np.ndarray, np.ndarray]]  # (coefficients, model-wide flat variable indices)
    const: np.ndarray  # broadcastable to shape
    nonlinear: list[Expr] = field(default_factory=list)

    @property
    def coef(self) -> np.ndarray:
        """Coefficients, shape + (L,)."""
        return self._joined(0, float)

    @property
    def var(self) -> np.ndarray:
        """Variable indices, shape + (L,)."""
        return self._joined(1, np.int64)

    def _joined(self, which: int, dtype: type) -> np.ndarray:
        arrays = [np.broadcast_to(block[which], self.shape + (block[which].shape[-1],)) for block in self.blocks]
        if not arrays:
            return np.zeros(self.shape + (0,), dtype=dtype)
        return arrays[0] if len(arrays) == 1 else np.concatenate(arrays, axis=-1)


def _linear(shape: tuple[int, ...], coef: np.ndarray, var: np.ndarray, const: Any,
            nonlinear: list[Expr] | None = None) -> Parts:
    return Parts(shape, [(coef, var)] if coef.shape[-1] else [], const, nonlinear or [])


def _broadcast(parts: Parts, shape: tuple[int, ...]) -> Parts:
    return Parts(shape, parts.blocks, parts.const, parts.nonlinear)


def _combine(a: Parts, b: Parts, sign: float) -> Parts:
    shape = np.broadcast_shapes(a.shape, b.shape)
    nonlinear_b = b.nonlinear if sign > 0 else [apply("neg", t) for t in b.nonlinear]
    blocks_b = b.blocks if sign > 0 else [(-coef, var) for coef, var in b.blocks]
    return Parts(shape, a.blocks + blocks_b, a.const + sign * b.const, a.nonlinear + nonlinear_b)


def _scale(parts: Parts, factor: np.ndarray) -> Parts:
    shape = np.broadcast_shapes(parts.shape, factor.shape)
    return Parts(
        shape,
        [(coef * factor[..., None], var) for coef, var in parts.blocks],
        parts.const * factor,
        [apply("mul", Const(factor), t) for t in parts.nonlinear],
    )


def _nonlinear(node: Expr) -> Parts:
    return Parts(node.shape, [], np.zeros(()), [node])


def split(node: Expr) -> Parts:
    """Separate ``node`` into linear terms, a constant and nonlinear terms."""
    if isinstance(node, Const):
        return Parts(node.shape, [], node.value, [])
    if isinstance(node, VarRef):
        return Parts(node.shape, [(np.ones((1,)), node.index[..., None])], np.zeros(()), [])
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
    return _linear(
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
    inner_coef, inner_var = inner.coef, inner.var
    linear = inner_coef.shape[-1]
    if inner_coef.shape[0]:
        coef = np.where(present[..., None], inner_coef[term], 0.0).reshape(size, width * linear)
        var = inner_var[term].reshape(size, width * linear)
    else:
        coef, var = np.zeros((size, 0)), np.zeros((size, 0), dtype=np.int64)
    totals = group_totals(np.broadcast_to(np.asarray(inner.const, dtype=float), node.arg.shape), node.indptr)
    return _linear(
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
    parts = Parts(shape, merge_equal_blocks(parts.blocks), parts.const, parts.nonlinear)
    coef, var = parts.coef, parts.var
    terms = coef.shape[-1]
    coef = np.ascontiguousarray(coef).reshape(size, terms)
    var = np.ascontiguousarray(var).reshape(size, terms)
    _check_finite(coef, what, shape, "coefficient")
    _check_finite(const.reshape(-1), what, shape, "constant")
    for term in nonlinear:
        _check_constants(term, what)
    return Affine(shape, coef, var, np.ascontiguousarray(const).reshape(-1), nonlinear)


def merge_equal_blocks(blocks: list[tuple[np.ndarray, np.ndarray]]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Single-column blocks that name the same variables (``y[i] - 2*y[i]`` in a stencil) become one
    block with the summed coefficient, before the columns are joined, so rows rarely need merging
    at write time; candidates are found by shape and end values, then compared whole."""
    out: list[tuple[np.ndarray, np.ndarray]] = []
    seen: dict[tuple, int] = {}
    for coef, var in blocks:
        if var.shape[-1] == 1 and var.size:
            key = (var.shape, int(var.flat[0]), int(var.flat[-1]))
            at = seen.get(key)
            if at is not None and np.array_equal(out[at][1], var):
                out[at] = (out[at][0] + coef, out[at][1])
                continue
            seen[key] = len(out)
        out.append((coef, var))
    return out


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

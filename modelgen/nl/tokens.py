"""Expression families as prefix (Polish) token streams, laid out for all instances at once.

A family's nonlinear part is one template. It is planned once: every node knows how many tokens it
takes in each instance (a grouped sum takes more in a longer group, a sub-tree whose variables are
all fixed takes one, the number it folds to) and writes its tokens at positions computed from those
counts with whole-array operations. A block of instances becomes one flat stream of token kinds,
integer payloads and number payloads in output order, which the text and binary back ends format
without a Python loop over instances or over the terms of a long sum.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from ..model.evaluate import evaluate
from ..model.expr import Apply, Const, Expr, GroupSum, Sum, VarRef, ragged_ranges
from .opcodes import BY_NAME

ROW, OP, COUNT, VAR, NUMBER = range(5)  # token kinds; ROW opens a record (``C12``, ``O0 0``)
PLUS, SUMLIST = BY_NAME["add"].code, 54


@dataclass(frozen=True)
class Fixing:
    """Variables written as constants: ``mask`` (model order) marks them, ``values`` holds their values."""

    mask: np.ndarray
    values: np.ndarray

    @classmethod
    def none(cls, n_vars: int) -> Fixing:
        return cls(np.zeros(n_vars, dtype=bool), np.zeros(n_vars))


@dataclass
class Stream:
    """Tokens of a block of instances in output order; ``starts[i]`` is where instance ``i`` begins."""

    kind: np.ndarray  # uint8, one of ROW, OP, COUNT, VAR, NUMBER
    integer: np.ndarray  # int64: row number, operator code, operand count or model variable index
    number: np.ndarray  # float64, for NUMBER tokens
    starts: np.ndarray  # (instances + 1,)


class Plan:
    """The tokens of one template node over ``counts.size`` elements."""

    counts: np.ndarray

    def place(self, out: Stream, elements: np.ndarray, starts: np.ndarray) -> None:
        """Write the tokens of ``elements`` (flat element numbers) from positions ``starts`` on."""
        raise NotImplementedError


class _Number(Plan):
    def __init__(self, values: np.ndarray | float, size: int):
        self.values = values
        self.counts = np.ones(size, dtype=np.int64)

    def place(self, out: Stream, elements: np.ndarray, starts: np.ndarray) -> None:
        out.kind[starts] = NUMBER
        out.number[starts] = self.values if np.ndim(self.values) == 0 else self.values[elements]


class _Variable(Plan):
    def __init__(self, index: np.ndarray):
        self.index = index
        self.counts = np.ones(index.size, dtype=np.int64)

    def place(self, out: Stream, elements: np.ndarray, starts: np.ndarray) -> None:
        out.kind[starts] = VAR
        out.integer[starts] = self.index[elements]


class _Operator(Plan):
    """``o<code>`` then the operands, one after the other."""

    def __init__(self, code: int, operands: list[Plan]):
        self.code, self.operands = code, operands
        self.counts = 1 + sum(p.counts for p in operands)

    def place(self, out: Stream, elements: np.ndarray, starts: np.ndarray) -> None:
        out.kind[starts] = OP
        out.integer[starts] = self.code
        at = starts + 1
        for operand in self.operands:
            operand.place(out, elements, at)
            at = at + operand.counts[elements]


class _Terms(Plan):
    """A sum per element over a variable number of terms of ``inner``: the term itself for one,
    ``o0`` for two, ``o54 <count>`` for more (as AMPL writes them); 0 for none."""

    def __init__(self, inner: Plan, indptr: np.ndarray):
        self.inner, self.indptr = inner, indptr
        self.terms = np.diff(indptr)
        self.head = np.select([self.terms == 0, self.terms <= 1, self.terms == 2], [1, 0, 1], 2)
        cumulative = np.concatenate([[0], np.cumsum(inner.counts)])
        self.counts = np.where(self.terms == 0, 1, self.head + cumulative[indptr[1:]] - cumulative[indptr[:-1]])

    def place(self, out: Stream, elements: np.ndarray, starts: np.ndarray) -> None:
        terms, head = self.terms[elements], self.head[elements]
        empty = terms == 0
        out.kind[starts[empty]] = NUMBER
        out.number[starts[empty]] = 0.0
        pair, many = terms == 2, terms >= 3
        out.kind[starts[pair]] = OP
        out.integer[starts[pair]] = PLUS
        out.kind[starts[many]] = OP
        out.integer[starts[many]] = SUMLIST
        out.kind[starts[many] + 1] = COUNT
        out.integer[starts[many] + 1] = terms[many]
        owner = np.repeat(np.arange(len(elements)), terms)
        inner = ragged_ranges(self.indptr[elements], terms)
        sizes = self.inner.counts[inner]
        before = np.cumsum(sizes) - sizes
        first = np.cumsum(terms) - terms
        self.inner.place(out, inner, (starts + head)[owner] + before - before[first][owner])


class _Folded(Plan):
    """Elements where the sub-tree's variables are all fixed take one number instead of the sub-tree."""

    def __init__(self, inner: Plan, folded: np.ndarray, values: np.ndarray):
        self.inner, self.folded, self.values = inner, folded, values
        self.counts = np.where(folded, 1, inner.counts)

    def place(self, out: Stream, elements: np.ndarray, starts: np.ndarray) -> None:
        folded = self.folded[elements]
        out.kind[starts[folded]] = NUMBER
        out.number[starts[folded]] = self.values[elements[folded]]
        self.inner.place(out, elements[~folded], starts[~folded])


def _constant_mask(node: Expr, full: tuple[int, ...], fixing: Fixing) -> np.ndarray:
    """Per element of ``full``: does ``node`` depend on fixed variables only?"""
    if isinstance(node, Const):
        return np.ones(full, dtype=bool)
    if isinstance(node, VarRef):
        return np.broadcast_to(fixing.mask[node.index], full)
    if isinstance(node, Sum):
        return _constant_mask(node.arg, full + (node.terms,), fixing).all(axis=-1)
    if isinstance(node, GroupSum):
        inner = _constant_mask(node.arg, node.arg.shape, fixing).astype(np.int64)
        cumulative = np.concatenate([[0], np.cumsum(inner)])
        return np.broadcast_to((cumulative[node.indptr[1:]] - cumulative[node.indptr[:-1]] == node.counts)
                               .reshape(node.shape), full)
    assert isinstance(node, Apply)
    mask = _constant_mask(node.args[0], full, fixing)
    for arg in node.args[1:]:
        mask = mask & _constant_mask(arg, full, fixing)
    return mask


def plan(node: Expr, full: tuple[int, ...], fixing: Fixing | None = None) -> Plan:
    """The token plan of ``node`` over the elements of ``full`` (C order), fixed variables folded."""
    if fixing is not None and fixing.mask.any():
        mask = _constant_mask(node, full, fixing).reshape(-1)
        if mask.any() and not isinstance(node, Const):
            values = _folded_values(node, full, fixing, mask)
            if mask.all():
                return _Number(values, mask.size)
            return _Folded(_plan_node(node, full, fixing), mask, values)
    return _plan_node(node, full, fixing)


def _folded_values(node: Expr, full: tuple[int, ...], fixing: Fixing, mask: np.ndarray) -> np.ndarray:
    """The values of ``node`` at the fixed values (meaningful where ``mask`` says it is constant)."""
    with np.errstate(all="ignore"):
        values = np.broadcast_to(evaluate(node, fixing.values), full).reshape(-1).astype(float)
    if not np.isfinite(values[mask]).all():
        raise ModelError("an expression of fixed variables only is not finite at their fixed values")
    return values


def _plan_node(node: Expr, full: tuple[int, ...], fixing: Fixing | None) -> Plan:
    size = int(np.prod(full, dtype=np.int64))
    if isinstance(node, Const):
        if node.is_scalar():
            return _Number(float(node.value), size)
        return _Number(np.ascontiguousarray(np.broadcast_to(node.value, full)).reshape(-1), size)
    if isinstance(node, VarRef):
        return _Variable(np.ascontiguousarray(np.broadcast_to(node.index, full)).reshape(-1))
    if isinstance(node, Sum):
        indptr = np.arange(0, size * node.terms + 1, node.terms, dtype=np.int64)
        return _Terms(plan(node.arg, full + (node.terms,), fixing), indptr)
    if isinstance(node, GroupSum):
        if node.shape != full:
            raise ValueError(f"a grouped sum of shape {node.shape} inside a family of shape {full}")
        return _Terms(plan(node.arg, node.arg.shape, fixing), node.indptr)
    assert isinstance(node, Apply)
    return _Operator(BY_NAME[node.op].code, [plan(a, full, fixing) for a in node.args])


def family_plan(terms: list[Expr], shape: tuple[int, ...], fixing: Fixing | None = None,
                constant: float = 0.0) -> Plan:
    """The nonlinear part of a family (plus an objective's constant): its terms summed per instance."""
    size = int(np.prod(shape, dtype=np.int64))
    parts = [plan(t, shape, fixing) for t in terms]
    if constant != 0.0:
        parts.append(_Number(float(constant), size))
    if not parts:
        return _Number(0.0, size)
    if len(parts) == 1:
        return parts[0]
    return _Terms(_Stacked(parts, size), np.arange(0, size * len(parts) + 1, len(parts), dtype=np.int64))


class _Stacked(Plan):
    """Several plans over the same ``size`` elements seen as one over ``size * len(parts)`` elements,
    element ``e * len(parts) + j`` being element ``e`` of part ``j``."""

    def __init__(self, parts: list[Plan], size: int):
        self.parts = parts
        self.counts = np.stack([p.counts for p in parts], axis=1).reshape(-1)

    def place(self, out: Stream, elements: np.ndarray, starts: np.ndarray) -> None:
        width = len(self.parts)
        element, part = np.divmod(elements, width)
        for j, p in enumerate(self.parts):
            mine = part == j
            p.place(out, element[mine], starts[mine])


def stream(family: Plan, elements: np.ndarray, rows: np.ndarray | None = None) -> Stream:
    """The tokens of ``elements`` of a planned family, each instance opened by a ROW token carrying
    ``rows[i]`` when ``rows`` is given."""
    extra = 0 if rows is None else 1
    counts = family.counts[elements] + extra
    starts = np.zeros(len(elements) + 1, dtype=np.int64)
    np.cumsum(counts, out=starts[1:])
    total = int(starts[-1])
    out = Stream(np.empty(total, dtype=np.uint8), np.zeros(total, dtype=np.int64), np.zeros(total), starts)
    if rows is not None:
        out.kind[starts[:-1]] = ROW
        out.integer[starts[:-1]] = rows
    family.place(out, elements, starts[:-1] + extra)
    return out

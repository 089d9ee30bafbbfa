"""Expression families as prefix (Polish) token streams, laid out for all instances at once.

A family's nonlinear part is one template. It is planned once: every node knows how many tokens it
takes in each instance (a grouped sum takes more in a longer group, a sub-tree whose variables are
all fixed takes one, the number it folds to) and writes its tokens at positions computed from those
counts with whole-array operations. A block of instances becomes one flat stream of token kinds,
integer payloads and number payloads in output order, which the text and binary back ends format
without a Python loop over instances or over the terms of a long sum. Where every instance of a
block has the same tokens (most families), the plan gives the block as columns instead, one per
token position, and no stream is built.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from ..model.expr import (BINARY_FUNCTIONS, UNARY_FUNCTIONS, Apply, Const, Expr, GroupSum, Sum, VarRef,
                          group_totals, ragged_ranges)
from .opcodes import BY_NAME

ROW, OP, COUNT, VAR, NUMBER = range(5)  # token kinds; ROW opens a record (``C12``, ``O0 0``)
PLUS, SUMLIST = BY_NAME["add"].code, BY_NAME["sumlist"].code


@dataclass(frozen=True)
class Fixing:
    """Variables written as constants: ``mask`` (model order) marks them, ``values`` holds their values."""

    mask: np.ndarray
    values: np.ndarray


@dataclass
class Stream:
    """Tokens of a block of instances in output order; ``starts[i]`` is where instance ``i`` begins."""

    kind: np.ndarray  # uint8, one of ROW, OP, COUNT, VAR, NUMBER
    integer: np.ndarray  # int64: row number, operator code, operand count or model variable index
    number: np.ndarray  # float64, for NUMBER tokens
    starts: np.ndarray  # (instances + 1,)


@dataclass(frozen=True)
class Column:
    """One token position of a block of instances: its kind, and its payload, one value for the
    whole block (a scalar) or one per instance (an array)."""

    kind: int
    integer: np.ndarray | int = 0
    number: np.ndarray | float = 0.0


class Plan(ABC):
    """The tokens of one template node over ``counts.size`` elements (``counts[e]`` tokens for element ``e``)."""

    counts: np.ndarray

    @abstractmethod
    def place(self, out: Stream, elements: np.ndarray, starts: np.ndarray) -> None:
        """Write the tokens of ``elements`` (flat element numbers) from positions ``starts`` on."""

    @abstractmethod
    def columns(self, elements: np.ndarray) -> list[Column] | None:
        """The tokens of ``elements`` by position, when all of them have the same token kinds,
        operators and operand counts; None otherwise."""


class _Number(Plan):
    def __init__(self, values: np.ndarray | float, size: int):
        self.values = values
        self.counts = np.ones(size, dtype=np.int64)

    def place(self, out: Stream, elements: np.ndarray, starts: np.ndarray) -> None:
        out.kind[starts] = NUMBER
        out.number[starts] = self.values if np.ndim(self.values) == 0 else self.values[elements]

    def columns(self, elements: np.ndarray) -> list[Column] | None:
        return [Column(NUMBER, number=self.values if np.ndim(self.values) == 0 else self.values[elements])]


class _Variable(Plan):
    def __init__(self, index: np.ndarray):
        self.index = index
        self.counts = np.ones(index.size, dtype=np.int64)

    def place(self, out: Stream, elements: np.ndarray, starts: np.ndarray) -> None:
        out.kind[starts] = VAR
        out.integer[starts] = self.index[elements]

    def columns(self, elements: np.ndarray) -> list[Column] | None:
        return [Column(VAR, self.index[elements])]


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

    def columns(self, elements: np.ndarray) -> list[Column] | None:
        out = [Column(OP, self.code)]
        for operand in self.operands:
            columns = operand.columns(elements)
            if columns is None:
                return None
            out += columns
        return out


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

    def columns(self, elements: np.ndarray) -> list[Column] | None:
        terms = self.terms[elements]
        if len(terms) == 0 or (terms != terms[0]).any():
            return None
        count = int(terms[0])
        out = {0: [Column(NUMBER, number=0.0)], 1: [], 2: [Column(OP, PLUS)]}.get(
            count, [Column(OP, SUMLIST), Column(COUNT, count)])
        first = self.indptr[elements]
        for term in range(count):
            columns = self.inner.columns(first + term)
            if columns is None:
                return None
            out += columns
        return out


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

    def columns(self, elements: np.ndarray) -> list[Column] | None:
        return None if self.folded[elements].any() else self.inner.columns(elements)


@dataclass
class _Analysed:
    """A node's plan, and where it depends on fixed variables only (``constant``) with its
    value there (``value``), both over the node's elements; no values without fixed variables."""

    plan: Plan
    constant: np.ndarray | None = None
    value: np.ndarray | None = None


def plan(node: Expr, full: tuple[int, ...], fixing: Fixing | None = None) -> Plan:
    """The token plan of ``node`` over the elements of ``full`` (C order); sub-trees whose variables
    are all fixed become the number they evaluate to, computed once bottom-up."""
    folding = fixing if fixing is not None and fixing.mask.any() else None
    return _analyse(node, full, folding).plan


def _analyse(node: Expr, full: tuple[int, ...], fixing: Fixing | None) -> _Analysed:
    size = int(np.prod(full, dtype=np.int64))
    if isinstance(node, Const):
        values = None if node.is_scalar() else np.ascontiguousarray(np.broadcast_to(node.value, full)).reshape(-1)
        plan_ = _Number(float(node.value) if values is None else values, size)
        if fixing is None:
            return _Analysed(plan_)
        return _Analysed(plan_, np.ones(size, dtype=bool), np.broadcast_to(node.value, full).reshape(-1))
    if isinstance(node, VarRef):
        index = np.ascontiguousarray(np.broadcast_to(node.index, full)).reshape(-1)
        if fixing is None:
            return _Analysed(_Variable(index))
        return _folded(_Variable(index), fixing.mask[index], fixing.values[index])
    if isinstance(node, Sum):
        inner = _analyse(node.arg, full + (node.terms,), fixing)
        indptr = np.arange(0, size * node.terms + 1, node.terms, dtype=np.int64)
        plan_ = _Terms(inner.plan, indptr)
        if fixing is None:
            return _Analysed(plan_)
        return _folded(plan_, inner.constant.reshape(size, node.terms).all(axis=1),
                       inner.value.reshape(size, node.terms).sum(axis=1))
    if isinstance(node, GroupSum):
        if node.shape != full:
            raise ValueError(f"a grouped sum of shape {node.shape} inside a family of shape {full}")
        inner = _analyse(node.arg, node.arg.shape, fixing)
        plan_ = _Terms(inner.plan, node.indptr)
        if fixing is None:
            return _Analysed(plan_)
        return _folded(plan_, group_totals(inner.constant.astype(np.int64), node.indptr) == node.counts,
                       group_totals(inner.value, node.indptr))
    assert isinstance(node, Apply)
    operands = [_analyse(a, full, fixing) for a in node.args]
    plan_ = _Operator(BY_NAME[node.op].code, [o.plan for o in operands])
    if fixing is None:
        return _Analysed(plan_)
    constant = operands[0].constant
    for operand in operands[1:]:
        constant = constant & operand.constant
    function = UNARY_FUNCTIONS[node.op] if len(operands) == 1 else BINARY_FUNCTIONS[node.op]
    with np.errstate(all="ignore"):
        value = function(*(o.value for o in operands))
    return _folded(plan_, constant, value)


def _folded(plan_: Plan, constant: np.ndarray, value: np.ndarray) -> _Analysed:
    """``plan_`` with the elements where it is ``constant`` written as their ``value``."""
    if constant.any():
        if not np.isfinite(value[constant]).all():
            raise ModelError("an expression of fixed variables only is not finite at their fixed values")
        plan_ = _Number(value.astype(float), len(constant)) if constant.all() else _Folded(plan_, constant, value)
    return _Analysed(plan_, constant, value)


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
    return _Terms(_Stacked(parts), np.arange(0, size * len(parts) + 1, len(parts), dtype=np.int64))


class _Stacked(Plan):
    """Several plans over the same ``size`` elements seen as one over ``size * len(parts)`` elements,
    element ``e * len(parts) + j`` being element ``e`` of part ``j``."""

    def __init__(self, parts: list[Plan]):
        self.parts = parts
        self.counts = np.stack([p.counts for p in parts], axis=1).reshape(-1)

    def place(self, out: Stream, elements: np.ndarray, starts: np.ndarray) -> None:
        width = len(self.parts)
        element, part = np.divmod(elements, width)
        for j, p in enumerate(self.parts):
            mine = part == j
            p.place(out, element[mine], starts[mine])

    def columns(self, elements: np.ndarray) -> list[Column] | None:
        element, part = np.divmod(elements, len(self.parts))
        if len(part) == 0 or (part != part[0]).any():
            return None
        return self.parts[int(part[0])].columns(element)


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

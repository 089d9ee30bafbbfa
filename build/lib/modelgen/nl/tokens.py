"""Expression families as token columns: the prefix (Polish) form of one template, per instance.

A family's nonlinear part is rendered once into a list of columns. A column is either the same
token for every instance (an operator, a sumlist count, a uniform constant) or an array holding
that token's value for each instance (variable indices, per-instance constants). The text and the
binary back ends turn columns into lines or bytes with whole-array operations.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Union

import numpy as np

from ..model.expr import Apply, Const, Expr, Sum, VarRef
from .opcodes import BY_NAME

Payload = Union[int, float, np.ndarray]


@dataclass(frozen=True)
class Column:
    """``kind`` is 'o' operator, 'c' operand count, 'v' variable, 'n' number."""

    kind: str
    value: Payload

    @property
    def varies(self) -> bool:
        return isinstance(self.value, np.ndarray)


def _take(column: Column, k: int) -> Column:
    return Column(column.kind, column.value[..., k]) if column.varies else column


def render(node: Expr, full: tuple[int, ...]) -> list[Column]:
    """Prefix tokens of ``node`` with per-instance arrays of shape ``full``."""
    if isinstance(node, Const):
        if node.is_scalar():
            return [Column("n", float(node.value))]
        return [Column("n", np.broadcast_to(node.value, full))]
    if isinstance(node, VarRef):
        return [Column("v", np.broadcast_to(node.index, full))]
    if isinstance(node, Sum):
        inner = render(node.arg, full + (node.terms,))
        return _nary([[_take(c, k) for c in inner] for k in range(node.terms)])
    assert isinstance(node, Apply)
    out = [Column("o", BY_NAME[node.op].code)]
    for arg in node.args:
        out.extend(render(arg, full))
    return out


def _nary(terms: list[list[Column]]) -> list[Column]:
    """A sum of rendered terms: the term itself, ``o0`` for two, ``sumlist`` for more (as AMPL does)."""
    if len(terms) == 1:
        return terms[0]
    head = [Column("o", 0)] if len(terms) == 2 else [Column("o", 54), Column("c", len(terms))]
    return head + [c for t in terms for c in t]


def render_terms(terms: list[Expr], shape: tuple[int, ...], constant: float = 0.0) -> list[Column]:
    """The nonlinear part of a family (plus an objective's constant), flattened to instances."""
    rendered = [render(t, shape) for t in terms]
    if constant != 0.0:
        rendered.append([Column("n", float(constant))])
    if not rendered:
        return [Column("n", 0.0)]
    size = int(np.prod(shape, dtype=np.int64))
    return [Column(c.kind, np.ascontiguousarray(c.value).reshape(size)) if c.varies else c for c in _nary(rendered)]

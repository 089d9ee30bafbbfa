"""Where every variable and constraint goes in an .nl file, and the header counts that follow.

The ordering rules are the ones AMPL solvers rely on (Gay, *Writing .nl Files*): variables
nonlinear in both constraints and objectives first, then nonlinear in constraints only, then in
objectives only, then linear ones; nonlinear constraints before linear ones. Everything here is
computed with whole-array numpy operations over all instances of all families.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.expr import Apply, Const, Expr, Sum, VarRef
from ..model.family import Affine
from ..model.model import Model


@dataclass
class Entries:
    """Sparse rows (nl row order) of Jacobian or gradient entries, columns in nl order, sorted."""

    indptr: np.ndarray  # (rows + 1,)
    cols: np.ndarray  # nl column indices
    vals: np.ndarray  # linear coefficients (0 for purely nonlinear occurrences)


@dataclass
class Layout:
    """The complete placement of a model in an .nl file."""

    var_perm: np.ndarray  # nl column -> model flat variable
    var_rank: np.ndarray  # model flat variable -> nl column
    con_perm: np.ndarray  # nl row -> model flat constraint
    families: list[tuple[str, Affine, int]]  # (name, body, first nl row), in nl order
    nlc: int
    nlo: int
    nlvc: int
    nlvo: int
    nlvb: int
    jacobian: Entries
    gradients: Entries
    con_lo: np.ndarray  # nl order
    con_hi: np.ndarray
    var_lo: np.ndarray  # nl order
    var_hi: np.ndarray
    var_init: np.ndarray  # nl order


def full_leaves(node: Expr, full: tuple[int, ...]) -> list[tuple[Expr, tuple[int, ...]]]:
    """Every leaf with the shape it takes per instance: family axes, then summed axes."""
    if isinstance(node, (Const, VarRef)):
        return [(node, full)]
    if isinstance(node, Sum):
        return full_leaves(node.arg, full + (node.terms,))
    assert isinstance(node, Apply)
    return [pair for arg in node.args for pair in full_leaves(arg, full)]


def nonlinear_columns(body: Affine) -> np.ndarray:
    """Variables of the nonlinear terms, one row per instance: shape (size, occurrences)."""
    cols = []
    for term in body.nonlinear:
        for leaf, full in full_leaves(term, body.shape):
            if isinstance(leaf, VarRef):
                cols.append(np.broadcast_to(leaf.index, full).reshape(body.size, -1))
    return np.hstack(cols) if cols else np.zeros((body.size, 0), dtype=np.int64)


def _entries(bodies: list[Affine], var_rank: np.ndarray) -> Entries:
    """Merge linear and nonlinear occurrences per row: duplicates summed, zero linear terms dropped.

    Each family's occurrences form a matrix with one row per instance; sorting along rows puts the
    whole family in (row, column) order, so duplicates are adjacent and merge with ``reduceat``.
    """
    rows, cols, vals, nonlin = [], [], [], []
    offset = 0
    for body in bodies:
        nonlinear = nonlinear_columns(body)
        matrix = var_rank[np.hstack([body.var, nonlinear])]
        values = np.hstack([body.coef, np.zeros(nonlinear.shape)])
        flags = np.hstack([np.zeros(body.var.shape, dtype=bool), np.ones(nonlinear.shape, dtype=bool)])
        order = np.argsort(matrix, axis=1, kind="stable")
        rows.append(np.repeat(np.arange(offset, offset + body.size), matrix.shape[1]))
        cols.append(np.take_along_axis(matrix, order, axis=1).reshape(-1))
        vals.append(np.take_along_axis(values, order, axis=1).reshape(-1))
        nonlin.append(np.take_along_axis(flags, order, axis=1).reshape(-1))
        offset += body.size
    n_rows = offset
    if not rows or not sum(len(r) for r in rows):
        return Entries(np.zeros(n_rows + 1, np.int64), np.zeros(0, np.int64), np.zeros(0))
    row, col, val, flag = (np.concatenate(a) for a in (rows, cols, vals, nonlin))
    start = np.ones(len(row), dtype=bool)
    start[1:] = (row[1:] != row[:-1]) | (col[1:] != col[:-1])
    first = np.flatnonzero(start)
    val = np.add.reduceat(val, first)
    flag = np.logical_or.reduceat(flag, first)
    row, col = row[first], col[first]
    keep = (val != 0) | flag
    row, col, val = row[keep], col[keep], val[keep]
    indptr = np.zeros(n_rows + 1, dtype=np.int64)
    np.cumsum(np.bincount(row, minlength=n_rows), out=indptr[1:])
    return Entries(indptr, col, val)


def _mark(bodies: list[Affine], n_vars: int) -> np.ndarray:
    mark = np.zeros(n_vars, dtype=bool)
    for body in bodies:
        mark[nonlinear_columns(body).reshape(-1)] = True
    return mark


def layout(model: Model) -> Layout:
    """Order the model's variables and constraints for the .nl file and count what the header needs."""
    n = model.n_vars
    families = list(model.constraints.values())
    in_cons = _mark([f.body for f in families], n)
    in_objs = _mark([o.body for o in model.objectives], n)
    both = in_cons & in_objs
    groups = [both, in_cons & ~in_objs, in_objs & ~in_cons, ~(in_cons | in_objs)]
    var_perm = np.concatenate([np.flatnonzero(g) for g in groups]).astype(np.int64)
    var_rank = np.empty(n, dtype=np.int64)
    var_rank[var_perm] = np.arange(n)
    ordered = [f for f in families if f.body.is_nonlinear] + [f for f in families if not f.body.is_nonlinear]
    placed, row = [], 0
    for f in ordered:
        placed.append((f.name, f.body, row))
        row += f.size
    con_perm = (np.concatenate([np.arange(f.start, f.start + f.size) for f in ordered]).astype(np.int64)
                if ordered else np.zeros(0, np.int64))
    lb, ub, init = model.flat_bounds()
    nlvb = int(both.sum())
    nlvc = int(in_cons.sum())
    obj_only = int((in_objs & ~in_cons).sum())
    return Layout(
        var_perm=var_perm,
        var_rank=var_rank,
        con_perm=con_perm,
        families=placed,
        nlc=sum(f.size for f in ordered if f.body.is_nonlinear),
        nlo=sum(1 for o in model.objectives if o.body.is_nonlinear),
        nlvc=nlvc,
        nlvo=nlvc + obj_only if obj_only else nlvb,
        nlvb=nlvb,
        jacobian=_entries([f.body for f in ordered], var_rank),
        gradients=_entries([o.body for o in model.objectives], var_rank),
        con_lo=np.concatenate([f.lo for f in ordered]) if ordered else np.zeros(0),
        con_hi=np.concatenate([f.hi for f in ordered]) if ordered else np.zeros(0),
        var_lo=lb[var_perm],
        var_hi=ub[var_perm],
        var_init=init[var_perm],
    )

"""Where every variable and constraint goes in an .nl file, and the header counts that follow.

The ordering rules are the ones AMPL solvers rely on (Gay, *Writing .nl Files*; *Hooking Your
Solver to AMPL*, Tables 3 and 4): variables nonlinear in both constraints and objectives first,
then nonlinear in constraints only, then in objectives only, each group with its integer variables
last; then the linear ones: continuous, binary, other integer. Nonlinear constraints come before
linear ones. Everything here is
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
    nbv: int  # linear binary
    niv: int  # linear other integer
    nlvbi: int  # integer, nonlinear in both
    nlvci: int  # integer, nonlinear in constraints only
    nlvoi: int  # integer, nonlinear in objectives only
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


def _family_entries(body: Affine, var_rank: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-row counts, columns and values of one family's entries, columns sorted within rows.

    The family's occurrences form a matrix with one row per instance (linear terms first, then the
    nonlinear occurrences); it is sorted along rows. Without repeated columns in a row (the usual
    case) entries are kept in place; otherwise equal neighbours are merged with ``reduceat``.
    """
    linear = body.var.shape[1]
    nonlinear = nonlinear_columns(body)
    cols = var_rank[np.hstack([body.var, nonlinear]) if nonlinear.shape[1] else body.var]
    order = np.argsort(cols, axis=1, kind="stable")
    cols = np.take_along_axis(cols, order, axis=1)
    is_linear = order < linear
    vals = (np.where(is_linear, np.take_along_axis(body.coef, np.minimum(order, linear - 1), axis=1), 0.0)
            if linear else np.zeros(cols.shape))
    if cols.shape[1] > 1 and (cols[:, 1:] == cols[:, :-1]).any():
        return _merge_repeats(cols, vals, ~is_linear)
    keep = (vals != 0) | ~is_linear
    return keep.sum(axis=1), cols[keep], vals[keep]


def _merge_repeats(cols: np.ndarray, vals: np.ndarray, nonlinear: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows with repeated columns: coefficients summed, a term kept if nonlinear or non-zero."""
    size, width = cols.shape
    row = np.repeat(np.arange(size), width)
    col, val, flag = cols.reshape(-1), vals.reshape(-1), nonlinear.reshape(-1)
    start = np.ones(len(col), dtype=bool)
    start[1:] = (row[1:] != row[:-1]) | (col[1:] != col[:-1])
    first = np.flatnonzero(start)
    val = np.add.reduceat(val, first)
    keep = (val != 0) | np.logical_or.reduceat(flag, first)
    row, col, val = row[first][keep], col[first][keep], val[keep]
    return np.bincount(row, minlength=size), col, val


def _entries(bodies: list[Affine], var_rank: np.ndarray) -> Entries:
    """Jacobian (or gradient) rows of ``bodies`` in order: duplicates summed, zero linear terms dropped."""
    parts = [_family_entries(b, var_rank) for b in bodies if b.size]
    counts = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0, np.int64)
    indptr = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    if not parts:
        return Entries(indptr, np.zeros(0, np.int64), np.zeros(0))
    return Entries(indptr, np.concatenate([p[1] for p in parts]), np.concatenate([p[2] for p in parts]))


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
    lb, ub, init = model.flat_bounds()
    integer = model.flat_integer()
    binary = integer & (lb >= 0) & (ub <= 1)
    nonlinear = [both, in_cons & ~in_objs, in_objs & ~in_cons]
    linear = ~(in_cons | in_objs)
    groups = [g & part for g in nonlinear for part in (~integer, integer)] + [linear & ~integer, linear & binary,
                                                                           linear & integer & ~binary]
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
        nbv=int((linear & binary).sum()),
        niv=int((linear & integer & ~binary).sum()),
        nlvbi=int((nonlinear[0] & integer).sum()),
        nlvci=int((nonlinear[1] & integer).sum()),
        nlvoi=int((nonlinear[2] & integer).sum()),
        jacobian=_entries([f.body for f in ordered], var_rank),
        gradients=_entries([o.body for o in model.objectives], var_rank),
        con_lo=np.concatenate([f.lo for f in ordered]) if ordered else np.zeros(0),
        con_hi=np.concatenate([f.hi for f in ordered]) if ordered else np.zeros(0),
        var_lo=lb[var_perm],
        var_hi=ub[var_perm],
        var_init=init[var_perm],
    )

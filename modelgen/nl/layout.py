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

from ..model.expr import Apply, Const, Expr, GroupSum, Sum, VarRef
from ..model.family import Affine
from ..model.model import Model
from .tokens import Fixing

SORT_SAMPLE = 64  # rows that decide whether one column order sorts a family's rows
BLOCK_ROWS = 1 << 16  # rows per block of the whole-family passes that need a temporary per row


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
    var_rank: np.ndarray  # model flat variable -> nl column; absent ones and the extra last entry (for -1) past the last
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
    fixing: Fixing  # fixed variables, written as constants
    objective_constants: np.ndarray  # per objective, fixed linear terms included
    absent: np.ndarray  # model variables not in the file: fixed, or used nowhere
    absent_values: np.ndarray  # their values: the fixed value, or the initial one

    @property
    def n_vars(self) -> int:
        """Variables in the file."""
        return len(self.var_perm)


def occurrences(node: Expr, full: tuple[int, ...]) -> np.ndarray:
    """Model variable indices used by every element of ``full``: shape ``full + (W,)``."""
    if isinstance(node, Const):
        return np.zeros(full + (0,), dtype=np.int64)
    if isinstance(node, VarRef):
        return np.broadcast_to(node.index, full)[..., None]
    if isinstance(node, Sum):
        inner = occurrences(node.arg, full + (node.terms,))
        return inner.reshape(full + (-1,))
    assert isinstance(node, Apply)
    return np.concatenate([occurrences(a, full) for a in node.args], axis=-1)


def occurrence_pairs(node: Expr, full: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """``(element, variable)`` of every variable occurrence over the elements of ``full`` (C order):
    the form for grouped sums, whose elements have different numbers of occurrences."""
    size = int(np.prod(full, dtype=np.int64))
    if isinstance(node, Const):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    if isinstance(node, VarRef):
        return np.arange(size), np.broadcast_to(node.index, full).reshape(-1)
    if isinstance(node, Sum):
        element, variable = occurrence_pairs(node.arg, full + (node.terms,))
        return element // node.terms, variable
    if isinstance(node, GroupSum):
        if node.shape != full:
            raise ValueError(f"a grouped sum of shape {node.shape} inside a family of shape {full}")
        term, variable = occurrence_pairs(node.arg, node.arg.shape)
        return np.repeat(np.arange(size), node.counts)[term], variable
    assert isinstance(node, Apply)
    pairs = [occurrence_pairs(a, full) for a in node.args]
    return np.concatenate([p[0] for p in pairs]), np.concatenate([p[1] for p in pairs])


def _has_group_sum(node: Expr) -> bool:
    if isinstance(node, GroupSum):
        return True
    if isinstance(node, Sum):
        return _has_group_sum(node.arg)
    return isinstance(node, Apply) and any(_has_group_sum(a) for a in node.args)


@dataclass
class _Prepared:
    """One family's occurrences with fixed variables taken out: linear terms of fixed variables
    moved into ``shift`` (their value per instance), their places set to -1."""

    coef: np.ndarray  # (size, L)
    var: np.ndarray  # (size, L), -1 for none
    nonlinear: np.ndarray  # (size, W), -1 for none: the terms without grouped sums
    grouped: tuple[np.ndarray, np.ndarray]  # (row, variable) pairs of the terms with grouped sums
    shift: np.ndarray  # (size,)

    def nonlinear_variables(self) -> list[np.ndarray]:
        """Every nonlinear occurrence's variable (-1 for none)."""
        return [self.nonlinear, self.grouped[1]]


def _prepare(body: Affine, fixing: Fixing) -> _Prepared:
    columns = [occurrences(t, body.shape).reshape(body.size, -1) for t in body.nonlinear if not _has_group_sum(t)]
    nonlinear = np.hstack(columns) if columns else np.zeros((body.size, 0), dtype=np.int64)
    pairs = [occurrence_pairs(t, body.shape) for t in body.nonlinear if _has_group_sum(t)]
    grouped = ((np.concatenate([p[0] for p in pairs]), np.concatenate([p[1] for p in pairs])) if pairs
               else (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)))
    if not fixing.mask.any():
        return _Prepared(body.coef, body.var, nonlinear, grouped, np.zeros(body.size))
    fixed = fixing.mask[body.var]
    shift = (np.where(fixed, body.coef, 0.0) * fixing.values[body.var]).sum(axis=1)
    nonlinear = np.where(fixing.mask[nonlinear], -1, nonlinear)
    free = ~fixing.mask[grouped[1]]
    return _Prepared(np.where(fixed, 0.0, body.coef), np.where(fixed, -1, body.var), nonlinear,
                     (grouped[0][free], grouped[1][free]), shift)


def _family_entries(body: _Prepared, rank: np.ndarray, cols_out: np.ndarray, vals_out: np.ndarray) -> np.ndarray:
    """One family's entries, columns sorted within rows, written at the start of ``cols_out`` and
    ``vals_out``; returns the per-row counts.

    The family's occurrences form a matrix with one row per instance (linear terms first, then the
    nonlinear occurrences); it is sorted along rows, in place in the output where one column order
    sorts it. ``rank`` maps model variables to columns and -1 (padding, fixed) to a column past the
    last, sorted last and dropped. Without repeated columns in a row (the usual case) entries are
    kept in place; otherwise equal neighbours are merged with ``reduceat``.
    """
    past = rank[-1]
    if len(body.grouped[0]):
        counts, cols, vals = _sparse_entries(body, rank)
        return _placed(counts, cols, vals, cols_out, vals_out)
    size, width = body.var.shape[0], body.var.shape[1] + body.nonlinear.shape[1]
    cols, vals, is_linear = _sorted_rows(body.var, body.coef, body.nonlinear, rank,
                                         cols_out[:size * width].reshape(size, width),
                                         vals_out[:size * width].reshape(size, width))
    real = cols != past
    if cols.shape[1] > 1 and (real[:, 1:] & (cols[:, 1:] == cols[:, :-1])).any():
        return _placed(*_merge_repeats(cols, vals, ~is_linear, real), cols_out, vals_out)
    keep = ((vals != 0) | ~is_linear) & real
    if keep.all():
        return _placed(np.full(size, width), cols.reshape(-1), vals.reshape(-1), cols_out, vals_out)
    return _placed(keep.sum(axis=1), cols[keep], vals[keep], cols_out, vals_out)


def _placed(counts: np.ndarray, cols: np.ndarray, vals: np.ndarray, cols_out: np.ndarray,
            vals_out: np.ndarray) -> np.ndarray:
    """``counts``, after copying the entries to the start of the outputs unless they are there already."""
    if cols.size and cols.ctypes.data != cols_out.ctypes.data:
        cols_out[:cols.size] = cols
        vals_out[:vals.size] = vals
    return counts


def _sparse_entries(body: _Prepared, rank: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The entries of rows with grouped sums (different numbers of occurrences per row): every
    (row, column) occurrence as one key, duplicates summed by ``unique``."""
    size, past = len(body.shift), int(rank[-1])
    linear_rows = np.repeat(np.arange(size), body.var.shape[1])
    nonlinear_rows = np.concatenate([np.repeat(np.arange(size), body.nonlinear.shape[1]), body.grouped[0]])
    rows = np.concatenate([linear_rows, nonlinear_rows])
    cols = rank[np.concatenate([body.var.reshape(-1), body.nonlinear.reshape(-1), body.grouped[1]])]
    vals = np.concatenate([body.coef.reshape(-1), np.zeros(nonlinear_rows.size)])
    is_nonlinear = np.arange(len(rows)) >= linear_rows.size
    real = cols != past
    keys, inverse = np.unique(rows[real] * (past + 1) + cols[real], return_inverse=True)
    summed = np.bincount(inverse, weights=vals[real], minlength=len(keys))
    nonlinear = np.zeros(len(keys), dtype=bool)
    nonlinear[inverse[is_nonlinear[real]]] = True
    keep = (summed != 0) | nonlinear
    rows, cols = np.divmod(keys[keep], past + 1)
    return np.bincount(rows, minlength=size), cols, summed[keep]


def _sorted_rows(var: np.ndarray, coef: np.ndarray, nonlinear: np.ndarray, rank: np.ndarray,
                 cols: np.ndarray, vals: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each row's occurrences (linear terms, then nonlinear ones) as columns sorted within the row,
    with their coefficients (0 for nonlinear ones) and whether each is linear.

    One column permutation (the first row's order) sorts most rows of a template: then the result
    is written into ``cols`` and ``vals`` (one row per instance), and only the rows it leaves
    unsorted get a per-row ``argsort``. Otherwise the result is new arrays.
    """
    size, linear = var.shape[0], var.shape[1]
    flags = np.arange(linear + nonlinear.shape[1]) < linear

    def occurrences(rows: slice) -> tuple[np.ndarray, np.ndarray]:
        if not nonlinear.shape[1]:
            return rank[var[rows]], coef[rows]
        return rank[np.hstack([var[rows], nonlinear[rows]])], np.hstack([coef[rows], np.zeros(nonlinear[rows].shape)])

    if size == 0 or len(flags) < 2:
        all_cols, all_vals = occurrences(slice(None))
        return all_cols, all_vals, np.broadcast_to(flags, all_cols.shape)
    head, _ = occurrences(slice(0, SORT_SAMPLE))
    first = np.argsort(head[0], kind="stable")
    if (np.diff(head[:, first], axis=1) < 0).any():   # rows of different orders (random pairs): sort each
        all_cols, all_vals = occurrences(slice(None))
        order = np.argsort(all_cols, axis=1, kind="stable")
        return (np.take_along_axis(all_cols, order, axis=1), np.take_along_axis(all_vals, order, axis=1),
                np.take_along_axis(np.broadcast_to(flags, all_cols.shape), order, axis=1))
    unsorted = np.zeros(size, dtype=bool)
    for start in range(0, size, BLOCK_ROWS):   # by blocks, so that no temporary is family-sized
        rows = slice(start, start + BLOCK_ROWS)
        block_cols, block_vals = occurrences(rows)
        np.take(block_cols, first, axis=1, out=cols[rows])
        np.take(block_vals, first, axis=1, out=vals[rows])
        unsorted[rows] = (cols[rows, 1:] < cols[rows, :-1]).any(axis=1)
    flags = np.broadcast_to(flags[first], cols.shape)
    if unsorted.any():
        order = np.argsort(cols[unsorted], axis=1, kind="stable")
        cols[unsorted] = np.take_along_axis(cols[unsorted], order, axis=1)
        vals[unsorted] = np.take_along_axis(vals[unsorted], order, axis=1)
        flags = flags.copy()
        flags[unsorted] = np.take_along_axis(flags[unsorted], order, axis=1)
    return cols, vals, flags


def _merge_repeats(cols: np.ndarray, vals: np.ndarray, nonlinear: np.ndarray,
                   real: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows with repeated columns: coefficients summed, a term kept if nonlinear or non-zero."""
    size, width = cols.shape
    row = np.repeat(np.arange(size), width)
    col, val, flag = cols.reshape(-1), vals.reshape(-1), nonlinear.reshape(-1)
    start = np.ones(len(col), dtype=bool)
    start[1:] = (row[1:] != row[:-1]) | (col[1:] != col[:-1])
    first = np.flatnonzero(start)
    val = np.add.reduceat(val, first)
    keep = ((val != 0) | np.logical_or.reduceat(flag, first)) & real.reshape(-1)[first]
    row, col, val = row[first][keep], col[first][keep], val[keep]
    return np.bincount(row, minlength=size), col, val


def _entries(bodies: list[_Prepared], rank: np.ndarray) -> Entries:
    """Jacobian (or gradient) rows of ``bodies`` in order: duplicates summed, zero linear terms dropped.

    Each family writes its entries straight into arrays sized for all occurrences, so the entries
    are never concatenated (memory a process touches first is costly to map); the unused tail is
    never touched.
    """
    bodies = [b for b in bodies if len(b.shift)]
    bound = sum(b.var.size + b.nonlinear.size + len(b.grouped[0]) for b in bodies)
    cols, vals = np.empty(bound, dtype=np.int64), np.empty(bound)
    counts, at = [], 0
    for body in bodies:
        counts.append(_family_entries(body, rank, cols[at:], vals[at:]))
        at += int(counts[-1].sum())
    indptr = np.zeros(sum(len(c) for c in counts) + 1, dtype=np.int64)
    if counts:
        np.cumsum(np.concatenate(counts), out=indptr[1:])
    return Entries(indptr, cols[:at], vals[:at])


def _mark(arrays: list[np.ndarray], n_vars: int) -> np.ndarray:
    """Variables named anywhere in ``arrays`` (-1 ignored)."""
    mark = np.zeros(n_vars + 1, dtype=bool)
    for array in arrays:
        mark[array.reshape(-1)] = True
    return mark[:n_vars]


def _mark_linear(bodies: list[_Prepared], n_vars: int) -> np.ndarray:
    """Variables with a non-zero linear coefficient in ``bodies``, marked block by block of rows."""
    mark = np.zeros(n_vars + 1, dtype=bool)
    for body in bodies:
        for start in range(0, len(body.var), BLOCK_ROWS):
            rows = slice(start, start + BLOCK_ROWS)
            mark[body.var[rows][body.coef[rows] != 0]] = True
    return mark[:n_vars]


def model_fixing(model: Model) -> Fixing:
    """The model's fixed variables (``VarArray.fix``) and their values, written as constants."""
    lb, _, _ = model.flat_bounds()
    arrays = list(model.variables.values())
    mask = np.concatenate([v.fixed.reshape(-1) for v in arrays]) if arrays else np.zeros(0, dtype=bool)
    return Fixing(mask, np.where(mask, lb, 0.0))


def layout(model: Model) -> Layout:
    """Order the model's variables and constraints for the .nl file and count what the header needs.

    Fixed variables become constants and variables that appear nowhere are left out, as AMPL's
    presolve leaves them; ``absent`` lists both with the values they keep.
    """
    n = model.n_vars
    families = list(model.constraints.values())
    ordered = [f for f in families if f.body.is_nonlinear] + [f for f in families if not f.body.is_nonlinear]
    fixing = model_fixing(model)
    rows = [_prepare(f.body, fixing) for f in ordered]
    objectives = [_prepare(o.body, fixing) for o in model.objectives]
    in_cons = _mark([v for r in rows for v in r.nonlinear_variables()], n)
    in_objs = _mark([v for o in objectives for v in o.nonlinear_variables()], n)
    used = in_cons | in_objs | _mark_linear(rows + objectives, n)
    lb, ub, init = model.flat_bounds()
    integer = model.flat_integer()
    binary = integer & (lb >= 0) & (ub <= 1)
    both = in_cons & in_objs
    nonlinear = [both, in_cons & ~in_objs, in_objs & ~in_cons]
    linear = used & ~(in_cons | in_objs)
    groups = [g & part for g in nonlinear for part in (~integer, integer)] + [linear & ~integer, linear & binary,
                                                                           linear & integer & ~binary]
    var_perm = np.concatenate([np.flatnonzero(g) for g in groups]).astype(np.int64)
    var_rank = np.full(n + 1, len(var_perm), dtype=np.int64)
    var_rank[var_perm] = np.arange(len(var_perm))
    absent = np.flatnonzero(~used)
    placed, row = [], 0
    for f in ordered:
        placed.append((f.name, f.body, row))
        row += f.size
    con_perm = (np.concatenate([np.arange(f.start, f.start + f.size) for f in ordered]).astype(np.int64)
                if ordered else np.zeros(0, np.int64))
    shift = np.concatenate([r.shift for r in rows]) if rows else np.zeros(0)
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
        jacobian=_entries(rows, var_rank),
        gradients=_entries(objectives, var_rank),
        con_lo=np.concatenate([f.lo for f in ordered]) - shift if ordered else np.zeros(0),
        con_hi=np.concatenate([f.hi for f in ordered]) - shift if ordered else np.zeros(0),
        var_lo=lb[var_perm],
        var_hi=ub[var_perm],
        var_init=init[var_perm],
        fixing=fixing,
        objective_constants=np.array([float(o.body.const[0]) + float(p.shift[0])
                                      for o, p in zip(model.objectives, objectives)]),
        absent=absent,
        absent_values=np.where(fixing.mask, fixing.values, init)[absent],
    )

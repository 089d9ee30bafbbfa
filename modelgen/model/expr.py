"""Expression templates: one small tree stands for a whole indexed family of scalar expressions.

A node has a ``shape``, the numpy shape of the family it describes. Leaves carry arrays: a
:class:`Const` holds the constant of every instance (broadcastable to the node's shape), a
:class:`VarRef` the model-wide flat index of the variable used by every instance. ``x[:, 0] * p``
therefore builds three nodes whatever the number of instances, the way AMPL's
``subject to c {i in I}: x[i,0] * p[i] ...`` is one declaration, not one object per ``i``.

Numpy arrays and Python numbers combine with nodes by numpy's broadcasting rules; constant
sub-trees fold as they are built.
"""
from __future__ import annotations

import sys
from typing import Any, Callable

import numpy as np

ArrayLike = Any

UNARY_FUNCTIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "neg": np.negative, "abs": np.abs, "sin": np.sin, "cos": np.cos, "tan": np.tan,
    "atan": np.arctan, "exp": np.exp, "log": np.log, "sqrt": np.sqrt, "tanh": np.tanh,
    "sinh": np.sinh, "cosh": np.cosh, "asin": np.arcsin, "acos": np.arccos,
    "asinh": np.arcsinh, "acosh": np.arccosh, "atanh": np.arctanh, "log10": np.log10,
}
BINARY_FUNCTIONS: dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    "add": np.add, "sub": np.subtract, "mul": np.multiply, "div": np.divide,
    "pow": np.power, "atan2": np.arctan2,
}


class Expr:
    """Base of every node. Arithmetic builds new nodes; comparisons build :class:`Relation`."""

    __hash__ = None  # type: ignore[assignment]  # `==` builds a relation, so nodes are not hashable
    shape: tuple[int, ...]

    def __array_ufunc__(self, ufunc: np.ufunc, method: str, *inputs: Any, **kwargs: Any) -> Any:
        """numpy's ufuncs (``np.cos(x)``, ``array * x``, ``A @ x``) build our nodes, or are refused by name."""
        from .arrays import array_ufunc
        return array_ufunc(ufunc, method, *inputs, **kwargs)

    def __array_function__(self, func: Callable[..., Any], types: Any, args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
        """``np.concatenate``, ``np.stack``, ``np.where``, ``np.reshape`` ... on families, or a refusal by name."""
        from .arrays import array_function
        return array_function(func, args, kwargs)

    def __array__(self, dtype: Any = None, copy: bool | None = None) -> np.ndarray:
        """A 0-d object array holding the node: numpy never unpacks a family into per-instance objects,
        and scipy.sparse then leaves ``S @ x`` to our ``__rmatmul__``."""
        if dtype is not None and np.dtype(dtype) != np.dtype(object):
            raise TypeError(
                "a modelgen expression has no numeric value; evaluate it at a point with "
                "modelgen.model.evaluate.evaluate, or keep it in expressions"
            )
        holder = np.empty((), dtype=object)
        holder[()] = self
        return holder

    @property
    def ndim(self) -> int:
        return len(self.shape)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))

    def __len__(self) -> int:
        if not self.shape:
            raise TypeError("len() of a scalar expression")
        return self.shape[0]

    def __add__(self, other: ArrayLike) -> Expr:
        return apply("add", self, other)

    def __radd__(self, other: ArrayLike) -> Expr:
        return apply("add", other, self)

    def __sub__(self, other: ArrayLike) -> Expr:
        return apply("sub", self, other)

    def __rsub__(self, other: ArrayLike) -> Expr:
        return apply("sub", other, self)

    def __mul__(self, other: ArrayLike) -> Expr:
        return apply("mul", self, other)

    def __rmul__(self, other: ArrayLike) -> Expr:
        return apply("mul", other, self)

    def __truediv__(self, other: ArrayLike) -> Expr:
        return apply("div", self, other)

    def __rtruediv__(self, other: ArrayLike) -> Expr:
        return apply("div", other, self)

    def __pow__(self, other: ArrayLike) -> Expr:
        return apply("pow", self, other)

    def __rpow__(self, other: ArrayLike) -> Expr:
        return apply("pow", other, self)

    def __neg__(self) -> Expr:
        return apply("neg", self)

    def __pos__(self) -> Expr:
        return self

    def __ge__(self, other: ArrayLike) -> Relation:
        return Relation(self - other, 0.0, np.inf)

    def __le__(self, other: ArrayLike) -> Relation:
        return Relation(self - other, -np.inf, 0.0)

    def __eq__(self, other: ArrayLike) -> Relation:  # type: ignore[override]
        return Relation(self - other, 0.0, 0.0)

    def __lt__(self, other: ArrayLike) -> Relation:
        raise TypeError(STRICT_INEQUALITY)

    def __gt__(self, other: ArrayLike) -> Relation:
        raise TypeError(STRICT_INEQUALITY)

    def __ne__(self, other: ArrayLike) -> Relation:  # type: ignore[override]
        raise TypeError(NOT_EQUAL)

    def __matmul__(self, other: ArrayLike) -> Expr:
        from .arrays import matmul
        return matmul(self, other)

    def __rmatmul__(self, other: ArrayLike) -> Expr:
        from .arrays import matmul
        return matmul(other, self)

    def __bool__(self) -> bool:
        raise TypeError(
            "an expression has no truth value; for a range write "
            "model.subject_to(name, expr, lb=lo, ub=hi)"
        )

    def __getitem__(self, key: Any) -> Expr:
        return map_leaves(self, lambda a, extra: a[_pad_key(key, extra)])

    @property
    def T(self) -> Expr:
        return self.transpose()

    def transpose(self, *axes: int) -> Expr:
        """Permute the family axes, as ``numpy.transpose``."""
        order = tuple(axes[0] if len(axes) == 1 and isinstance(axes[0], tuple) else axes) or tuple(
            reversed(range(self.ndim))
        )
        ndim = self.ndim
        return map_leaves(self, lambda a, extra: a.transpose(order + tuple(range(ndim, ndim + extra))))

    def reshape(self, *shape: int | tuple[int, ...], order: str = "C") -> Expr:
        """The family with a new shape of the same size, as ``numpy.reshape`` (C order; one -1 allowed)."""
        from .arrays import reshape
        return reshape(self, shape[0] if len(shape) == 1 else shape, order)

    def ravel(self) -> Expr:
        """The family as one axis, in C order, as ``ndarray.ravel``."""
        return self.reshape(-1)

    def sum(self, axis: int | tuple[int, ...] | None = None) -> Expr:
        """``mg.sum(self, axis)``, as ``ndarray.sum``."""
        return sum_(self, axis)


class Const(Expr):
    """A constant per instance; ``value`` broadcasts to ``shape``."""

    def __init__(self, value: ArrayLike):
        self.value = np.asarray(value, dtype=float)
        self.shape = self.value.shape

    def is_scalar(self) -> bool:
        """True when every instance has the same value (the node can be written once)."""
        return self.value.ndim == 0


class VarRef(Expr):
    """Variables: ``index`` holds model-wide flat variable indices, one per instance."""

    def __init__(self, index: np.ndarray, owner: Any):
        self.index = np.asarray(index, dtype=np.int64)
        self.owner = owner
        self.shape = self.index.shape


class Apply(Expr):
    """An operator (by its name in :mod:`modelgen.nl.opcodes`) applied to one or two operands."""

    def __init__(self, op: str, args: tuple[Expr, ...]):
        self.op = op
        self.args = args
        self.shape = np.broadcast_shapes(*(a.shape for a in args))


class Sum(Expr):
    """The sum over the last axis of ``arg``: one ``sumlist`` per instance in the .nl file."""

    def __init__(self, arg: Expr):
        self.arg = arg
        self.shape = arg.shape[:-1]
        self.terms = arg.shape[-1]


class GroupSum(Expr):
    """Sums of different lengths: element ``e`` (C order over ``shape``) is the sum of the terms
    ``indptr[e] .. indptr[e+1]-1`` of ``arg``, a family of shape ``(T,)`` holding every term once.

    This is AMPL's ``sum {k in K: group[k] = b} t[k]`` for every ``b``: a bus summing over its own
    branches. The terms live in their own index space, so no element is padded to the longest.
    """

    def __init__(self, arg: Expr, indptr: np.ndarray, shape: tuple[int, ...]):
        self.arg = arg
        self.indptr = np.asarray(indptr, dtype=np.int64)
        self.shape = tuple(shape)
        if arg.ndim != 1 or len(self.indptr) != int(np.prod(self.shape, dtype=np.int64)) + 1:
            raise ValueError("GroupSum: the terms must be one axis and indptr one entry per element plus one")

    @property
    def counts(self) -> np.ndarray:
        """The number of terms of every element, flat in C order."""
        return np.diff(self.indptr)

    def regroup(self, elements: np.ndarray) -> GroupSum:
        """The sums of ``elements`` (flat element numbers, any shape): terms gathered, none copied twice
        unless an element is."""
        elements = np.asarray(elements, dtype=np.int64)
        counts = self.counts[elements.reshape(-1)]
        indptr = np.zeros(len(counts) + 1, dtype=np.int64)
        np.cumsum(counts, out=indptr[1:])
        terms = ragged_ranges(self.indptr[elements.reshape(-1)], counts)
        arg = map_leaves(self.arg, lambda a, extra: a[terms])
        return GroupSum(arg, indptr, elements.shape)


def ragged_ranges(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """``concatenate([arange(s, s + c) for s, c in zip(starts, counts)])`` without a Python loop."""
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    offsets = np.cumsum(counts) - counts
    return np.repeat(np.asarray(starts, dtype=np.int64) - offsets, counts) + np.arange(total)


def group_totals(values: np.ndarray, indptr: np.ndarray) -> np.ndarray:
    """``values[indptr[e]:indptr[e+1]].sum()`` for every ``e`` (0 for an empty range); works on object
    arrays too, so another tool's expressions can be summed the same way."""
    counts = np.diff(indptr)
    totals = np.zeros(len(counts), dtype=values.dtype)
    filled = counts > 0
    if filled.any():
        totals[filled] = np.add.reduceat(values, indptr[:-1][filled])
    return totals


class Relation:
    """``lo <= body <= hi`` for every instance; built by ``>=``, ``<=`` and ``==`` on expressions."""

    def __init__(self, body: Expr, lo: ArrayLike, hi: ArrayLike):
        self.body, self.lo, self.hi = body, lo, hi

    def __bool__(self) -> bool:
        raise TypeError(
            "a constraint has no truth value; chained comparisons (lo <= e <= hi) cannot be "
            "written in Python, use model.subject_to(name, e, lb=lo, ub=hi)"
        )


def as_expr(value: ArrayLike) -> Expr:
    """Wrap numbers and numpy arrays as constants; expressions pass through."""
    if isinstance(value, Expr):
        return value
    if isinstance(value, Relation):
        raise TypeError("a constraint cannot be used inside an expression")
    array = np.asarray(value)
    if array.dtype == object:
        raise TypeError(
            "an array of expressions is not a modelgen expression: index variable arrays "
            "instead of building numpy arrays of expressions, and join families with "
            "mg.concatenate or mg.stack"
        )
    return Const(array)


def _is_const(node: Expr, value: float | None = None) -> bool:
    if not isinstance(node, Const) or not node.is_scalar():
        return False
    return value is None or float(node.value) == value


def apply(op: str, *operands: ArrayLike) -> Expr:
    """Build ``op(operands)``, folding constants and the identities x+0, x*1, x/1, x**1, x*0."""
    args = tuple(as_expr(a) for a in operands)
    shape = np.broadcast_shapes(*(a.shape for a in args))
    if all(isinstance(a, Const) for a in args):
        fn = UNARY_FUNCTIONS[op] if len(args) == 1 else BINARY_FUNCTIONS[op]
        with np.errstate(all="ignore"):
            return Const(fn(*(a.value for a in args)))
    if len(args) == 2:
        left, right = args
        if op == "add" and _is_const(left, 0.0) or op == "mul" and _is_const(left, 1.0):
            return right
        if op in ("add", "sub") and _is_const(right, 0.0) or op in ("mul", "div", "pow") and _is_const(right, 1.0):
            return left
        if op == "mul" and (_is_const(left, 0.0) or _is_const(right, 0.0)):
            return Const(np.zeros(shape))
        if op == "sub" and _is_const(left, 0.0):
            return apply("neg", right)
    if op == "neg" and isinstance(args[0], Apply) and args[0].op == "neg":
        return args[0].args[0]
    return Apply(op, args)


def _pad_key(key: Any, extra: int) -> Any:
    """Index the leading (family) axes only, leaving ``extra`` trailing axes of a summand alone."""
    if extra == 0:
        return key
    key = key if isinstance(key, tuple) else (key,)
    if any(k is Ellipsis for k in key):
        return key + (slice(None),) * extra
    return key + (Ellipsis,) + (slice(None),) * extra


def map_leaves(node: Expr, fn: Callable[[np.ndarray, int], np.ndarray], shape: tuple[int, ...] | None = None) -> Expr:
    """Apply an array operation to every non-scalar leaf, broadcast to the family ``shape`` first.

    ``fn(array, extra)`` receives each leaf broadcast to its full shape: the family shape followed by
    ``extra`` trailing axes, the summed axes of the enclosing :class:`Sum` nodes.
    """
    return _map(node, fn, node.shape if shape is None else shape, 0)


def _map(node: Expr, fn: Callable[[np.ndarray, int], np.ndarray], full: tuple[int, ...], extra: int) -> Expr:
    if isinstance(node, Const):
        return node if node.is_scalar() else Const(fn(np.broadcast_to(node.value, full), extra))
    if isinstance(node, VarRef):
        return VarRef(fn(np.broadcast_to(node.index, full), extra), node.owner)
    if isinstance(node, Apply):
        return Apply(node.op, tuple(_map(a, fn, full, extra) for a in node.args))
    if isinstance(node, Sum):
        return Sum(_map(node.arg, fn, full + (node.terms,), extra + 1))
    if isinstance(node, GroupSum):
        elements = np.arange(int(np.prod(node.shape, dtype=np.int64))).reshape(node.shape)
        return node.regroup(fn(np.broadcast_to(elements, full), extra))
    raise TypeError(f"not an expression node: {type(node).__name__}")


def leaves(node: Expr) -> list[tuple[Expr, int]]:
    """Every leaf with the number of summed axes above it, depth first."""
    out: list[tuple[Expr, int]] = []
    stack: list[tuple[Expr, int]] = [(node, 0)]
    while stack:
        item, extra = stack.pop()
        if isinstance(item, Apply):
            stack.extend((a, extra) for a in reversed(item.args))
        elif isinstance(item, (Sum, GroupSum)):
            stack.append((item.arg, extra + 1))
        else:
            out.append((item, extra))
    return out


def _function(op: str) -> Callable[[ArrayLike], Any]:
    numeric = UNARY_FUNCTIONS[op]

    def f(x: ArrayLike) -> Any:
        if isinstance(x, Expr):
            return apply(op, x)
        return numeric(x)

    f.__name__ = op
    f.__doc__ = f"{op}(x) on an expression (builds a node) or on numbers (numpy's result)."
    return f


sin = _function("sin")
cos = _function("cos")
tan = _function("tan")
atan = _function("atan")
exp = _function("exp")
log = _function("log")
sqrt = _function("sqrt")
tanh = _function("tanh")
abs_ = _function("abs")
sinh = _function("sinh")
cosh = _function("cosh")
asin = _function("asin")
acos = _function("acos")
asinh = _function("asinh")
acosh = _function("acosh")
atanh = _function("atanh")
log10 = _function("log10")


def atan2(y: ArrayLike, x: ArrayLike) -> Any:
    """atan2(y, x) on expressions or numbers."""
    if isinstance(y, Expr) or isinstance(x, Expr):
        return apply("atan2", y, x)
    return np.arctan2(y, x)


def sum_(expr: ArrayLike, axis: int | tuple[int, ...] | None = None, by: ArrayLike | None = None,
         size: int | None = None) -> Any:
    """Sum over ``axis`` (all axes when None) of an expression family, or numpy's sum of numbers.

    With ``by``, a grouped sum: ``by[k]`` names the group of element ``k`` of ``axis`` (the last
    axis by default) and the result has ``size`` groups there (``by.max() + 1`` by default), each
    summing exactly its own elements; an empty group is 0. This is AMPL's
    ``sum {k in K: by[k] = g} expr[k]`` for every ``g``.
    """
    if by is not None:
        return _grouped_sum(expr, -1 if axis is None else axis, by, size)
    if not isinstance(expr, Expr):
        return np.sum(expr, axis=axis)
    axes = tuple(range(expr.ndim)) if axis is None else (axis,) if isinstance(axis, int) else tuple(axis)
    axes = tuple(sorted(a % expr.ndim for a in axes)) if expr.ndim else ()
    if not axes:
        return expr
    keep = tuple(i for i in range(expr.ndim) if i not in axes)
    moved = expr.transpose(keep + axes) if keep + axes != tuple(range(expr.ndim)) else expr
    if len(axes) > 1:
        moved = map_leaves(moved, lambda a, extra: a.reshape(a.shape[: len(keep)] + (-1,) + a.shape[len(keep) + len(axes):]))
    if moved.shape[-1] == 0:
        return Const(np.zeros(moved.shape[:-1]))
    if isinstance(moved, Const):
        return Const(np.sum(np.broadcast_to(moved.value, moved.shape), axis=-1))
    if moved.shape[-1] == 1:
        return moved[..., 0]
    return Sum(moved)


def _grouped_sum(expr: ArrayLike, axis: int, by: ArrayLike, size: int | None) -> Any:
    """``sum_(expr, axis, by=by, size=size)``: the grouped axis moves to the end of the result."""
    groups = np.asarray(by)
    if groups.ndim != 1 or not np.issubdtype(groups.dtype, np.integer):
        raise ValueError(f"sum: by must be a one-dimensional array of integer group numbers, got {groups.dtype} "
                         f"of shape {groups.shape}")
    n_groups = int(groups.max(initial=-1)) + 1 if size is None else int(size)
    if len(groups) and (groups.min() < 0 or groups.max() >= n_groups):
        raise ValueError(f"sum: group numbers must lie in 0 .. {n_groups - 1} (size={n_groups}), "
                         f"got {int(groups.min())} .. {int(groups.max())}")
    if not isinstance(expr, Expr):
        values = np.moveaxis(np.asarray(expr, dtype=float), axis, -1)
        out = np.zeros(values.shape[:-1] + (n_groups,))
        np.add.at(out, (..., groups), values)
        return out
    axis = axis % expr.ndim if expr.ndim else 0
    if expr.ndim == 0 or expr.shape[axis] != len(groups):
        raise ValueError(f"sum: by has {len(groups)} group numbers for an axis of length "
                         f"{expr.shape[axis] if expr.ndim else 0}")
    moved = expr if axis == expr.ndim - 1 else expr.transpose(tuple(i for i in range(expr.ndim) if i != axis) + (axis,))
    lead = moved.shape[:-1]
    width = len(groups)
    order = np.argsort(groups, kind="stable")
    counts = np.bincount(groups, minlength=n_groups)
    # element (s, g) sums the terms s*width + order[j] for the j of group g
    terms = (np.arange(int(np.prod(lead, dtype=np.int64)))[:, None] * width + order).reshape(-1)
    arg = map_leaves(moved, lambda a, extra: a.reshape((-1,) + a.shape[a.ndim - extra:])[terms])
    counts = np.tile(counts, int(np.prod(lead, dtype=np.int64)))
    indptr = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    return GroupSum(arg, indptr, lead + (n_groups,))


def dot(matrix: ArrayLike, expr: ArrayLike) -> Any:
    """``matrix @ expr`` over the last axis of ``expr``: shape (..., n) -> (..., m) for an (m, n) matrix.

    Each row sums exactly its non-zero entries: rows that all have as many become one ``Sum``,
    rows of different lengths (a scipy.sparse or dense matrix with structural zeros) a grouped sum,
    so no zero-weighted term reaches the ``.nl`` file.
    """
    sparse = sys.modules.get("scipy.sparse")   # a sparse matrix can exist only once scipy.sparse is loaded
    is_sparse = sparse is not None and sparse.issparse(matrix)
    if is_sparse:
        csr = sparse.csr_array(matrix)
        csr.sum_duplicates()
        csr.eliminate_zeros()
        rows, cols, weights = np.repeat(np.arange(csr.shape[0]), np.diff(csr.indptr)), csr.indices, csr.data
        shape = csr.shape
    else:
        a = np.asarray(matrix, dtype=float)
        if a.ndim != 2:
            raise ValueError(f"dot: the matrix must be two-dimensional, got shape {a.shape}")
        rows, cols = np.nonzero(a)
        weights, shape = a[rows, cols], a.shape
    if not isinstance(expr, Expr):
        dense = matrix.toarray() if is_sparse else np.asarray(matrix, dtype=float)
        return np.einsum("mn,...n->...m", dense, np.asarray(expr, dtype=float))
    if expr.ndim == 0 or shape[1] != expr.shape[-1]:
        raise ValueError(f"dot: matrix of shape {shape} does not match an expression of shape {expr.shape}")
    counts = np.bincount(rows, minlength=shape[0])
    if len(rows) == 0:
        return Const(np.zeros(expr.shape[:-1] + (shape[0],)))
    width = int(counts[0])
    if (counts == width).all():
        return sum_(weights.reshape(shape[0], width) * expr[..., cols.reshape(shape[0], width)], axis=-1)
    return sum_(weights * expr[..., cols], by=rows, size=shape[0])


STRICT_INEQUALITY = (
    "strict inequalities (< and >) are not in the .nl model, whose constraints are lo <= body <= hi: "
    "write >= or <= (a solver's tolerance makes them equivalent)"
)
NOT_EQUAL = "!= is not a constraint of the .nl model: write ==, >= or <="

"""The Model: registries of variable arrays, constraint families and objectives."""
from __future__ import annotations

import os
import re
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ModelError, ModelWarning
from .expr import ArrayLike, Expr, Relation, VarRef, as_expr
from .family import Family, Objective, instance_label, flatten

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")
_SUFFIX_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
INT32 = np.iinfo(np.int32)
_PACKAGE = str(Path(__file__).resolve().parent.parent) + os.sep


def _check_name(kind: str, name: str, taken: dict[str, Any]) -> None:
    if not isinstance(name, str) or not _NAME.match(name):
        raise ModelError(
            f"{kind} name {name!r} is not allowed: use ASCII letters, digits, '_' and '.', "
            "starting with a letter or '_' (names go into .nl comments and .row/.col files)"
        )
    if name in taken:
        raise ModelError(f"{kind} name {name!r} is already used in this model")


def _warn(message: str) -> None:
    """A ModelWarning attributed to the first caller outside modelgen, where the value was given."""
    frame, level = sys._getframe(1), 2
    while frame is not None and frame.f_code.co_filename.startswith(_PACKAGE):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, ModelWarning, stacklevel=level)


def _first_outside(values: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   where: np.ndarray | None = None) -> tuple[str, float, str] | None:
    """The first instance where ``values`` leave ``[lo, hi]``: its label, its value and its bounds
    (with how many values are outside when more than one), or None if there is none."""
    bad = (values < lo) | (values > hi)
    if where is not None:
        bad &= where
    if not bad.any():
        return None
    first = int(np.flatnonzero(bad.reshape(-1))[0])
    count = int(bad.sum())
    at = np.unravel_index(first, values.shape)
    more = f" ({count} values are outside)" if count > 1 else ""
    return instance_label(first, values.shape), float(values[at]), f"[{lo[at]:g}, {hi[at]:g}]{more}"


def _bound_into_body(name: str, body: Expr, lb: Any, ub: Any) -> tuple[Expr, float | None, float | None]:
    """``body >= lb`` with an expression ``lb`` as ``body - lb >= 0`` (``ub`` likewise)."""
    if lb is not None and ub is not None:
        which = "lb" if isinstance(lb, Expr) else "ub"
        raise ModelError(
            f"constraint {name}: {which} is an expression, and a range lb <= expr <= ub needs constant bounds; "
            f"declare two families, subject_to('{name}_lo', expr >= lb) and subject_to('{name}_hi', expr <= ub)"
        )
    if lb is not None:
        return body - lb, 0.0, None
    return body - ub, None, 0.0


def _constant_bound(name: str, which: str, value: Any) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(
            f"constraint {name}: {which} must be numbers or one expression, got {type(value).__name__} "
            "(join expressions with mg.stack or mg.concatenate)"
        ) from None


class VarArray(VarRef):
    """An indexed array of decision variables with bounds, initial values and fixings.

    ``integer`` arrays take integer values; a binary array is an integer one with bounds in [0, 1].
    """

    def __init__(self, model: Model, name: str, shape: tuple[int, ...], start: int,
                 lb: ArrayLike, ub: ArrayLike, init: ArrayLike | None, integer: bool = False):
        super().__init__(np.arange(start, start + int(np.prod(shape, dtype=np.int64))).reshape(shape), model)
        self.name = name
        self.start = start
        self.integer = integer
        self.lb = np.array(np.broadcast_to(np.asarray(lb, dtype=float), shape))
        self.ub = np.array(np.broadcast_to(np.asarray(ub, dtype=float), shape))
        if np.isnan(self.lb).any() or np.isnan(self.ub).any():
            raise ModelError(f"variable {name}: NaN bound")
        if (self.lb > self.ub).any():
            raise ModelError(f"variable {name}: a lower bound exceeds its upper bound")
        self.init = np.clip(np.zeros(shape), self.lb, self.ub) if init is None else init
        self.fixed = np.zeros(shape, dtype=bool)
        self._unfixed_lb = self.lb.copy()
        self._unfixed_ub = self.ub.copy()

    @property
    def init(self) -> np.ndarray:
        """Initial values (written to the ``x`` segment), shaped like the variable."""
        return self._init

    @init.setter
    def init(self, values: ArrayLike) -> None:
        values = np.array(np.broadcast_to(np.asarray(values, dtype=float), self.shape))
        if not np.isfinite(values).all():
            raise ModelError(f"variable {self.name}: initial values must be finite")
        outside = _first_outside(values, self.lb, self.ub)
        if outside:
            label, value, bounds = outside
            _warn(f"variable {self.name}{label}: initial value {value:g} is outside its bounds {bounds}")
        self._init = values

    @property
    def declared_lb(self) -> np.ndarray:
        """Lower bounds without the fixings: ``lb`` where free, the bound held before ``fix()`` where fixed."""
        return np.where(self.fixed, self._unfixed_lb, self.lb)

    @property
    def declared_ub(self) -> np.ndarray:
        """Upper bounds without the fixings, as :attr:`declared_lb`."""
        return np.where(self.fixed, self._unfixed_ub, self.ub)

    def fix(self, values: ArrayLike | None = None, mask: ArrayLike | None = None) -> None:
        """Fix the variables (all, or where ``mask`` is True) at ``values`` (default: their init).

        ``lb`` and ``ub`` become the fixed values; the bounds they replace stay in
        :attr:`declared_lb`/:attr:`declared_ub` and come back with :meth:`unfix`.
        """
        where = np.ones(self.shape, dtype=bool) if mask is None else np.broadcast_to(np.asarray(mask, dtype=bool), self.shape)
        vals = self._init if values is None else np.broadcast_to(np.asarray(values, dtype=float), self.shape)
        if not np.isfinite(vals[where]).all():
            raise ModelError(f"variable {self.name}: cannot fix at a non-finite value")
        outside = _first_outside(vals, self.declared_lb, self.declared_ub, where)
        if outside:
            label, value, bounds = outside
            _warn(f"variable {self.name}{label}: fixed at {value:g}, outside its declared bounds {bounds}; "
                  "while fixed, both bounds are the fixed value (unfix() restores the declared ones)")
        newly = where & ~self.fixed
        self._unfixed_lb[newly] = self.lb[newly]
        self._unfixed_ub[newly] = self.ub[newly]
        self.lb[where] = vals[where]
        self.ub[where] = vals[where]
        self._init[where] = vals[where]
        self.fixed |= where

    def unfix(self, mask: ArrayLike | None = None) -> None:
        """Free fixed variables (all, or where ``mask`` is True): their declared bounds come back."""
        where = self.fixed.copy() if mask is None else np.broadcast_to(np.asarray(mask, dtype=bool), self.shape) & self.fixed
        self.lb[where] = self._unfixed_lb[where]
        self.ub[where] = self._unfixed_ub[where]
        self.fixed &= ~where

    def __repr__(self) -> str:
        kind = ", integer" if self.integer else ""
        return f"VarArray({self.name!r}, shape={self.shape}{kind})"


@dataclass(frozen=True)
class SuffixDeclaration:
    """Values of suffix ``name`` on items ``start .. start + values.size - 1`` of ``target``
    (``var``, ``con`` or ``obj``), flat in model order; an integer dtype makes an integer suffix."""

    name: str
    target: str
    start: int
    values: np.ndarray


class Model:
    """An AMPL-style model: variables, constraint families and objectives, each declared once."""

    def __init__(self, name: str = "model"):
        self.name = name
        self.variables: dict[str, VarArray] = {}
        self.constraints: dict[str, Family] = {}
        self.objectives: list[Objective] = []
        self.suffixes: list[SuffixDeclaration] = []
        self.n_vars = 0
        self.n_cons = 0

    def var(self, name: str, shape: int | tuple[int, ...] = (), lb: ArrayLike = -np.inf,
            ub: ArrayLike = np.inf, init: ArrayLike | None = None, integer: bool = False,
            binary: bool = False) -> VarArray:
        """Declare an array of variables; ``shape`` () gives a scalar variable.

        ``integer=True`` makes them integer; ``binary=True`` integer with bounds 0 and 1 (``lb``/``ub``
        may tighten them further).
        """
        _check_name("variable", name, self.variables)
        shape = (shape,) if isinstance(shape, (int, np.integer)) else tuple(int(s) for s in shape)
        if binary:
            lb, ub = np.maximum(lb, 0.0), np.minimum(ub, 1.0)
        array = VarArray(self, name, shape, self.n_vars, lb, ub, init, integer or binary)
        self.variables[name] = array
        self.n_vars += array.size
        return array

    def subject_to(self, name: str, constraint: Relation | Expr, lb: ArrayLike | None = None,
                   ub: ArrayLike | None = None) -> Family:
        """Declare a constraint family: a relation (``e >= 1``, ``a == b``) or ``lb <= expr <= ub``.

        One of ``lb``/``ub`` may be an expression: it moves into the body (``expr - lb >= 0``).
        """
        _check_name("constraint", name, self.constraints)
        if isinstance(constraint, Relation):
            if lb is not None or ub is not None:
                raise ModelError(f"constraint {name}: give either a relation or lb/ub, not both")
            body, lo, hi = constraint.body, constraint.lo, constraint.hi
        else:
            if lb is None and ub is None:
                raise ModelError(f"constraint {name}: an expression needs lb and/or ub")
            body = as_expr(constraint)
            if isinstance(lb, Expr) or isinstance(ub, Expr):
                body, lb, ub = _bound_into_body(name, body, lb, ub)
            lo = -np.inf if lb is None else _constant_bound(name, "lb", lb)
            hi = np.inf if ub is None else _constant_bound(name, "ub", ub)
        shape = np.broadcast_shapes(body.shape, np.shape(lo), np.shape(hi))
        affine = flatten(body, shape, self, f"constraint {name}")
        size = affine.size
        lo = np.broadcast_to(np.asarray(lo, dtype=float), shape).reshape(size) - affine.const
        hi = np.broadcast_to(np.asarray(hi, dtype=float), shape).reshape(size) - affine.const
        if np.isnan(lo).any() or np.isnan(hi).any():
            raise ModelError(f"constraint {name}: NaN bound")
        if (lo > hi).any():
            first = int(np.flatnonzero(lo > hi)[0])
            raise ModelError(f"constraint {name}{instance_label(first, shape)}: lower bound exceeds upper bound")
        affine.const = np.zeros(size)
        family = Family(name, shape, self.n_cons, affine, lo, hi)
        self.constraints[name] = family
        self.n_cons += size
        return family

    def minimize(self, expr: ArrayLike, name: str = "obj") -> Objective:
        """Add an objective to minimise; the first objective is the one solvers use by default."""
        return self._objective(expr, name, 0)

    def maximize(self, expr: ArrayLike, name: str = "obj") -> Objective:
        """Add an objective to maximise."""
        return self._objective(expr, name, 1)

    def _objective(self, expr: ArrayLike, name: str, sense: int) -> Objective:
        _check_name("objective", name, {o.name: o for o in self.objectives})
        body = as_expr(expr)
        if body.shape != ():
            raise ModelError(f"objective {name} must be scalar, got shape {body.shape}: use mg.sum")
        objective = Objective(name, sense, flatten(body, (), self, f"objective {name}"))
        self.objectives.append(objective)
        return objective

    def suffix(self, name: str, target: VarArray | Family | str | Objective, values: ArrayLike) -> SuffixDeclaration:
        """Send suffix ``name`` to the solver on ``target``: a variable array, a constraint family
        (or its name) or an objective. ``values`` are shaped like the target (or broadcast to it);
        integer values make an integer suffix, real values a real one. Zero means "no value"."""
        if not isinstance(name, str) or not _SUFFIX_NAME.match(name):
            raise ModelError(f"suffix name {name!r} is not allowed: use ASCII letters, digits and '_'")
        kind, start, shape = self._suffix_target(name, target)
        values = np.asarray(values)
        if values.dtype == bool:
            values = values.astype(np.int64)
        if not (np.issubdtype(values.dtype, np.integer) or np.issubdtype(values.dtype, np.floating)):
            raise ModelError(f"suffix {name}: values must be integers or reals, got dtype {values.dtype}")
        try:
            values = np.array(np.broadcast_to(values, shape)).reshape(-1)
        except ValueError:
            raise ModelError(f"suffix {name}: values of shape {values.shape} do not fit the target's shape {shape}") from None
        if np.issubdtype(values.dtype, np.integer) and values.size and (values.min() < INT32.min or values.max() > INT32.max):
            raise ModelError(f"suffix {name}: integer values must fit in 32 bits")
        if not np.isfinite(values.astype(float)).all():
            raise ModelError(f"suffix {name}: values must be finite")
        declaration = SuffixDeclaration(name, kind, start, values)
        self.suffixes.append(declaration)
        return declaration

    def _suffix_target(self, name: str, target: Any) -> tuple[str, int, tuple[int, ...]]:
        """``(kind, first item, shape)`` of a suffix target declared in this model."""
        if isinstance(target, str):
            if target not in self.constraints:
                raise ModelError(f"suffix {name}: no constraint family named {target!r}")
            target = self.constraints[target]
        if isinstance(target, VarArray) and self.variables.get(target.name) is target:
            return "var", target.start, target.shape
        if isinstance(target, Family) and self.constraints.get(target.name) is target:
            return "con", target.start, target.shape
        if isinstance(target, Objective) and any(o is target for o in self.objectives):
            return "obj", next(i for i, o in enumerate(self.objectives) if o is target), ()
        raise ModelError(f"suffix {name}: the target must be a variable array, constraint family or objective of this model")

    def flat_integer(self) -> np.ndarray:
        """True for every integer (or binary) variable, in model order."""
        arrays = list(self.variables.values())
        return np.repeat(np.array([v.integer for v in arrays], dtype=bool), [v.size for v in arrays])

    def flat_bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Lower bounds, upper bounds and initial values of all variables in model order."""
        arrays = list(self.variables.values())
        if not arrays:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        return (np.concatenate([v.lb.reshape(-1) for v in arrays]),
                np.concatenate([v.ub.reshape(-1) for v in arrays]),
                np.concatenate([v.init.reshape(-1) for v in arrays]))

    def __repr__(self) -> str:
        return f"Model({self.name!r}: {self.n_vars} variables, {self.n_cons} constraints, {len(self.objectives)} objectives)"

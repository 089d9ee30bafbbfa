"""What a solve came to: the status, and the ``.sol``'s values mapped back to the model's arrays.

The ``.sol`` is in ``.nl`` order; a :class:`Result` keeps the permutations of the ``.nl`` it
answers, so that primal values, duals, bound multipliers and any other suffix come back shaped
like the variables and constraint families they belong to.
"""

from __future__ import annotations

import enum
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.errors import ModelgenError, SolFormatError, SolMismatchError, SolverFailedError
from modelgen.nl.evaluate import evaluate_objective
from modelgen.runner import SolverRun, log_kkt_seconds, log_tail
from modelgen.sol import SolFile, read_sol

LOWER_MULTIPLIERS, UPPER_MULTIPLIERS = "ipopt_zL_out", "ipopt_zU_out"


@dataclass
class WarmStart:
    """A primal-dual point to start a solve from, in model order: values, constraint duals, bound multipliers.

    NaN marks what is unknown (the model's own initial value, or zero for a multiplier, is used there).
    ``Result.warm_start()`` gives the point a solve returned; a caller may also assemble one for
    another model, e.g. a larger NLP that keeps the old one's variables.
    """

    x_flat: np.ndarray
    duals_flat: np.ndarray
    lower_flat: np.ndarray
    upper_flat: np.ndarray


class Status(enum.Enum):
    """What a solve came to, after AMPL's ``solve_result_num`` table; ``.word`` is the stable name."""

    SOLVED = "solved"
    SOLVED_DOUBTFUL = "solved_doubtful"
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"
    LIMIT = "limit"
    FAILURE = "failure"
    ERROR = "error"

    @property
    def word(self) -> str:
        """``solved``, ``solved_doubtful``, ``infeasible``, ``unbounded``, ``limit``, ``failure`` or ``error``."""
        return self.value

    @property
    def ok(self) -> bool:
        """True when the returned point is a solution (possibly a doubtful one)."""
        return self in (Status.SOLVED, Status.SOLVED_DOUBTFUL)


# The solve_result_num that Ipopt's AMPL driver (and ours) writes for its iteration limit; 401-403
# are the CPU-time, wall-time and user limits.
ITERATION_LIMIT = 400

_STATUS_BY_HUNDRED = (Status.SOLVED, Status.SOLVED_DOUBTFUL, Status.INFEASIBLE,
                      Status.UNBOUNDED, Status.LIMIT, Status.FAILURE)


def status_from_code(solve_result_num: int | None) -> Status:
    """AMPL's table: 0-99 solved, 100-199 solved?, 200-299 infeasible, 300-399 unbounded, 400-499 limit, 500-599 failure.

    A missing code or one outside 0-599 (ASL writes -1 when the solver set none) is ``error``.
    """
    if solve_result_num is None or not 0 <= solve_result_num <= 599:
        return Status.ERROR
    return _STATUS_BY_HUNDRED[solve_result_num // 100]


def read_run_sol(run: SolverRun, n_vars: int, n_cons: int) -> SolFile:
    """Read the run's ``.sol`` and check that it answers a problem of ``n_vars`` variables and ``n_cons`` constraints."""
    try:
        sol = read_sol(run.sol_path)
    except SolFormatError as exc:
        if run.returncode < 0 or run.timed_out:
            how = "was stopped at the time limit" if run.timed_out else f"died (exit status {run.returncode})"
            raise SolverFailedError(f"solver {run.command[0]} {how} and left a damaged .sol: {exc}\n"
                                    f"Last lines of its log:\n{log_tail(run.log)}") from exc
        raise
    check_sol_matches(sol, n_vars, n_cons, run.sol_path)
    return sol


def check_sol_matches(sol: SolFile, n_vars: int, n_cons: int, sol_path: str | os.PathLike) -> None:
    """Refuse a ``.sol`` whose counts are not those of the problem it is said to answer."""
    if (sol.n_vars, sol.n_cons) != (n_vars, n_cons):
        raise SolMismatchError(str(sol_path), "counts",
                               f"the .sol answers a problem of {sol.n_vars} variables and {sol.n_cons} constraints, "
                               f"but the .nl has {n_vars} variables and {n_cons} constraints: it belongs to another problem")


@dataclass
class Result:
    """The outcome of a solve, with values mapped back to the model's variables and constraint families.

    Duals follow the ``.sol`` (AMPL) convention as the solver wrote it: a constraint's dual is the
    rate of change of the optimal objective, in the objective's own sense, when the constraint's
    active bound increases. For ``minimize x0**2 + x1**2`` subject to ``x0 + x1 >= 2`` the dual is
    ``+2``; for a maximisation the signs flip with the objective. Bound multipliers come from the
    ``ipopt_zL_out``/``ipopt_zU_out`` suffixes with the signs of Ipopt's AMPL driver (minimising:
    lower ≥ 0, upper ≤ 0; maximising: both negated), so that their sum is the reduced cost.
    Values the solver did not return are NaN. ``x_flat`` and ``duals_flat`` are in the model's
    flat order (in ``.nl`` order for :func:`~modelgen.solvers.solve_nl`, which has no model).
    ``times`` holds wall seconds of ``build`` (None unless ``solve`` built the model), ``write``,
    ``solve`` and ``read``. ``stats`` holds the solver's statistics file when its profile names one
    (the bundled driver's ``--stats``: iterations, evaluation and linear-algebra seconds, factor
    sizes), else None. A Result can be given as ``warm_start=`` to the next solve: primals, duals
    and bound multipliers.
    """

    status: Status
    solve_result_num: int | None
    message: str
    objective: float | None
    iterations: int | None
    solver_time_s: float | None
    times: dict[str, float | None]
    log: str
    x_flat: np.ndarray
    duals_flat: np.ndarray
    sol: SolFile
    solver: Path
    timed_out: bool = False
    run_dir: Path | None = None
    variables: dict[str, tuple[int, tuple[int, ...]]] = field(default_factory=dict)
    constraints: dict[str, tuple[int, tuple[int, ...]]] = field(default_factory=dict)
    var_perm: np.ndarray | None = None
    con_perm: np.ndarray | None = None
    absent: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    stats: dict[str, Any] | None = None

    def value(self, var: Any) -> np.ndarray:
        """Values of a VarArray (or of the variable array with that name), shaped like it."""
        return _slice(self.x_flat, self.variables, var, "variable")

    def dual(self, family: Any) -> np.ndarray:
        """Duals of a constraint family (or of the family with that name), shaped like it."""
        return _slice(self.duals_flat, self.constraints, family, "constraint family")

    def suffix(self, name: str, target: str = "var") -> np.ndarray:
        """A suffix the solver returned, over all variables (``var``) or constraints (``con``) in model order.

        Zero where the solver listed no value and for variables not in the file (fixed or unused);
        NaN everywhere when it returned no such suffix.
        """
        size, perm = (self.x_flat.size, self.var_perm) if target == "var" else (self.duals_flat.size, self.con_perm)
        found = self.sol.suffix(name, target)
        if found is None:
            return np.full(size, np.nan)
        returned = size if perm is None else len(perm)
        values = _to_model_order(found.dense(returned).astype(float), returned,
                                 np.arange(size) if perm is None else perm, size)
        if target == "var":
            values[self.absent] = 0.0
        return values

    @property
    def kkt_s(self) -> float | None:
        """Seconds the solver spent in its KKT systems (factorizations and back-solves), when its log
        says (Ipopt with ``print_timing_statistics=yes``)."""
        return log_kkt_seconds(self.log)

    @property
    def lower_multipliers_flat(self) -> np.ndarray:
        """Multipliers of the variables' lower bounds, in model order."""
        return self.suffix(LOWER_MULTIPLIERS)

    @property
    def upper_multipliers_flat(self) -> np.ndarray:
        """Multipliers of the variables' upper bounds, in model order."""
        return self.suffix(UPPER_MULTIPLIERS)

    def bound_multipliers(self, var: Any) -> tuple[np.ndarray, np.ndarray]:
        """The lower- and upper-bound multipliers of a VarArray (or name), each shaped like it."""
        return (_slice(self.lower_multipliers_flat, self.variables, var, "variable"),
                _slice(self.upper_multipliers_flat, self.variables, var, "variable"))

    def reduced_cost(self, var: Any) -> np.ndarray:
        """Reduced costs of a VarArray (or name), shaped like it: the sum of its two bound multipliers."""
        lower, upper = self.bound_multipliers(var)
        return lower + upper

    def warm_start(self) -> WarmStart:
        """The returned primal-dual point, bound multipliers included, to start another solve from."""
        return WarmStart(self.x_flat, self.duals_flat, self.lower_multipliers_flat, self.upper_multipliers_flat)

    def summary(self) -> dict[str, Any]:
        """The result as plain JSON-ready values (non-finite numbers become None)."""
        return {
            "status": self.status.word,
            "solve_result_num": self.solve_result_num,
            "message": self.message,
            "objective": _finite_or_none(self.objective),
            "iterations": self.iterations,
            "solve_time_s": _finite_or_none(self.times.get("solve")),
            "solver_time_s": _finite_or_none(self.solver_time_s),
            "kkt_s": self.kkt_s,
            "times": {k: _finite_or_none(v) for k, v in self.times.items()},
            "timed_out": self.timed_out,
            "n_vars": self.sol.n_vars,
            "n_cons": self.sol.n_cons,
            "solver": str(self.solver),
            "run_dir": None if self.run_dir is None else str(self.run_dir),
        }

    def to_json(self) -> str:
        """:meth:`summary` as one line of JSON."""
        return json.dumps(self.summary())


def _finite_or_none(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def _slice(flat: np.ndarray, layout: dict[str, tuple[int, tuple[int, ...]]], item: Any, kind: str) -> np.ndarray:
    name = item if isinstance(item, str) else getattr(item, "name", None)
    if name not in layout:
        raise ModelgenError(f"no {kind} named {name!r} in this result (known: {', '.join(layout) or 'none'})")
    start, shape = layout[name]
    return flat[start:start + int(np.prod(shape, dtype=np.int64))].reshape(shape).copy()


def _to_model_order(values: np.ndarray, returned: int, perm: np.ndarray, size: int) -> np.ndarray:
    """``.nl``-ordered values into model order (``out[perm[j]] = values[j]``); NaN where nothing came back."""
    out = np.full(size, np.nan)
    if returned:
        out[np.asarray(perm, dtype=np.int64)] = values
    return out


def used_objective(sol: SolFile, n_objs: int) -> int | None:
    """The 0-based objective the solver optimised: the ``.sol``'s ``objno`` (AMPL numbers it from 0), and the only one when there is one."""
    if n_objs == 1:
        return 0
    if sol.objno is not None and 0 <= sol.objno < n_objs:
        return sol.objno
    return None


def objective_at(problem: Any, sol: SolFile) -> float | None:
    """The objective the solver used, evaluated by our own ``.nl`` evaluator (on a read ``.nl``) at the returned point."""
    index = used_objective(sol, problem.n_objs)
    if index is None or not sol.n_primals:
        return None
    return float(evaluate_objective(problem, sol.primals, i=index))


def from_sol(run: SolverRun, sol: SolFile, solver: Path, objective: float | None, times: dict[str, float | None],
             var_perm: np.ndarray | None = None, con_perm: np.ndarray | None = None,
             absent: np.ndarray | None = None, absent_values: np.ndarray | None = None, **layout: Any) -> Result:
    """The Result of a run: values in model order through ``var_perm``/``con_perm`` (``.nl`` order without them);
    ``absent`` model variables, not in the file, take ``absent_values`` when the solver returned a point."""
    n_vars, n_cons = sol.n_vars, sol.n_cons
    absent = np.zeros(0, dtype=np.int64) if absent is None else np.asarray(absent, dtype=np.int64)
    x = _to_model_order(sol.primals, sol.n_primals, np.arange(n_vars) if var_perm is None else var_perm,
                        n_vars + len(absent))
    if sol.n_primals and len(absent):
        x[absent] = absent_values
    y = _to_model_order(sol.duals, sol.n_duals, np.arange(n_cons) if con_perm is None else con_perm, n_cons)
    return Result(status_from_code(sol.solve_result_num), sol.solve_result_num, sol.message, objective,
                  run.iterations, run.solver_time_s, times, run.log, x, y, sol, solver, run.timed_out,
                  var_perm=var_perm, con_perm=con_perm, absent=absent, **layout)

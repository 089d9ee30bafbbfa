"""Solving: a model or an ``.nl`` file, through an AMPL solver, to a :class:`Result`.

One solve is ``write .nl -> run "solver stub -AMPL key=value ..." -> read stub.sol``. The running
of the process lives in :mod:`modelgen.runner`, the mapping of the answer back to the model in
:mod:`modelgen.result`; this module composes them with the writer, and re-exports both, so that
``modelgen.solvers`` stays the one import path for solving.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import shutil
import sys
import tempfile
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from modelgen.errors import ModelgenError, RunDirError, SolverFailedError
from modelgen.model.evaluate import evaluate_body
from modelgen.nl.reader import read_nl
from modelgen.nl.nlmap import NLMap
from modelgen.nl.writer import NLSuffix, write_nl
from modelgen.result import (Result, Status, WarmStart, check_sol_matches, from_sol, objective_at, read_run_sol,
                             status_from_code, used_objective)
from modelgen.runner import (BUNDLED_SOLVER, PROFILES, STOP_GRACE_S, SolverProfile, SolverRun, check_writable,
                             find_solver, option_args, parse_log, parse_options, run_solver, sol_path_for,
                             solver_profile)
from modelgen.sol import SolFile

__all__ = [
    "BUNDLED_SOLVER", "PROFILES", "STOP_GRACE_S", "Result", "SolFile", "SolverProfile", "SolverRun", "Status",
    "WarmStart", "check_sol_matches", "check_writable", "find_solver", "objective_at", "option_args", "parse_log",
    "parse_options", "read_run_sol", "run_solver", "sol_path_for", "solve", "solve_nl", "solver_arguments",
    "solver_profile", "status_from_code", "solve_written", "write_for_solve",
]

WARM_START_SUFFIXES = ("ipopt_zL_in", "ipopt_zU_in")
WarmStartLike = Result | WarmStart


def solve_nl(nl_path: str | os.PathLike, solver: str | os.PathLike | None = None,
             options: Mapping[str, Any] | Sequence[str] | None = None, timeout: float | None = None,
             log: TextIO | None = None, profile: SolverProfile | str | None = None,
             stop_grace: float = STOP_GRACE_S) -> Result:
    """Solve an ``.nl`` file from anywhere; the ``.sol`` is written beside it, values stay in ``.nl`` order.

    With no model in memory, the objective is recomputed by reading the ``.nl`` and evaluating it.
    """
    nl_path = Path(nl_path).resolve()
    solver_path = find_solver(solver)
    start = time.perf_counter()
    problem = read_nl(nl_path)
    read_nl_s = time.perf_counter() - start
    arguments, hard_limit = solver_arguments(solver_profile(profile, solver_path), options, timeout,
                                             stop_grace=stop_grace)
    run = run_solver(nl_path, solver_path, arguments, hard_limit, log, stop_grace)
    start = time.perf_counter()
    sol = read_run_sol(run, problem.n_vars, problem.n_cons)
    objective = objective_at(problem, sol)
    times = {"build": None, "write": None, "solve": run.wall_s, "read": read_nl_s + time.perf_counter() - start}
    return from_sol(run, sol, solver_path, objective, times)


def solve(model: Any, solver: str | os.PathLike | None = None,
          options: Mapping[str, Any] | Sequence[str] | None = None, timeout: float | None = None,
          run_dir: str | os.PathLike | None = None, keep: bool = False, warm_start: WarmStartLike | None = None,
          stream: bool | TextIO = True, binary: bool = False, comments: bool = False,
          profile: SolverProfile | str | None = None, stop_grace: float = STOP_GRACE_S) -> Result:
    """Write ``model`` as ``.nl``, run an AMPL solver on it, and map the ``.sol`` back to the model.

    ``model``: a Model, or a function without arguments that builds one (then ``times["build"]``
    is measured); ``solver``: a name or path (see :func:`find_solver`); ``options``:
    ``{key: value}`` or ``["key=value"]``; ``timeout``: wall seconds (see :func:`solver_arguments`);
    ``run_dir``: the folder for the ``.nl``, ``.row``/``.col``, ``.sol`` and log (kept; a temporary
    folder otherwise, kept only with ``keep=True`` or when the solve fails); ``warm_start``: a
    previous :class:`Result` whose primals, duals and (for solvers whose profile reads them) bound
    multipliers become the initial point; ``stream``: echo the solver's log live to stdout (True)
    or to a text stream; ``binary``: write a binary ``.nl`` (solvers answer with a binary ``.sol``);
    ``comments``: name every constraint, variable and operator in the text ``.nl``; ``profile``:
    a :class:`SolverProfile` or its name (default: see :func:`solver_profile`); ``stop_grace``:
    seconds the solver gets to write its ``.sol`` once stopped. The objective is evaluated from
    the model in memory at the returned point: the written file is not read again.
    """
    model, build_s = _built(model)
    solver_path = find_solver(solver)
    chosen = solver_profile(profile, solver_path)
    folder, made = _run_folder(run_dir)
    start = time.perf_counter()
    nlmap = write_for_solve(model, folder / _safe_name(model.name), warm_start, chosen, binary, comments)
    write_s = time.perf_counter() - start
    result = solve_written(model, nlmap, solver_path, options, timeout, warm_start, stream, chosen, stop_grace)
    result.times = {"build": build_s, "write": write_s, **result.times}
    if keep or not made:
        result.run_dir = folder
    else:
        shutil.rmtree(folder, ignore_errors=True)
    return result


def write_for_solve(model: Any, stub: Path, warm_start: WarmStartLike | None = None, profile: SolverProfile | None = None,
                    binary: bool = False, comments: bool = False) -> NLMap:
    """The first half of :func:`solve`: ``stub.nl`` (with ``.row``/``.col``) from the start point or a warm start.

    A warm start's bound multipliers go in as suffixes when the ``profile`` says the solver reads them.
    """
    with _initial_point(model, warm_start) as (dual_init, bound_init):
        suffixes = _warm_start_suffixes(bound_init) if profile is not None and profile.bound_suffixes else []
        return _write(model, stub, dual_init, binary, comments, suffixes)


def solve_written(model: Any, nlmap: NLMap, solver: Path, options: Mapping[str, Any] | Sequence[str] | None = None,
                  timeout: float | None = None, warm_start: WarmStartLike | None = None, stream: bool | TextIO = True,
                  profile: SolverProfile | None = None, stop_grace: float = STOP_GRACE_S) -> Result:
    """The second half of :func:`solve`: run the solver on a written ``.nl`` and map its ``.sol`` back to ``model``.

    ``times`` of the result hold ``solve`` (the solver process) and ``read`` (the ``.sol``, mapped).
    """
    profile = profile or solver_profile(None, solver)
    arguments, hard_limit = solver_arguments(profile, options, timeout, warm_start, stop_grace)
    log = sys.stdout if stream is True else (stream or None)
    stub = _stub_of(nlmap.nl_path)
    stats_path = _stats_request(profile, arguments, stub)
    try:
        run = _run_keeping_log(nlmap.nl_path, solver, arguments, hard_limit, log, stub, stop_grace)
        start = time.perf_counter()
        sol = read_run_sol(run, nlmap.n_vars, nlmap.n_cons)
        result = from_sol(run, sol, solver, None, {}, nlmap.var_perm, nlmap.con_perm, nlmap.absent,
                          nlmap.absent_values, variables=nlmap.variables, constraints=nlmap.constraints)
        result.objective = model_objective(model, sol, result.x_flat)
        result.stats = _read_stats(stats_path)
    finally:
        if stats_path is not None:
            stats_path.unlink(missing_ok=True)
    result.times = {"solve": run.wall_s, "read": time.perf_counter() - start}
    return result


def _stats_request(profile: SolverProfile, arguments: list[str], stub: Path) -> Path | None:
    """Ask a solver whose profile names a statistics flag for its statistics file (unless the caller
    already did): the path it will write, added to ``arguments``."""
    flag = profile.stats_option
    if flag is None or any(text.partition("=")[0] == flag for text in arguments):
        return None
    path = stub.with_name(stub.name + ".stats.json")
    path.unlink(missing_ok=True)
    arguments.append(f"{flag}={path}")
    return path


def _read_stats(path: Path | None) -> dict[str, Any] | None:
    """The solver's statistics, when it wrote them (a run stopped early may not)."""
    if path is None:
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _stub_of(nl_path: Path) -> Path:
    nl_path = Path(nl_path)
    return nl_path.with_suffix("") if nl_path.suffix == ".nl" else nl_path


def model_objective(model: Any, sol: SolFile, x_flat: np.ndarray) -> float | None:
    """The objective the solver used, evaluated from the model's own templates at the returned point."""
    index = used_objective(sol, len(model.objectives))
    if index is None or not sol.n_primals:
        return None
    return float(evaluate_body(model.objectives[index].body, x_flat)[0])


def _built(model: Any) -> tuple[Any, float | None]:
    """The model, built first (and timed) when a builder function is given."""
    if hasattr(model, "variables") or not callable(model):
        return model, None
    start = time.perf_counter()
    built = model()
    return built, time.perf_counter() - start


def _run_keeping_log(nl_path: Path, solver: Path, arguments: list[str], hard_limit: float | None,
                     log: TextIO | None, stub: Path, stop_grace: float) -> SolverRun:
    """:func:`run_solver`, with the solver's log saved as ``stub.log`` whether or not the run succeeds."""
    try:
        run = run_solver(nl_path, solver, arguments, hard_limit, log, stop_grace)
    except SolverFailedError as exc:
        _save_log(stub, getattr(exc, "run", None))
        raise
    _save_log(stub, run)
    return run


def _safe_name(name: str) -> str:
    """A file stub from a model name: no dots (they would read as a file suffix), nothing a shell minds."""
    return re.sub(r"[^A-Za-z0-9_-]", "_", str(name)) or "model"


def _run_folder(run_dir: str | os.PathLike | None) -> tuple[Path, bool]:
    """The run folder (created when needed) and whether it is a temporary one made here."""
    try:
        if run_dir is None:
            return Path(tempfile.mkdtemp(prefix="modelgen-run-")), True
        folder = Path(run_dir).expanduser().resolve()
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunDirError(f"cannot create the run folder {run_dir or tempfile.gettempdir()}: "
                          f"{exc.strerror or exc}; choose another with run_dir=...") from exc
    check_writable(folder)
    return folder, False


def _write(model: Any, stub: Path, dual_init: np.ndarray | None, binary: bool, comments: bool,
           suffixes: list[NLSuffix]) -> Any:
    """Write the ``.nl``, ``.row`` and ``.col``; a full disk or a read-only folder becomes a :class:`RunDirError`."""
    try:
        return write_nl(model, stub, binary=binary, comments=comments, names=True, dual_init=dual_init,
                        suffixes=suffixes)
    except OSError as exc:
        reason = "the disk is full" if exc.errno == errno.ENOSPC else (exc.strerror or str(exc))
        raise RunDirError(f"cannot write {stub}.nl: {reason}; free some space or choose another run_dir") from exc


def _save_log(stub: Path, run: SolverRun | None) -> None:
    """Keep the solver's log beside its files, so that a failed or kept run can be looked at later."""
    if run is not None:
        with contextlib.suppress(OSError):
            stub.with_name(stub.name + ".log").write_text(run.log)


def solver_arguments(profile: SolverProfile, options: Mapping[str, Any] | Sequence[str] | None, timeout: float | None,
                     warm_start: WarmStartLike | None = None, stop_grace: float = STOP_GRACE_S) -> tuple[list[str], float | None]:
    """The options as ``key=value`` texts, with what the profile adds for a warm start and a wall limit; and the hard limit.

    With a warm start the profile's ``warm_start_options`` are added (for Ipopt: start from the
    given point and multipliers, with a small barrier parameter and small pushes away from the
    bounds). A profile with a ``wall_time_option`` gets ``timeout`` through it, so that the solver
    stops by itself and returns its last point (status ``limit``); the process is stopped
    ``stop_grace`` seconds later if it still runs. Options the caller gave are never overridden.
    """
    texts = option_args(options)
    given = {text.partition("=")[0].strip() for text in texts}
    extra: dict[str, str] = {}
    if warm_start is not None:
        extra.update(profile.warm_start_options)
    hard_limit = timeout
    if timeout is not None and profile.wall_time_option and profile.wall_time_option not in given:
        extra[profile.wall_time_option] = repr(float(timeout))
        hard_limit = timeout + stop_grace
    return texts + [f"{key}={value}" for key, value in extra.items() if key not in given], hard_limit


def _warm_start_suffixes(bounds: tuple[np.ndarray, np.ndarray] | None) -> list[NLSuffix]:
    """Bound multipliers as the ``ipopt_zL_in``/``ipopt_zU_in`` suffixes (none when the point has none)."""
    if bounds is None:
        return []
    return [NLSuffix(name, "var", values) for name, values in zip(WARM_START_SUFFIXES, bounds)]


@contextlib.contextmanager
def _initial_point(model: Any, warm_start: WarmStartLike | None) -> Iterator[tuple[np.ndarray | None, tuple[np.ndarray, np.ndarray] | None]]:
    """Set the variables' initial values from ``warm_start`` for the write, then restore them.

    Yields the dual start (or None) and the bound multipliers (or None when none are known).
    """
    if warm_start is None:
        yield None, None
        return
    point = warm_start.warm_start() if isinstance(warm_start, Result) else warm_start
    if point.x_flat.size != model.n_vars or point.duals_flat.size != model.n_cons:
        raise ModelgenError(f"warm start has {point.x_flat.size} variables and {point.duals_flat.size} "
                            f"constraints, the model {model.n_vars} and {model.n_cons}: it comes from another model")
    saved = {name: var.init.copy() for name, var in model.variables.items()}
    known = np.isfinite(point.lower_flat).any() or np.isfinite(point.upper_flat).any()
    bounds = (np.nan_to_num(point.lower_flat, nan=0.0), np.nan_to_num(point.upper_flat, nan=0.0)) if known else None
    try:
        for name, var in model.variables.items():
            values = point.x_flat[var.start:var.start + var.size].reshape(var.shape)
            var.init = np.where(np.isfinite(values), values, saved[name])
        duals = point.duals_flat
        yield (np.where(np.isfinite(duals), duals, 0.0) if np.isfinite(duals).any() else None), bounds
    finally:
        for name, var in model.variables.items():
            var.init = saved[name]

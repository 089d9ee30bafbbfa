"""Finding and running AMPL solvers: statuses, live logs, wall-clock limits, and results mapped to the model.

The pipeline of one solve is ``write .nl -> run "solver stub -AMPL key=value ..." -> read stub.sol``.
The solver's exit status is not its answer: the ``.sol`` is. A missing ``.sol``, a damaged one, or
one whose counts differ from the ``.nl`` is an error that says what happened and where the files
are; an infeasible or unbounded problem is not an error but a :class:`Status`.
"""

from __future__ import annotations

import contextlib
import enum
import errno
import json
import math
import os
import pty
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import termios
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from modelgen.errors import (ModelgenError, NLFormatError, RunDirError, SolFormatError, SolMismatchError,
                             SolverFailedError, SolverNotFoundError, SolverOptionError, SolverTimeoutError)
from modelgen.nl.evaluate import evaluate_objective
from modelgen.nl.reader import read_nl
from modelgen.nl.writer import write_nl
from modelgen.sol import SolFile, read_sol

REPO_ROOT = Path(__file__).resolve().parents[1]
BUNDLED_SOLVER = REPO_ROOT / "solver_bin" / "bin" / "ipopt"
SOLVER_ENV = "MODELGEN_SOLVER"
BUILD_HINT = "run `bash setup.sh` (or `bash solver_bin/setup.sh`) to build it"
STOP_GRACE_S = 2.0
LOG_TAIL_LINES = 15
IPOPT_WARM_START_OPTIONS = {"warm_start_init_point": "yes", "mu_init": "1e-06", "warm_start_bound_push": "1e-06",
                            "warm_start_mult_bound_push": "1e-06"}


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


_STATUS_BY_HUNDRED = (Status.SOLVED, Status.SOLVED_DOUBTFUL, Status.INFEASIBLE,
                      Status.UNBOUNDED, Status.LIMIT, Status.FAILURE)


def status_from_code(solve_result_num: int | None) -> Status:
    """AMPL's table: 0-99 solved, 100-199 solved?, 200-299 infeasible, 300-399 unbounded, 400-499 limit, 500-599 failure.

    A missing code or one outside 0-599 (ASL writes -1 when the solver set none) is ``error``.
    """
    if solve_result_num is None or not 0 <= solve_result_num <= 599:
        return Status.ERROR
    return _STATUS_BY_HUNDRED[solve_result_num // 100]


def find_solver(name_or_path: str | os.PathLike | None = None) -> Path:
    """The solver executable to run.

    ``None`` means the default: ``$MODELGEN_SOLVER`` (a name or a path) if set, else the bundled driver
    ``<repo>/solver_bin/bin/ipopt``, else ``ipopt`` on ``PATH``. A name (no ``/``) is looked up in
    ``$MODELGEN_SOLVER_<NAME>`` (e.g. ``MODELGEN_SOLVER_KNITRO``), then, for ``ipopt``, the bundled
    driver, then ``PATH``. A path must name an executable file.
    """
    if name_or_path is None:
        default = os.environ.get(SOLVER_ENV)
        return find_solver(default) if default else _solver_by_name("ipopt")
    text = os.fspath(name_or_path)
    if os.sep in text or (os.altsep and os.altsep in text):
        return _solver_at(Path(text))
    return _solver_by_name(text)


def _env_name(name: str) -> str:
    return f"{SOLVER_ENV}_" + re.sub(r"\W", "_", name).upper()


def _solver_by_name(name: str) -> Path:
    env = _env_name(name)
    if os.environ.get(env):
        return _solver_at(Path(os.environ[env]), f"${env}")
    if name == "ipopt" and _is_executable(BUNDLED_SOLVER):
        return BUNDLED_SOLVER
    found = shutil.which(name)
    if found:
        return Path(found)
    hint = (f"the bundled driver {BUNDLED_SOLVER} is not built: {BUILD_HINT}" if name == "ipopt"
            else f"install it, or name it by path, or set ${env} to its path")
    raise SolverNotFoundError(f"AMPL solver {name!r} not found on PATH; {hint}")


def _solver_at(path: Path, origin: str = "") -> Path:
    path = path.expanduser()
    if _is_executable(path):
        return path.resolve()
    bundled = path.resolve() == BUNDLED_SOLVER.resolve()
    problem = "is not an executable file" if path.exists() else "does not exist"
    hint = f"; {BUILD_HINT}" if bundled else ""
    source = f" (from {origin})" if origin else ""
    raise SolverNotFoundError(f"AMPL solver {path}{source} {problem}{hint}")


def _is_executable(path: Path) -> bool:
    return path.is_file() and os.access(path, os.X_OK)


def option_args(options: Mapping[str, Any] | Sequence[str] | None) -> list[str]:
    """Solver options as ``key=value`` arguments; booleans become ``yes``/``no``, reals keep every digit."""
    if not options:
        return []
    if not isinstance(options, Mapping):
        return [str(o) for o in options]
    return [f"{key}={_option_value(value)}" for key, value in options.items()]


def _option_value(value: Any) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def parse_options(texts: Sequence[str]) -> dict[str, str]:
    """``["key=value", ...]`` from a command line into a dict; a text without ``=`` is an error."""
    options = {}
    for text in texts:
        key, sep, value = text.partition("=")
        if not sep or not key.strip():
            raise SolverOptionError(f"solver option {text!r} must be written key=value")
        options[key.strip()] = value.strip()
    return options


def parse_log(log: str) -> tuple[int | None, float | None]:
    """Iteration count and the solver's own time from its log, when it states them (Ipopt's summary, or a common ``N iterations``)."""
    return _log_iterations(log), _log_seconds(log)


_IPOPT_ITERATIONS = re.compile(r"^Number of Iterations\.*:\s*(\d+)", re.M)
_IPOPT_TABLE_ROW = re.compile(r"^\s*(\d+)r?\s+[-+]?\d\.\d+e[-+]\d+\s+\d\.\d+e[-+]\d+", re.M)
_OTHER_ITERATIONS = (re.compile(r"(\d+)\s+(?:major\s+)?iterations?\b", re.I),
                     re.compile(r"#\s*of\s+iterations\s*=\s*(\d+)", re.I))
_NUMBER = r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
_IPOPT_TOTAL = re.compile(r"^Total (?:CPU secs|seconds|wallclock secs) in IPOPT\s*=\s*" + _NUMBER, re.M)
_IPOPT_WITHOUT_EVALS = re.compile(r"^Total (?:CPU secs|seconds) in IPOPT \(w/o function evaluations\)\s*=\s*" + _NUMBER, re.M)
_IPOPT_EVALS = re.compile(r"^Total (?:CPU secs|seconds) in NLP function evaluations\s*=\s*" + _NUMBER, re.M)


def _log_iterations(log: str) -> int | None:
    for pattern in (_IPOPT_ITERATIONS, _IPOPT_TABLE_ROW, *_OTHER_ITERATIONS):
        found = pattern.findall(log)
        if found:
            return int(found[-1])
    return None


def _log_seconds(log: str) -> float | None:
    total = _IPOPT_TOTAL.findall(log)
    if total:
        return float(total[-1])
    without, evals = _IPOPT_WITHOUT_EVALS.findall(log), _IPOPT_EVALS.findall(log)
    if without:
        return round(float(without[-1]) + (float(evals[-1]) if evals else 0.0), 9)
    return None


@dataclass
class SolverRun:
    """One run of a solver process: its command, exit status, log and the ``.sol`` it wrote."""

    command: list[str]
    returncode: int
    log: str
    wall_s: float
    sol_path: Path
    timed_out: bool
    iterations: int | None
    solver_time_s: float | None


def sol_path_for(nl_path: Path) -> Path:
    """Where an AMPL solver writes the ``.sol`` of ``nl_path``: the stub (``.nl`` removed) plus ``.sol``."""
    stub = _stub(nl_path)
    return stub.with_name(stub.name + ".sol")


def _stub(nl_path: Path) -> Path:
    return nl_path.with_suffix("") if nl_path.suffix == ".nl" else nl_path


def run_solver(nl_path: str | os.PathLike, solver: str | os.PathLike | None = None,
               options: Mapping[str, Any] | Sequence[str] | None = None, timeout: float | None = None,
               log: TextIO | None = None) -> SolverRun:
    """Run ``solver stub -AMPL key=value ...`` in the ``.nl``'s folder and wait for its ``.sol``.

    The solver's output (stdout and stderr, through a pseudo-terminal so that it is line-buffered)
    is written line by line to ``log`` as it comes, and kept. After ``timeout`` seconds the solver's
    process group gets SIGINT, then SIGTERM, then SIGKILL, ``STOP_GRACE_S`` apart; a ``.sol`` it
    writes meanwhile is still used. Raises :class:`SolverTimeoutError` or :class:`SolverFailedError`
    when no new ``.sol`` appears.
    """
    nl_path = Path(nl_path).resolve()
    solver_path = find_solver(solver)
    if not nl_path.is_file():
        raise NLFormatError(str(nl_path), "open", "no such file")
    folder = nl_path.parent
    check_writable(folder)
    sol_path = sol_path_for(nl_path)
    before = _fingerprint(sol_path)
    command = [str(solver_path), str(_stub(nl_path)), "-AMPL", *option_args(options)]
    start = time.perf_counter()
    returncode, lines, timed_out = _run_streaming(command, folder, timeout, log)
    wall = time.perf_counter() - start
    text = "\n".join(lines) + ("\n" if lines else "")
    iterations, seconds = parse_log(text)
    run = SolverRun(command, returncode, text, wall, sol_path, timed_out, iterations, seconds)
    if _fingerprint(sol_path) in (None, before):
        raise _no_sol_error(run, solver_path, timeout)
    return run


def check_writable(folder: Path) -> None:
    """Fail early, with the reason, when the solver could not write its ``.sol`` into ``folder``."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise RunDirError(f"cannot write into the run folder {folder}: {exc.strerror or exc}; the solver writes "
                          "its .sol there, so use a writable folder (run_dir=... in Python)") from exc


def _fingerprint(path: Path) -> tuple[int, int, int] | None:
    """Enough of a file's identity to tell whether the solver wrote it anew."""
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_ino, st.st_mtime_ns, st.st_size


def _open_terminal() -> tuple[int, int]:
    """A pseudo-terminal with output processing off (so ``\\n`` stays ``\\n``); a pipe where none is available."""
    try:
        master, slave = pty.openpty()
    except OSError:
        return os.pipe()
    attrs = termios.tcgetattr(slave)
    attrs[1] &= ~termios.OPOST
    termios.tcsetattr(slave, termios.TCSANOW, attrs)
    return master, slave


def _run_streaming(command: list[str], cwd: Path, timeout: float | None,
                   log: TextIO | None) -> tuple[int, list[str], bool]:
    """Run ``command`` in its own process group, echo its output line by line, stop it at ``timeout``."""
    read_fd, write_fd = _open_terminal()
    try:
        process = subprocess.Popen(command, cwd=cwd, stdin=subprocess.DEVNULL, stdout=write_fd,
                                   stderr=write_fd, start_new_session=True)
    except OSError as exc:
        os.close(read_fd)
        raise SolverFailedError(f"cannot start solver {command[0]}: {exc.strerror or exc}") from exc
    finally:
        os.close(write_fd)
    lines: list[str] = []
    reader = threading.Thread(target=_pump, args=(read_fd, lines, log), daemon=True)
    reader.start()
    timed_out = False
    try:
        process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        timed_out = True
        _stop(process)
    reader.join(timeout=STOP_GRACE_S)
    return process.returncode, lines, timed_out


def _pump(fd: int, lines: list[str], log: TextIO | None) -> None:
    """Read the solver's output until it closes, keeping complete lines and echoing them to ``log``."""
    pending = b""
    with contextlib.suppress(OSError), os.fdopen(fd, "rb", buffering=0) as stream:
        while chunk := stream.read(65536):
            pending += chunk
            *complete, pending = pending.split(b"\n")
            _emit(complete, lines, log)
    if pending:
        _emit([pending], lines, log)


def _emit(raw_lines: list[bytes], lines: list[str], log: TextIO | None) -> None:
    decoded = [raw.decode("utf-8", errors="replace").rstrip("\r") for raw in raw_lines]
    lines.extend(decoded)
    if log is not None and decoded:
        log.write("".join(line + "\n" for line in decoded))
        log.flush()


def _stop(process: subprocess.Popen) -> None:
    """Ask the solver's whole process group to stop, then insist."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(process.pid, sig)
        try:
            process.wait(timeout=STOP_GRACE_S)
            return
        except subprocess.TimeoutExpired:
            continue


def log_tail(log: str, n: int = LOG_TAIL_LINES) -> str:
    """The last ``n`` lines of a log, indented, for error messages."""
    lines = log.rstrip("\n").split("\n")[-n:] if log.strip() else ["(the solver printed nothing)"]
    return "\n".join("    " + line for line in lines)


def _no_sol_error(run: SolverRun, solver: Path, timeout: float | None) -> SolverFailedError:
    """The error for a run without a new ``.sol``; it carries the run (``error.run``) so that callers can keep the log."""
    error = _no_sol_message(run, solver, timeout)
    error.run = run
    return error


def _no_sol_message(run: SolverRun, solver: Path, timeout: float | None) -> SolverFailedError:
    where = f"The run's files are in {run.sol_path.parent}."
    tail = f"Last lines of its log:\n{log_tail(run.log)}"
    if run.timed_out:
        return SolverTimeoutError(f"solver {solver} ran past the time limit of {timeout:g} s, was stopped "
                                  f"after {run.wall_s:.1f} s and wrote no {run.sol_path.name}. {where}\n{tail}")
    if run.returncode < 0:
        name = signal.Signals(-run.returncode).name if -run.returncode in signal.valid_signals() else str(-run.returncode)
        return SolverFailedError(f"solver {solver} was killed by signal {name} (it crashed or was stopped from "
                                 f"outside) before writing {run.sol_path.name}. {where}\n{tail}")
    return SolverFailedError(f"solver {solver} exited with status {run.returncode} and wrote no "
                             f"{run.sol_path.name}. {where}\n{tail}")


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
    ``+2``; for a maximisation the signs flip with the objective. Values the solver did not return
    are NaN. ``x_flat`` and ``duals_flat`` are in the model's flat order (in ``.nl`` order for
    :func:`solve_nl`, which has no model). ``times`` holds wall seconds of ``build`` (None unless
    :func:`solve` built the model), ``write``, ``solve`` and ``read``. A Result can be given as
    ``warm_start=`` to the next :func:`solve`.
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

    def value(self, var: Any) -> np.ndarray:
        """Values of a VarArray (or of the variable array with that name), shaped like it."""
        return _slice(self.x_flat, self.variables, var, "variable")

    def dual(self, family: Any) -> np.ndarray:
        """Duals of a constraint family (or of the family with that name), shaped like it."""
        return _slice(self.duals_flat, self.constraints, family, "constraint family")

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
    """The objective the solver used, evaluated by our own ``.nl`` evaluator (on the read ``.nl``) at the returned point."""
    index = used_objective(sol, problem.n_objs)
    if index is None or not sol.n_primals:
        return None
    return float(evaluate_objective(problem, sol.primals, i=index))


def _result(run: SolverRun, sol: SolFile, solver: Path, objective: float | None, x_flat: np.ndarray,
            duals_flat: np.ndarray, times: dict[str, float | None], **layout: Any) -> Result:
    return Result(status_from_code(sol.solve_result_num), sol.solve_result_num, sol.message, objective,
                  run.iterations, run.solver_time_s, times, run.log, x_flat, duals_flat, sol, solver,
                  run.timed_out, **layout)


def solve_nl(nl_path: str | os.PathLike, solver: str | os.PathLike | None = None,
             options: Mapping[str, Any] | Sequence[str] | None = None, timeout: float | None = None,
             log: TextIO | None = None) -> Result:
    """Solve an ``.nl`` file from anywhere; the ``.sol`` is written beside it, values stay in ``.nl`` order."""
    nl_path = Path(nl_path).resolve()
    solver_path = find_solver(solver)
    start = time.perf_counter()
    problem = read_nl(nl_path)
    read_nl_s = time.perf_counter() - start
    arguments, hard_limit = solver_arguments(solver_path, options, timeout)
    run = run_solver(nl_path, solver_path, arguments, hard_limit, log)
    start = time.perf_counter()
    sol = read_run_sol(run, problem.n_vars, problem.n_cons)
    objective = objective_at(problem, sol)
    x = sol.primals if sol.n_primals else np.full(sol.n_vars, np.nan)
    y = sol.duals if sol.n_duals else np.full(sol.n_cons, np.nan)
    times = {"build": None, "write": None, "solve": run.wall_s, "read": read_nl_s + time.perf_counter() - start}
    return _result(run, sol, solver_path, objective, x, y, times)


def solve(model: Any, solver: str | os.PathLike | None = None,
          options: Mapping[str, Any] | Sequence[str] | None = None, timeout: float | None = None,
          run_dir: str | os.PathLike | None = None, keep: bool = False, warm_start: Result | None = None,
          stream: bool = True, binary: bool = False, comments: bool = False) -> Result:
    """Write ``model`` as ``.nl``, run an AMPL solver on it, and map the ``.sol`` back to the model.

    ``model``: a Model, or a function without arguments that builds one (then ``times["build"]``
    is measured); ``solver``: a name or path (see :func:`find_solver`); ``options``:
    ``{key: value}`` or ``["key=value"]``; ``timeout``: wall seconds (see :func:`solver_arguments`);
    ``run_dir``: the folder for the ``.nl``, ``.row``/``.col``, ``.sol`` and log (kept; a temporary
    folder otherwise, kept only with ``keep=True`` or when the solve fails); ``warm_start``: a
    previous :class:`Result` whose primals and duals become the initial point; ``stream``: echo
    the solver's log to stdout live; ``binary``: write a binary ``.nl`` (solvers answer with a
    binary ``.sol``); ``comments``: name every constraint, variable and operator in the text ``.nl``.
    """
    model, build_s = _built(model)
    solver_path = find_solver(solver)
    folder, made = _run_folder(run_dir)
    stub = folder / _safe_name(model.name)
    arguments, hard_limit = solver_arguments(solver_path, options, timeout, warm_start)
    start = time.perf_counter()
    with _initial_point(model, warm_start) as dual_init:
        nlmap = _write(model, stub, dual_init, binary, comments)
    write_s = time.perf_counter() - start
    run = _run_keeping_log(nlmap.nl_path, solver_path, arguments, hard_limit, sys.stdout if stream else None, stub)
    start = time.perf_counter()
    sol = read_run_sol(run, nlmap.n_vars, nlmap.n_cons)
    x_flat = _to_model_order(sol.primals, sol.n_primals, nlmap.var_perm, model.n_vars)
    duals_flat = _to_model_order(sol.duals, sol.n_duals, nlmap.con_perm, model.n_cons)
    objective = objective_at(read_nl(nlmap.nl_path), sol)
    times = {"build": build_s, "write": write_s, "solve": run.wall_s, "read": time.perf_counter() - start}
    result = _result(run, sol, solver_path, objective, x_flat, duals_flat, times,
                     variables=nlmap.variables, constraints=nlmap.constraints)
    if keep or not made:
        result.run_dir = folder
    else:
        shutil.rmtree(folder, ignore_errors=True)
    return result


def _built(model: Any) -> tuple[Any, float | None]:
    """The model, built first (and timed) when a builder function is given."""
    if hasattr(model, "variables") or not callable(model):
        return model, None
    start = time.perf_counter()
    built = model()
    return built, time.perf_counter() - start


def _run_keeping_log(nl_path: Path, solver: Path, arguments: list[str], hard_limit: float | None,
                     log: TextIO | None, stub: Path) -> SolverRun:
    """:func:`run_solver`, with the solver's log saved as ``stub.log`` whether or not the run succeeds."""
    try:
        run = run_solver(nl_path, solver, arguments, hard_limit, log)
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


def _write(model: Any, stub: Path, dual_init: np.ndarray | None, binary: bool, comments: bool) -> Any:
    """Write the ``.nl``, ``.row`` and ``.col``; a full disk or a read-only folder becomes a :class:`RunDirError`."""
    try:
        return write_nl(model, stub, binary=binary, comments=comments, names=True, dual_init=dual_init)
    except OSError as exc:
        reason = "the disk is full" if exc.errno == errno.ENOSPC else (exc.strerror or str(exc))
        raise RunDirError(f"cannot write {stub}.nl: {reason}; free some space or choose another run_dir") from exc


def _save_log(stub: Path, run: SolverRun | None) -> None:
    """Keep the solver's log beside its files, so that a failed or kept run can be looked at later."""
    if run is not None:
        with contextlib.suppress(OSError):
            stub.with_name(stub.name + ".log").write_text(run.log)


def solver_arguments(solver: Path, options: Mapping[str, Any] | Sequence[str] | None, timeout: float | None,
                     warm_start: Result | None = None) -> tuple[list[str], float | None]:
    """The options as ``key=value`` texts, with what the solver needs for a warm start and a wall limit; and the hard limit.

    Ipopt gets ``IPOPT_WARM_START_OPTIONS`` with a warm start: start from the given point and
    duals, with a small barrier parameter and small pushes away from the bounds (the bound
    multipliers themselves are not carried by an ``.nl`` and start from Ipopt's defaults). The
    bundled driver also gets
    ``max_wall_time=timeout``, so that it stops by itself and returns its last point (status
    ``limit``); the process is stopped ``STOP_GRACE_S`` later if it still runs. Options the caller
    gave are never overridden.
    """
    texts = option_args(options)
    given = {text.partition("=")[0].strip() for text in texts}
    extra: dict[str, str] = {}
    if warm_start is not None and solver.name.lower().startswith("ipopt"):
        extra.update(IPOPT_WARM_START_OPTIONS)
    hard_limit = timeout
    if timeout is not None and _is_bundled(solver) and "max_wall_time" not in given:
        extra["max_wall_time"] = repr(float(timeout))
        hard_limit = timeout + STOP_GRACE_S
    return texts + [f"{key}={value}" for key, value in extra.items() if key not in given], hard_limit


def _is_bundled(solver: Path) -> bool:
    return solver.resolve() == BUNDLED_SOLVER.resolve()


@contextlib.contextmanager
def _initial_point(model: Any, warm_start: Result | None) -> Iterator[np.ndarray | None]:
    """Set the variables' initial values from ``warm_start`` for the write, then restore them; yields the dual start."""
    if warm_start is None:
        yield None
        return
    if warm_start.x_flat.size != model.n_vars or warm_start.duals_flat.size != model.n_cons:
        raise ModelgenError(f"warm start has {warm_start.x_flat.size} variables and {warm_start.duals_flat.size} "
                            f"constraints, the model {model.n_vars} and {model.n_cons}: it comes from another model")
    saved = {name: var.init.copy() for name, var in model.variables.items()}
    try:
        for name, var in model.variables.items():
            values = warm_start.x_flat[var.start:var.start + var.size].reshape(var.shape)
            var.init = np.where(np.isfinite(values), values, saved[name])
        duals = warm_start.duals_flat
        yield np.where(np.isfinite(duals), duals, 0.0) if np.isfinite(duals).any() else None
    finally:
        for name, var in model.variables.items():
            var.init = saved[name]

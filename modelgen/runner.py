"""Finding and running AMPL solver processes: options, live log, wall-clock limits and signals.

A run is ``solver stub -AMPL key=value ...`` in the ``.nl``'s folder; its answer is the ``.sol`` it
writes, not its exit status. A run without a new ``.sol`` is an error that says what happened and
where the files are. What a solver needs beyond the user's options (how to warm start it, which
option is its own wall-clock limit, whether it reads bound suffixes) is a :class:`SolverProfile`:
data chosen by the caller, never guessed from the solver's name.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import pty
import re
import shutil
import signal
import subprocess
import tempfile
import termios
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from modelgen.errors import NLFormatError, RunDirError, SolverFailedError, SolverNotFoundError, SolverOptionError, SolverTimeoutError

REPO_ROOT = Path(__file__).resolve().parents[1]
BUNDLED_SOLVER = REPO_ROOT / "solver_bin" / "bin" / "ipopt"
SOLVER_ENV = "MODELGEN_SOLVER"
BUILD_HINT = "run `bash setup.sh` (or `bash solver_bin/setup.sh`) to build it"
STOP_GRACE_S = 10.0
LOG_TAIL_LINES = 15


@dataclass(frozen=True)
class SolverProfile:
    """What a kind of solver can do beyond taking the user's options.

    ``warm_start_options`` make it start from the given primal-dual point; ``wall_time_option``
    names its own wall-clock limit, so that it stops by itself and returns its last point;
    ``bound_suffixes`` says it reads ``ipopt_zL_in``/``ipopt_zU_in`` and writes ``..._out``;
    ``stats_option`` names its command-line flag that writes the run's statistics as JSON
    (``--stats=FILE``: iterations, evaluation and linear-algebra seconds, factor sizes).
    """

    name: str
    warm_start_options: Mapping[str, str] = field(default_factory=dict)
    wall_time_option: str | None = None
    bound_suffixes: bool = False
    stats_option: str | None = None


# Start at the given point and multipliers with a barrier parameter below the default tolerance and
# tiny pushes off the bounds, so that a point that was optimal stays so and is confirmed in a few
# iterations. Ipopt 3.11 pushes the slacks of inequality rows by bound_push and bound_frac even in a
# warm start, and relaxes every bound by bound_relax_factor, so both are turned off too.
_IPOPT_WARM_START = {"warm_start_init_point": "yes", "mu_init": "1e-09", "warm_start_bound_push": "1e-10",
                     "warm_start_mult_bound_push": "1e-10", "bound_push": "1e-10", "bound_frac": "1e-10",
                     "bound_relax_factor": "0"}
PROFILES: dict[str, SolverProfile] = {
    # The bundled driver (solver_bin/README.md): Ipopt with its own wall-time limit.
    "bundled": SolverProfile("bundled", _IPOPT_WARM_START, "max_wall_time", True, "--stats"),
    # Ipopt's own AMPL driver (ASL): same warm start and suffixes, no wall-time option before 3.14.
    "ipopt": SolverProfile("ipopt", _IPOPT_WARM_START, None, True),
    # Any other AMPL solver: nothing is added to the user's options.
    "generic": SolverProfile("generic"),
}


def solver_profile(profile: SolverProfile | str | None, solver: Path) -> SolverProfile:
    """The profile to use: the one given (or named), else ``bundled`` for the bundled driver and ``generic`` otherwise."""
    if isinstance(profile, SolverProfile):
        return profile
    if profile is None:
        return PROFILES["bundled" if _same_file(solver, BUNDLED_SOLVER) else "generic"]
    if profile not in PROFILES:
        raise SolverOptionError(f"unknown solver profile {profile!r} (known: {', '.join(PROFILES)})")
    return PROFILES[profile]


def _same_file(a: Path, b: Path) -> bool:
    with contextlib.suppress(OSError):
        return os.path.samefile(a, b)
    return False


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


_IPOPT_KKT = re.compile(r"^\s*StdAugSystemSolverMultiSolve\.*:\s*" + _NUMBER, re.M)


def log_kkt_seconds(log: str) -> float | None:
    """CPU seconds in the KKT systems (factorizations and back-solves), from Ipopt's timing
    statistics (``print_timing_statistics=yes``); None when the log has none. CPU seconds, like
    the solver's own total, so that the share is the same clock over the same clock. Ipopt 3.11
    books MUMPS's numerical factorization under the solve, not under LinearSystemFactorization, so
    the whole linear-system time is the measure that means the same for every linear solver."""
    found = _IPOPT_KKT.findall(log)
    return float(found[-1]) if found else None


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
               log: TextIO | None = None, stop_grace: float = STOP_GRACE_S) -> SolverRun:
    """Run ``solver stub -AMPL key=value ...`` in the ``.nl``'s folder and wait for its ``.sol``.

    The solver's output (stdout and stderr, through a pseudo-terminal so that it is line-buffered)
    is written line by line to ``log`` as it comes, and kept. After ``timeout`` seconds the solver's
    process group gets SIGINT and ``stop_grace`` seconds to write its ``.sol``, then SIGTERM and
    SIGKILL; a ``.sol`` it writes meanwhile is still used. The solver never outlives this call: an
    exception here (Ctrl-C, a SIGTERM turned into one) stops it the same way before going on, and
    it is killed with the calling process. Raises :class:`SolverTimeoutError` or
    :class:`SolverFailedError` when no new ``.sol`` appears.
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
    bundled = _same_file(solver_path, BUNDLED_SOLVER)
    if bundled:
        command.append(f"--die-with-parent={os.getpid()}")
    start = time.perf_counter()
    returncode, lines, timed_out = _run_streaming(command, folder, timeout, log, stop_grace,
                                                  None if bundled else _prepare_child)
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


def _run_streaming(command: list[str], cwd: Path, timeout: float | None, log: TextIO | None,
                   stop_grace: float, preexec: Callable[[], None] | None) -> tuple[int, list[str], bool]:
    """Run ``command`` in its own process group, echo its output line by line, stop it at ``timeout``.

    ``preexec`` runs in the child before the exec; without one, Python starts the child with
    ``vfork``, which does not copy this process's page tables (a start an order of magnitude faster from a large process).
    """
    read_fd, write_fd = _open_terminal()
    try:
        process = subprocess.Popen(command, cwd=cwd, stdin=subprocess.DEVNULL, stdout=write_fd,
                                   stderr=write_fd, start_new_session=True, preexec_fn=preexec)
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
        _stop(process, stop_grace)
    except BaseException:
        _stop(process, stop_grace)
        raise
    reader.join(timeout=stop_grace)
    return process.returncode, lines, timed_out


_PR_SET_PDEATHSIG = 1
_LIBC = ctypes.CDLL(None, use_errno=True)


def _prepare_child() -> None:
    """In the child, before exec: the kernel sends SIGKILL when the process that started it dies (Linux),
    and SIGINT and SIGTERM act by default, so that a stop reaches a solver whose parent ignores or
    blocks them (started under ``nohup ... &``, or in a sweep's worker). The bundled driver does
    both itself (``--die-with-parent``), so it keeps the faster start without this hook."""
    with contextlib.suppress(AttributeError, OSError):
        _LIBC.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})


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


def _stop(process: subprocess.Popen, grace: float) -> None:
    """Ask the solver's whole process group to stop and write its ``.sol`` (SIGINT, ``grace`` seconds), then insist."""
    for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, min(grace, 1.0)), (signal.SIGKILL, 5.0)):
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(process.pid, sig)
        try:
            process.wait(timeout=wait)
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


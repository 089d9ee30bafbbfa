"""Running AMPL solvers: fake solver executables written here stand for crashes, hangs and bad output."""

import argparse
import errno
import io
import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import modelgen as mg
from modelgen import runner, solvers
from modelgen.cli import run as run_cli
from modelgen.sol import read_sol
from modelgen.errors import (ModelgenError, RunDirError, SolFormatError, SolMismatchError, SolverFailedError,
                             SolverNotFoundError, SolverTimeoutError)
from modelgen.solvers import (Status, find_solver, option_args, parse_log, parse_options, read_run_sol,
                              run_solver, status_from_code)

REPO = Path(__file__).resolve().parents[2]


def sol_text(n_cons: int = 1, n_vars: int = 2, code: int = 0, message: str = "fake: done") -> str:
    duals = "".join(f"{0.5 * (i + 1)}\n" for i in range(n_cons))
    primals = "".join(f"{i + 1.0}\n" for i in range(n_vars))
    return f"{message}\n\nOptions\n3\n1\n1\n0\n{n_cons}\n{n_cons}\n{n_vars}\n{n_vars}\n{duals}{primals}objno 0 {code}\n"


def fake_solver(tmp_path: Path, body: str, name: str = "fake") -> Path:
    """A Python script that behaves like an AMPL solver: argv is ``stub -AMPL key=value ...``."""
    path = tmp_path / name
    path.write_text(f"#!{sys.executable}\nimport os, signal, sys, time\nstub = sys.argv[1]\n" + textwrap.dedent(body))
    path.chmod(0o755)
    return path


@pytest.fixture
def nl_file(tmp_path: Path) -> Path:
    path = tmp_path / "prob.nl"
    path.write_text("g3 1 1 0\n")
    return path


def test_good_run_streams_the_log_passes_options_and_parses_ipopt_figures(tmp_path, nl_file):
    solver = fake_solver(tmp_path, f"""
        print("This is a fake Ipopt;", " ".join(sys.argv[2:]))
        print("warning on stderr", file=sys.stderr)
        print("Number of Iterations....: 7")
        print("Total CPU secs in IPOPT (w/o function evaluations)   =      0.020")
        print("Total CPU secs in NLP function evaluations           =      0.005")
        open(stub + ".sol", "w").write({sol_text()!r})
    """)
    log = io.StringIO()
    run = run_solver(nl_file, solver, {"tol": 1e-8, "print_level": 5, "warm": True}, log=log)
    assert run.command[1:] == [str(tmp_path / "prob"), "-AMPL", "tol=1e-08", "print_level=5", "warm=yes"]
    assert "This is a fake Ipopt; -AMPL tol=1e-08 print_level=5 warm=yes" in log.getvalue()
    assert "warning on stderr" in run.log and run.log == log.getvalue()
    assert run.iterations == 7 and run.solver_time_s == pytest.approx(0.025)
    assert run.returncode == 0 and not run.timed_out
    sol = read_run_sol(run, n_vars=2, n_cons=1)
    np.testing.assert_array_equal(sol.primals, [1.0, 2.0])


def test_the_kkt_time_is_read_on_the_solvers_own_clock():
    """The CPU column of Ipopt's timing statistics, as its total is: with MUMPS the wall time of
    the KKT systems exceeded the CPU total (crossing traffic of 50: 744.9 s against 713.1 s)."""
    log = textwrap.dedent("""\
        OverallAlgorithm....................:    713.090 (sys:     53.561 wall:    787.808)
         StdAugSystemSolverMultiSolve.......:    672.142 (sys:     53.063 wall:    744.949)
        Total CPU secs in IPOPT (w/o function evaluations)   =    689.927
        Total CPU secs in NLP function evaluations           =     23.163
    """)
    assert runner.log_kkt_seconds(log) == pytest.approx(672.142)
    assert runner.log_kkt_seconds(log) <= parse_log(log)[1]


class _TimedLog(io.StringIO):
    def __init__(self):
        super().__init__()
        self.stamps: list[tuple[float, str]] = []

    def write(self, text):
        self.stamps.append((time.perf_counter(), text))
        return super().write(text)


def test_log_lines_arrive_while_the_solver_runs(tmp_path, nl_file):
    solver = fake_solver(tmp_path, f"""
        print("iteration 1")
        time.sleep(1.0)
        print("iteration 2")
        open(stub + ".sol", "w").write({sol_text()!r})
    """)
    log = _TimedLog()
    run_solver(nl_file, solver, log=log)
    end = time.perf_counter()
    first = next(stamp for stamp, text in log.stamps if "iteration 1" in text)
    assert end - first > 0.7


def test_no_sol_written_is_a_clear_error_with_the_log_tail(tmp_path, nl_file):
    solver = fake_solver(tmp_path, """
        print("EXIT: Invalid number in NLP function or derivative detected.")
    """)
    with pytest.raises(SolverFailedError) as info:
        run_solver(nl_file, solver)
    message = str(info.value)
    assert "exited with status 0 and wrote no prob.sol" in message
    assert "Invalid number in NLP function" in message and str(tmp_path) in message


def test_an_old_sol_is_not_taken_for_a_new_one(tmp_path, nl_file):
    (tmp_path / "prob.sol").write_text(sol_text())
    solver = fake_solver(tmp_path, "sys.exit(3)\n")
    with pytest.raises(SolverFailedError, match="exited with status 3 and wrote no prob.sol"):
        run_solver(nl_file, solver)


def test_truncated_sol_names_the_file_and_line(tmp_path, nl_file):
    solver = fake_solver(tmp_path, f"open(stub + '.sol', 'w').write({sol_text()[:-20]!r})\n")
    run = run_solver(nl_file, solver)
    with pytest.raises(SolFormatError) as info:
        read_run_sol(run, n_vars=2, n_cons=1)
    assert str(info.value).startswith(f"{tmp_path / 'prob.sol'}: line ") and "truncated" in str(info.value)


def limit_past_the_start(tmp_path: Path, nl_file: Path) -> float:
    """A time limit that a fake solver's start cannot use up on this machine now: three times the
    measured run of one that only prints and writes its .sol, and at least a second."""
    quick = fake_solver(tmp_path, f"print('up', flush=True)\nopen(stub + '.sol', 'w').write({sol_text()!r})\n", "quick")
    return max(1.0, 3 * run_solver(nl_file, quick).wall_s)


def test_hanging_solver_is_stopped_at_the_limit(tmp_path, nl_file):
    """The limit's SIGINT stops it (Python's KeyboardInterrupt ends it by SIGINT), not the SIGTERM
    after the grace: also when the tests run under ``nohup ... &``, which hands SIGINT on ignored."""
    limit = limit_past_the_start(tmp_path, nl_file)
    solver = fake_solver(tmp_path, """
        print("thinking...", flush=True)
        time.sleep(600)
    """)
    start = time.perf_counter()
    with pytest.raises(SolverTimeoutError) as info:
        run_solver(nl_file, solver, timeout=limit)
    assert time.perf_counter() - start >= limit
    assert info.value.run.returncode == -signal.SIGINT
    assert f"time limit of {limit:g} s" in str(info.value) and "thinking..." in str(info.value)


def test_solver_ignoring_sigint_and_sigterm_is_killed(tmp_path, nl_file):
    limit = limit_past_the_start(tmp_path, nl_file)
    solver = fake_solver(tmp_path, """
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        print("deaf", flush=True)
        time.sleep(600)
    """)
    with pytest.raises(SolverTimeoutError) as info:
        run_solver(nl_file, solver, timeout=limit, stop_grace=1.0)
    assert info.value.run.returncode == -signal.SIGKILL and "deaf" in info.value.run.log


# A parent that turns SIGTERM into an exception, so that run_solver stops its solver on the way out.
PARENT = """
import signal, sys
from modelgen.runner import run_solver

def leave(*_):
    raise SystemExit(143)

signal.signal(signal.SIGTERM, leave)
run_solver(sys.argv[1], sys.argv[2], sys.argv[3:], log=sys.stdout)
"""


def parent_with_sigint(disposition: str) -> Callable[[], None]:
    """Before the parent's exec: SIGINT ignored (as ``nohup ... &`` or ``&`` in a script hands it on) or blocked."""
    def prepare() -> None:
        if disposition == "ignored":
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        else:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    return prepare


def stop_parent_after(nl: Path, solver: Path, options: list[str], disposition: str, ready: str) -> str:
    """Run PARENT with SIGINT ``disposition``, SIGTERM it once its solver printed a line matching ``ready``; its output."""
    parent = subprocess.Popen([sys.executable, "-c", PARENT, str(nl), str(solver), *options], cwd=REPO,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              preexec_fn=parent_with_sigint(disposition))
    seen = []
    try:
        for line in parent.stdout:
            seen.append(line)
            if re.search(ready, line):
                break
        parent.send_signal(signal.SIGTERM)
        out, err = parent.communicate(timeout=120)
    finally:
        if parent.poll() is None:
            parent.kill()
    assert parent.returncode == 143 and "Traceback" not in err, err
    return "".join(seen) + out


@pytest.mark.parametrize("disposition", ["ignored", "blocked"])
def test_a_solver_is_stopped_gently_when_its_parent_ignores_or_blocks_sigint(tmp_path, nl_file, disposition):
    """The solver gets SIGINT's default action back, so its own handler writes the .sol; inherited,
    the SIGINT would do nothing and the SIGTERM after the grace would leave no .sol."""
    solver = fake_solver(tmp_path, f"""
        try:
            print("ready", flush=True)
            time.sleep(600)
        except KeyboardInterrupt:
            open(stub + ".sol", "w").write({sol_text(code=403, message="fake: stopped by SIGINT")!r})
    """)
    stop_parent_after(nl_file, solver, [], disposition, "^ready")
    assert (tmp_path / "prob.sol").read_text().startswith("fake: stopped by SIGINT")


@pytest.mark.skipif(not runner.BUNDLED_SOLVER.exists(), reason="solver_bin/bin/ipopt not built (bash setup.sh)")
@pytest.mark.parametrize("disposition", ["ignored", "blocked"])
def test_the_bundled_driver_is_stopped_by_sigint_when_its_parent_ignores_or_blocks_it(tmp_path, disposition):
    nl = tmp_path / "hs071.nl"
    nl.write_bytes((REPO / "tests" / "solver_bin" / "fixtures" / "hs071.nl").read_bytes())
    never_ending = ["sb=yes", "max_iter=100000000", "mu_strategy=monotone", "mu_init=1e4",
                    "mu_linear_decrease_factor=0.9999", "mu_superlinear_decrease_power=1.0001",
                    "mu_allow_fast_monotone_decrease=no"]
    stop_parent_after(nl, runner.BUNDLED_SOLVER, never_ending, disposition, r"^\s*\d+\s+[-+]?\d\.\d+e[-+]\d+")
    sol = read_sol(tmp_path / "hs071.sol")
    assert sol.solve_result_num == 403 and "Stopped by the user (SIGINT)" in sol.message


def test_solver_that_writes_its_sol_when_interrupted_keeps_its_answer(tmp_path, nl_file):
    solver = fake_solver(tmp_path, f"""
        def stop(*_):
            open(stub + ".sol", "w").write({sol_text(code=403, message="fake: stopped by user")!r})
            sys.exit(0)
        signal.signal(signal.SIGINT, stop)
        time.sleep(600)
    """)
    run = run_solver(nl_file, solver, timeout=0.5)
    assert run.timed_out
    assert status_from_code(read_run_sol(run, 2, 1).solve_result_num) is Status.LIMIT


def test_crash_by_signal_is_named(tmp_path, nl_file):
    solver = fake_solver(tmp_path, """
        print("about to crash", flush=True)
        os.kill(os.getpid(), signal.SIGSEGV)
    """)
    with pytest.raises(SolverFailedError, match="killed by signal SIGSEGV") as info:
        run_solver(nl_file, solver)
    assert "about to crash" in str(info.value)


def test_crash_after_a_partial_sol_says_the_solver_died(tmp_path, nl_file):
    solver = fake_solver(tmp_path, f"""
        open(stub + ".sol", "w").write({sol_text()[:30]!r})
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    run = run_solver(nl_file, solver)
    with pytest.raises(SolverFailedError, match=r"died \(exit status -9\) and left a damaged .sol"):
        read_run_sol(run, 2, 1)


def test_sol_with_wrong_counts_is_refused(tmp_path, nl_file):
    solver = fake_solver(tmp_path, f"open(stub + '.sol', 'w').write({sol_text(n_cons=1, n_vars=3)!r})\n")
    run = run_solver(nl_file, solver)
    with pytest.raises(SolMismatchError, match="3 variables and 1 constraints, but the .nl has 2 variables"):
        read_run_sol(run, n_vars=2, n_cons=1)


def test_unknown_solver_name(monkeypatch):
    monkeypatch.setenv("PATH", "")
    with pytest.raises(SolverNotFoundError, match=r"'knitro' not found on PATH.*MODELGEN_SOLVER_KNITRO"):
        find_solver("knitro")


def test_missing_default_solver_says_how_to_build_it(monkeypatch, tmp_path):
    monkeypatch.delenv("MODELGEN_SOLVER", raising=False)
    monkeypatch.delenv("MODELGEN_SOLVER_IPOPT", raising=False)
    monkeypatch.setenv("PATH", "")
    monkeypatch.setattr(runner, "BUNDLED_SOLVER", tmp_path / "solver_bin" / "bin" / "ipopt")
    with pytest.raises(SolverNotFoundError) as info:
        find_solver()
    assert "bash setup.sh" in str(info.value) and "bash solver_bin/setup.sh" in str(info.value)


def test_solver_by_path_name_and_environment(monkeypatch, tmp_path):
    solver = fake_solver(tmp_path, "pass\n", name="mysolver")
    assert find_solver(str(solver)) == solver.resolve()
    monkeypatch.setenv("MODELGEN_SOLVER_MY_SOLVER", str(solver))
    assert find_solver("my-solver") == solver.resolve()
    monkeypatch.setenv("MODELGEN_SOLVER", str(solver))
    assert find_solver() == solver.resolve()
    monkeypatch.setenv("PATH", str(tmp_path))
    assert find_solver("mysolver") == solver
    monkeypatch.setenv("MODELGEN_SOLVER", "mysolver")
    assert find_solver() == solver
    solver.chmod(0o644)
    with pytest.raises(SolverNotFoundError, match="is not an executable file"):
        find_solver(str(solver))
    with pytest.raises(SolverNotFoundError, match="does not exist"):
        find_solver(str(tmp_path / "nothing"))


def test_unwritable_run_folder(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    with pytest.raises(RunDirError, match="cannot write into the run folder"):
        solvers.check_writable(blocker)


def test_solver_that_cannot_start(tmp_path, nl_file):
    solver = tmp_path / "broken"
    solver.write_text("#!/nonexistent/interpreter\n")
    solver.chmod(0o755)
    with pytest.raises(SolverFailedError, match="cannot start solver"):
        run_solver(nl_file, solver)


@pytest.mark.parametrize("code, word", [(0, "solved"), (99, "solved"), (100, "solved_doubtful"), (200, "infeasible"),
                                        (301, "unbounded"), (400, "limit"), (402, "limit"), (502, "failure"),
                                        (-1, "error"), (600, "error"), (None, "error")])
def test_status_table(code, word):
    assert status_from_code(code).word == word


IPOPT_311_TAIL = """\
  12  1.7014017e+01 0.00e+00 1.00e-09  -9.0 2.00e-06    -  1.00e+00 1.00e+00h  1

Number of Iterations....: 12

Total CPU secs in IPOPT (w/o function evaluations)   =      0.012
Total CPU secs in NLP function evaluations           =      0.004

EXIT: Optimal Solution Found.
"""

IPOPT_314_TAIL = """\
Number of Iterations....: 8
Total seconds in IPOPT                               = 0.031

EXIT: Optimal Solution Found.
"""

IPOPT_STOPPED = """\
iter    objective    inf_pr   inf_du lg(mu)  ||d||  lg(rg) alpha_du alpha_pr  ls
   0  1.0000000e+00 1.00e+00 1.00e+00  -1.0 0.00e+00    -  0.00e+00 0.00e+00   0
   1r 2.0000000e+00 5.00e-01 3.00e+00  -1.0 1.00e+00    -  1.00e+00 1.00e+00f  1
"""


def test_parse_log_figures():
    assert parse_log(IPOPT_311_TAIL) == (12, pytest.approx(0.016))
    assert parse_log(IPOPT_314_TAIL) == (8, pytest.approx(0.031))
    assert parse_log(IPOPT_STOPPED) == (1, None)
    assert parse_log("MINOS 5.51: optimal solution found.\n5 iterations, objective 1") == (5, None)
    assert parse_log("no figures here") == (None, None)


def test_options_both_ways():
    assert option_args({"max_iter": 3, "tol": 0.1, "flag": False, "name": "ma27"}) == [
        "max_iter=3", "tol=0.1", "flag=no", "name=ma27"]
    assert option_args(["a=1"]) == ["a=1"]
    assert parse_options(["max_iter=3", " tol = 1e-8 "]) == {"max_iter": "3", "tol": "1e-8"}
    with pytest.raises(ModelgenError, match="must be written key=value"):
        parse_options(["max_iter"])


def shift_solver(tmp_path: Path) -> Path:
    """Answers with the .nl's initial point + 1 and its initial duals + 1: shows what the .nl carried."""
    return fake_solver(tmp_path, f"""
        sys.path.insert(0, {str(REPO)!r})
        import numpy as np
        from modelgen.nl.reader import read_nl
        from modelgen.sol import SolFile, write_sol
        p = read_nl(stub + ".nl")
        duals = np.zeros(p.n_cons)
        for i, v in p.duals0.items():
            duals[i] = v
        print("Number of Iterations....: 4")
        write_sol(stub + ".sol", SolFile("shift: done", [1, 1, 0], p.n_cons, p.n_cons, p.n_vars, p.n_vars,
                                         duals + 1, p.x0 + 1, 0, 0))
    """, name="shift")


def small_model() -> mg.Model:
    m = mg.Model("small")
    x = m.var("x", shape=(2, 2), init=[[1, 2], [3, 4]])
    y = m.var("y", init=10.0)
    m.minimize(mg.sum(x ** 2) + y)
    m.subject_to("rows", mg.sum(x, axis=1) >= 1)
    m.subject_to("link", y - x[0, 0] == 0)
    return m


def test_solve_maps_values_back_and_warm_starts_from_a_result(tmp_path):
    model, solver = small_model(), shift_solver(tmp_path)
    first = solvers.solve(model, solver=solver, stream=False)
    np.testing.assert_array_equal(first.value("x"), [[2, 3], [4, 5]])
    assert first.value(model.variables["y"]) == 11
    np.testing.assert_array_equal(first.dual("rows"), [1, 1])
    assert first.objective == pytest.approx(4 + 9 + 16 + 25 + 11)
    assert first.iterations == 4 and first.run_dir is None
    second = solvers.solve(model, solver=solver, warm_start=first, stream=False)
    np.testing.assert_array_equal(second.value("x"), [[3, 4], [5, 6]])
    np.testing.assert_array_equal(second.dual("rows"), [2, 2])
    assert second.dual("link") == 2
    np.testing.assert_array_equal(model.variables["x"].init, [[1, 2], [3, 4]])
    with pytest.raises(ModelgenError, match="no variable named 'z'"):
        second.value("z")


def test_solve_builds_and_times_a_model_given_as_a_function(tmp_path):
    result = solvers.solve(small_model, solver=shift_solver(tmp_path), stream=False)
    assert result.times["build"] > 0 and result.value("y") == 11


def test_warm_start_options_come_from_the_profile_and_never_override():
    ipopt, generic = solvers.PROFILES["ipopt"], solvers.PROFILES["generic"]
    previous = object()
    assert solvers.solver_arguments(ipopt, {"tol": 1e-9}, None, previous) == (
        ["tol=1e-09", "warm_start_init_point=yes", "mu_init=1e-09", "warm_start_bound_push=1e-10",
         "warm_start_mult_bound_push=1e-10", "bound_push=1e-10", "bound_frac=1e-10", "bound_relax_factor=0"], None)
    assert solvers.solver_arguments(ipopt, ["warm_start_init_point=no", "mu_init=0.1"], None, previous)[0][:3] == [
        "warm_start_init_point=no", "mu_init=0.1", "warm_start_bound_push=1e-10"]
    assert solvers.solver_arguments(generic, None, None, previous) == ([], None)


def test_wall_limit_goes_through_the_profile_and_the_hard_limit_follows():
    bundled, generic = solvers.PROFILES["bundled"], solvers.PROFILES["generic"]
    assert solvers.solver_arguments(bundled, None, 10.0, stop_grace=3.0) == (["max_wall_time=10.0"], 13.0)
    assert solvers.solver_arguments(bundled, {"max_wall_time": 3}, 10.0) == (["max_wall_time=3"], 10.0)
    assert solvers.solver_arguments(generic, None, 10.0) == ([], 10.0)


def test_the_default_profile_follows_the_solver_file_not_its_name(monkeypatch, tmp_path):
    driver = fake_solver(tmp_path, "", name="my-driver")
    named_ipopt = fake_solver(tmp_path, "", name="ipopt")
    monkeypatch.setattr(runner, "BUNDLED_SOLVER", driver)
    assert solvers.solver_profile(None, driver).name == "bundled"
    assert solvers.solver_profile(None, named_ipopt).name == "generic"
    assert solvers.solver_profile("ipopt", named_ipopt).name == "ipopt"
    with pytest.raises(ModelgenError, match="unknown solver profile 'knitro'"):
        solvers.solver_profile("knitro", named_ipopt)


def test_failed_solve_keeps_the_run_folder_and_the_log(tmp_path):
    solver = fake_solver(tmp_path, 'print("EXIT: Restoration Failed!")\n')
    with pytest.raises(SolverFailedError) as info:
        solvers.solve(small_model(), solver=solver, stream=False)
    folder = Path(str(info.value).split("The run's files are in ")[1].split(".\n")[0])
    assert sorted(p.name for p in folder.iterdir()) == ["small.col", "small.log", "small.nl", "small.row"]
    assert "Restoration Failed" in (folder / "small.log").read_text()


def test_solve_refuses_a_sol_of_another_problem(tmp_path):
    solver = fake_solver(tmp_path, f"open(stub + '.sol', 'w').write({sol_text(n_cons=3, n_vars=4)!r})\n")
    with pytest.raises(SolMismatchError, match="4 variables and 3 constraints, but the .nl has 5 variables"):
        solvers.solve(small_model(), solver=solver, stream=False)


def test_run_folder_that_cannot_be_made(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    with pytest.raises(RunDirError, match="cannot create the run folder"):
        solvers.solve(small_model(), solver=shift_solver(tmp_path), run_dir=blocker / "run", stream=False)


def test_full_disk_while_writing_the_nl(tmp_path, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(solvers, "write_nl", full)
    with pytest.raises(RunDirError, match="the disk is full"):
        solvers.solve(small_model(), solver=shift_solver(tmp_path), run_dir=tmp_path / "run", stream=False)


def test_solver_not_found_from_solve(monkeypatch):
    monkeypatch.setenv("PATH", "")
    with pytest.raises(SolverNotFoundError, match="not found on PATH"):
        solvers.solve(small_model(), solver="no-such-solver", stream=False)


def test_run_command_reports_a_failed_run_as_json_status_error(tmp_path, capsys):
    parser = argparse.ArgumentParser(prog="modelgen")
    run_cli.register(parser.add_subparsers(required=True))
    nlmap = mg.write_nl(small_model(), tmp_path / "prob")
    fake = fake_solver(tmp_path, 'print("no luck")\n')
    args = parser.parse_args(["run", str(nlmap.nl_path), "--solver", str(fake), "--json"])
    code = args.func(args)
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert code == 1 and summary["status"] == "error" and summary["error"] == "SolverFailedError"
    assert "no luck" in captured.err and "wrote no prob.sol" in summary["message"]

"""The .sol file (text and binary layout, AMPL's dual sign convention on problems whose multipliers are
known by hand, solve_result_num), the command line, options from the command line, the ipopt_options
environment variable and ipopt.opt, max_wall_time, wantsol and objno."""
from __future__ import annotations

import shutil

import pytest

import nlgen
from sb_common import CORPUS, FIXTURES, QUIET, read_sol, run, solve

TWO_OBJ = """g3 1 1 0\t# problem twoobj
 1 0 2 0 0
 0 2
 0 0
 0 1 0
 0 0 0 1
 0 0 0 0 0
 0 2
 0 0
 0 0 0 0 0
O0 0
o5
o1
v0
n1
n2
O1 0
o5
o1
v0
n3
n2
x1
0 0
b
3
G0 1
0 0
G1 1
0 0
"""


def write_spec(spec, tmp_path, binary=False):
    p = tmp_path / f"{spec.name}{'_b' if binary else ''}.nl"
    nlgen.write(spec, p, binary=binary)
    return p


@pytest.mark.parametrize("binary", [False, True], ids=["text", "binary"])
def test_duals_known_by_hand_min(driver, tmp_path, binary):
    # min x0^2 + x1^2 s.t. x0 + x1 >= 2, x0 - x1 = 0: x = (1, 1); the optimal value 2 (b/2)^2 grows by
    # 2 per unit of b, so AMPL's dual of the first row is +2 (Ipopt's own multiplier is -2).
    nl = write_spec(nlgen.hand_dual_spec(), tmp_path, binary)
    st, sol = solve(driver, nl, tmp_path, "tol=1e-12")
    assert sol.solve_result_num == 0 and sol.binary == binary
    assert sol.primals == pytest.approx([1.0, 1.0], abs=1e-6)
    assert sol.duals == pytest.approx([2.0, 0.0], abs=1e-6)
    assert st["objective"] == pytest.approx(2.0, abs=1e-6)   # Ipopt relaxes bounds by 1e-8


def test_duals_known_by_hand_max(driver, tmp_path):
    # max -(x0^2 + x1^2) s.t. x0 + x1 >= b: optimal value -b^2/2, derivative -b = -2 = AMPL's dual.
    nl = write_spec(nlgen.hand_dual_max_spec(), tmp_path)
    st, sol = solve(driver, nl, tmp_path, "tol=1e-12")
    assert sol.solve_result_num == 0
    assert sol.duals == pytest.approx([-2.0], abs=1e-6)
    assert st["objective"] == pytest.approx(-2.0, abs=1e-6)


def test_hs071_duals_are_ipopts_negated(driver, tmp_path):
    # Ipopt's hs071 example prints lambda = (-0.552294, 0.161469); AMPL's convention negates them.
    st, sol = solve(driver, FIXTURES / "hs071.nl", tmp_path, "tol=1e-10")
    assert sol.duals == pytest.approx([0.55229366, -0.16146857], abs=1e-6)


def test_text_sol_layout(driver, tmp_path):
    nl = tmp_path / "hs071.nl"
    shutil.copyfile(FIXTURES / "hs071.nl", nl)
    r = run(driver, nl, "-AMPL", *QUIET)
    assert r.returncode == 0
    lines = (tmp_path / "hs071.sol").read_text().splitlines()
    assert lines[0].startswith("Ipopt 3.11.9") and "Optimal Solution Found" in lines[0]
    assert lines[1] == "" and lines[2] == "Options"
    assert lines[3:7] == ["3", "1", "1", "0"]          # the header's g3 1 1 0
    assert lines[7:11] == ["2", "2", "4", "4"]         # constraints, duals, variables, primals
    assert lines[17] == "objno 0 0"
    # then the bound multipliers as AMPL's library writes real variable suffixes (kind 4; the name's
    # length counts its NUL; no table), one "index value" line per nonzero
    assert lines[18:20] == ["suffix 4 4 13 0 0", "ipopt_zL_out"]
    assert lines[24:26] == ["suffix 4 4 13 0 0", "ipopt_zU_out"]
    assert len(lines) == 11 + 2 + 4 + 1 + 2 * (2 + 4)


def test_binary_sol_for_binary_nl(driver, tmp_path):
    nl = tmp_path / "hs071_bin.nl"
    shutil.copyfile(FIXTURES / "hs071_bin.nl", nl)
    assert run(driver, nl, "-AMPL", *QUIET).returncode == 0
    sol = read_sol(tmp_path / "hs071_bin.sol")
    assert sol.binary and sol.solve_result_num == 0 and sol.objno == 0
    assert sol.options == [1, 1, 0] and sol.ncon == 2 and sol.nvar == 4
    text = tmp_path / "hs071.nl"
    shutil.copyfile(FIXTURES / "hs071.nl", text)
    run(driver, text, "-AMPL", *QUIET)
    assert sol.primals == pytest.approx(read_sol(tmp_path / "hs071.sol").primals, rel=1e-12)


def test_stub_without_suffix_and_o_flag(driver, tmp_path):
    shutil.copyfile(FIXTURES / "hs071.nl", tmp_path / "p.nl")
    assert run(driver, tmp_path / "p", "-AMPL", *QUIET).returncode == 0
    assert (tmp_path / "p.sol").exists()
    assert run(driver, tmp_path / "p", "-AMPL", "-o", str(tmp_path / "other.sol"), *QUIET).returncode == 0
    assert read_sol(tmp_path / "other.sol").solve_result_num == 0


def test_die_with_parent_solves_only_for_its_parent(driver, tmp_path):
    """``--die-with-parent=PID``: with the real parent the run is normal; with another process, or no
    process id, the driver refuses before solving and writes no .sol."""
    import os
    shutil.copyfile(FIXTURES / "hs071.nl", tmp_path / "p.nl")
    # run() starts the driver from this process, so this process is its parent
    assert run(driver, tmp_path / "p", "-AMPL", *QUIET, f"--die-with-parent={os.getpid()}").returncode == 0
    assert read_sol(tmp_path / "p.sol").solve_result_num == 0
    (tmp_path / "p.sol").unlink()
    for bad, message in (("1", "parent process 1 is gone"), ("x", "needs a process id")):
        r = run(driver, tmp_path / "p", "-AMPL", *QUIET, f"--die-with-parent={bad}")
        assert r.returncode == 1 and message in r.stderr, r.stderr
        assert not (tmp_path / "p.sol").exists()


def test_version_and_usage(driver):
    r = run(driver, "-v")
    assert r.returncode == 0 and "3.11.9" in r.stdout
    assert "mumps" in r.stdout and "ldlt" in r.stdout
    import subprocess
    r = subprocess.run([str(driver)], capture_output=True, text=True)
    assert r.returncode == 1 and "usage" in r.stderr


def test_without_ampl_flag_prints_summary(driver, tmp_path):
    shutil.copyfile(FIXTURES / "hs071.nl", tmp_path / "p.nl")
    r = run(driver, tmp_path / "p.nl", *QUIET)
    assert r.returncode == 0 and "solve_result_num 0" in r.stdout and "17.01401" in r.stdout
    r = run(driver, tmp_path / "p.nl", "-AMPL", *QUIET)
    assert "solve_result_num" not in r.stdout and "Optimal Solution Found" in r.stdout
    r = run(driver, tmp_path / "p.nl", "-AMPL", "wantsol=8", *QUIET)
    assert "Optimal" not in r.stdout
    r = run(driver, tmp_path / "p.nl", "-AMPL", "wantsol=6", *QUIET)
    assert "x[3] = " in r.stdout and "dual[1] = " in r.stdout


def test_iteration_log_and_print_level(driver, tmp_path):
    shutil.copyfile(FIXTURES / "hs071.nl", tmp_path / "p.nl")
    r = run(driver, tmp_path / "p.nl", "-AMPL", "sb=yes")
    assert "iter    objective" in r.stdout and "EXIT: Optimal Solution Found." in r.stdout
    r = run(driver, tmp_path / "p.nl", "-AMPL", "sb=yes", "print_level=0")
    assert "iter    objective" not in r.stdout


def test_options_sources(driver, tmp_path):
    shutil.copyfile(FIXTURES / "hs071.nl", tmp_path / "p.nl")
    sol = tmp_path / "p.sol"
    # command line
    assert run(driver, tmp_path / "p.nl", "-AMPL", *QUIET, "max_iter=1").returncode == 0
    assert read_sol(sol).solve_result_num == 400
    # environment, and "key value" pairs as AMPL allows
    r = run(driver, tmp_path / "p.nl", "-AMPL", env={"ipopt_options": "sb=yes print_level 0 max_iter=2"})
    assert r.returncode == 0 and read_sol(sol).solve_result_num == 400
    # the command line wins over the environment
    run(driver, tmp_path / "p.nl", "-AMPL", *QUIET, "max_iter=100", env={"ipopt_options": "max_iter=1"})
    assert read_sol(sol).solve_result_num == 0
    # ipopt.opt in the working directory
    (tmp_path / "ipopt.opt").write_text("max_iter 1\n")
    run(driver, "p.nl", "-AMPL", *QUIET, cwd=tmp_path)
    assert read_sol(sol).solve_result_num == 400
    (tmp_path / "ipopt.opt").unlink()
    # option_file_name names another file
    (tmp_path / "mine.opt").write_text("max_iter 1\n")
    run(driver, "p.nl", "-AMPL", *QUIET, "option_file_name=mine.opt", cwd=tmp_path)
    assert read_sol(sol).solve_result_num == 400
    # typed Ipopt options of every kind
    r = run(driver, tmp_path / "p.nl", "-AMPL", *QUIET, "tol=1e-9", "mu_strategy=adaptive",
            "linear_solver=mumps", "acceptable_iter=5", "hessian_approximation=limited-memory")
    assert r.returncode == 0 and read_sol(sol).solve_result_num == 0


def test_quoted_values_as_asl_reads_them(driver, tmp_path):
    """Pyomo sends string options quoted (linear_solver="mumps"); the quotes come off, in argv and in
    ipopt_options, where a quoted value may hold spaces."""
    shutil.copyfile(FIXTURES / "hs071.nl", tmp_path / "p.nl")
    sol = tmp_path / "p.sol"
    r = run(driver, tmp_path / "p.nl", "-AMPL", *QUIET, 'linear_solver="mumps"', "mu_strategy='adaptive'",
            'max_iter="1"')
    assert r.returncode == 0, r.stderr
    assert read_sol(sol).solve_result_num == 400
    (tmp_path / "my options.opt").write_text("max_iter 1\n")
    r = run(driver, "p.nl", "-AMPL", cwd=tmp_path,
            env={"ipopt_options": 'sb=yes print_level=0 option_file_name="my options.opt"'})
    assert r.returncode == 0, r.stderr
    assert read_sol(sol).solve_result_num == 400
    r = run(driver, tmp_path / "p.nl", "-AMPL", *QUIET, 'mu_strategy="bogus"')
    assert r.returncode == 1 and "'bogus'" in r.stderr


def test_invalid_option_in_options_file(driver, tmp_path):
    """As with Ipopt's own driver: Ipopt's OPTION_INVALID report, a non-zero exit and no .sol."""
    shutil.copyfile(FIXTURES / "hs071.nl", tmp_path / "p.nl")
    (tmp_path / "p.opt").write_text("bogus_option 5\n")
    r = run(driver, "p.nl", "-AMPL", 'option_file_name="p.opt"', cwd=tmp_path)
    assert r.returncode == 1
    assert "OPTION_INVALID" in r.stdout and 'Read Option: "bogus_option". It is not a valid option' in r.stdout
    assert not (tmp_path / "p.sol").exists()


def test_option_listing(driver):
    """-= lists every keyword, name first, and exits 0 (ASL's convention)."""
    r = run(driver, "-=")
    assert r.returncode == 0, r.stderr
    names = [line.split()[0] for line in r.stdout.splitlines() if line.strip()]
    assert len(names) == len(set(names)) > 200
    for name in ("wantsol", "max_wall_time", "ldlt_ordering", "linear_solver", "tol", "max_iter",
                 "nlp_scaling_method", "option_file_name"):
        assert name in names


@pytest.mark.parametrize("bad", ["no_such_option=1", "max_iter=abc", "tol=x", "mu_strategy=bogus",
                                 "wantsol=99", "max_wall_time=-1", "max_iter"])
def test_bad_options(driver, tmp_path, bad):
    shutil.copyfile(FIXTURES / "hs071.nl", tmp_path / "p.nl")
    r = run(driver, tmp_path / "p.nl", "-AMPL", *QUIET, bad)
    assert r.returncode == 1 and r.stderr.strip(), r.stderr
    assert not (tmp_path / "p.sol").exists()


def test_max_wall_time(driver, tmp_path):
    f = CORPUS / "binary" / "cresc132.nl"
    if not f.exists():
        pytest.skip("corpus not found")
    import time
    t0 = time.time()
    st, sol = solve(driver, f, tmp_path, "max_iter=100000", "max_wall_time=1.5")
    assert time.time() - t0 < 15
    assert sol.solve_result_num == 402 and "wall time" in sol.message


def test_objno(driver, tmp_path):
    nl = tmp_path / "two.nl"
    nl.write_text(TWO_OBJ)
    st, sol = solve(driver, nl, tmp_path)
    assert sol.primals == pytest.approx([1.0], abs=1e-6) and sol.objno == 0
    st, sol = solve(driver, nl, tmp_path, "objno=2")
    assert sol.primals == pytest.approx([3.0], abs=1e-6) and sol.objno == 1
    st, sol = solve(driver, nl, tmp_path, "objno=0")          # no objective: a feasibility problem
    assert sol.solve_result_num == 0
    r = run(driver, nl, "-AMPL", "objno=3")
    assert r.returncode == 1


def test_inconsistent_bounds_reported_infeasible(driver, tmp_path):
    spec = nlgen.hand_dual_spec()
    spec.lb = [2.0, -1e300]
    spec.ub = [1.0, 1e300]
    nl = write_spec(spec, tmp_path)
    st, sol = solve(driver, nl, tmp_path)
    assert sol.solve_result_num == 200 and "lower bound > upper bound" in sol.message


def test_suffixes_and_initial_duals_are_read(driver, tmp_path):
    spec = nlgen.coverage_spec()
    assert spec.suffix and spec.duals
    nl = write_spec(spec, tmp_path)
    st, sol = solve(driver, nl, tmp_path, "warm_start_init_point=yes")
    assert sol.solve_result_num == 0
    st2, sol2 = solve(driver, nl, tmp_path)
    assert st["objective"] == pytest.approx(st2["objective"], rel=1e-7)

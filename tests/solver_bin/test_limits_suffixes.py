"""Bound multipliers out of and into the driver, and how it stops on SIGINT/SIGTERM and max_wall_time.

* ipopt_zL_out / ipopt_zU_out are the final z_L, z_U that Ipopt itself prints (print_level=8), with the
  signs of Ipopt's AMPL driver: minimising zL_out = z_L >= 0 and zU_out = -z_U <= 0, maximising both
  negated; in text and binary .sol files, read by this folder's reader and by modelgen.sol.
* Fed back as ipopt_zL_in / ipopt_zU_in (S segments) with warm_start_init_point=yes they are Ipopt's
  first z_L, z_U again, and the warm start needs far fewer iterations than one without them.
* A signal during the iterations, the read of a large .nl, the evaluator's set-up or a long first
  factorization (the last three never call back into the driver), and max_wall_time during the read and
  the set-up, each leave a .sol with 403 / 402 and a finite point soon after.
"""
from __future__ import annotations

import json
import math
import re
import shutil
import signal
import time

import pytest

import nlgen
from sb_common import FIXTURES, QUIET, SLOW_SOLVE, read_sol, run, signal_after

ZL, ZU = "ipopt_zL_out", "ipopt_zU_out"
REAL_VAR_SUFFIX = 4
# a warm start that keeps what it is given: no push away from the bounds or from zero, mu already small
WARM = ("warm_start_init_point=yes", "warm_start_bound_push=1e-9", "warm_start_mult_bound_push=1e-20", "mu_init=1e-9")
LARGE_N = 1_000_000   # write_sum_of_squares: reading and set-up take about 2 s together
DENSE_N = 3000        # write_dense_square: set-up and each factorization take seconds


def hs071_file(tmp_path, maximize: bool, binary: bool):
    """hs071 (the fixture written by modelgen) or its maximisation form (written by nlgen)."""
    if not maximize:
        src = FIXTURES / ("hs071_bin.nl" if binary else "hs071.nl")
        return shutil.copyfile(src, tmp_path / src.name)
    nl = tmp_path / f"hs071max{'_bin' if binary else ''}.nl"
    nlgen.write(nlgen.hs071_max_spec(), nl, binary=binary)
    return nl


def printed_vector(log: str, name: str, first: bool = False) -> list[float]:
    """A vector Ipopt prints at print_level >= 8: 'DenseVector "name" with k elements:', then k lines
    'name[    i]= value' or one 'Homogeneous vector' line; the last one printed, or the first."""
    heads = list(re.finditer(rf'^DenseVector "{re.escape(name)}" with (\d+) elements:\n', log, re.M))
    assert heads, f"Ipopt printed no vector {name!r}"
    head = heads[0] if first else heads[-1]
    k = int(head.group(1))
    lines = log[head.end():].splitlines()
    if lines[0].startswith("Homogeneous vector"):
        return [float(lines[0].split()[-1])] * k
    values = []
    for line in lines[:k]:
        label, value = line.split("]=")
        assert label.startswith(name + "["), line
        values.append(float(value))
    return values


def solve_printing_z(driver, nl, *opts) -> tuple[list[float], list[float], str]:
    """Solves with print_level=8, which prints 'final z_L unscaled' and 'final z_U unscaled' (one entry per
    variable with that bound: here every variable has both, so the order is the variables' order)."""
    r = run(driver, nl, "-AMPL", "sb=yes", "print_level=8", *opts)
    assert r.returncode == 0, r.stderr
    return printed_vector(r.stdout, "final z_L unscaled"), printed_vector(r.stdout, "final z_U unscaled"), r.stdout


@pytest.mark.parametrize("maximize", [False, True], ids=["min", "max"])
@pytest.mark.parametrize("binary", [False, True], ids=["text", "binary"])
def test_bound_multipliers_out_are_ipopts_with_ampl_signs(driver, tmp_path, maximize, binary):
    nl = hs071_file(tmp_path, maximize, binary)
    z_L, z_U, _ = solve_printing_z(driver, nl)
    assert len(z_L) == len(z_U) == 4
    sol = read_sol(nl.with_suffix(".sol"))
    assert sol.solve_result_num == 0 and sol.binary == binary
    assert sol.suffixes[ZL][0] == sol.suffixes[ZU][0] == REAL_VAR_SUFFIX
    sign = -1.0 if maximize else 1.0
    zl, zu = sol.suffix_values(ZL, 4), sol.suffix_values(ZU, 4)
    assert zl == pytest.approx([sign * z for z in z_L], abs=1e-8)
    assert zu == pytest.approx([-sign * z for z in z_U], abs=1e-8)
    assert all(sign * v > 0 for v in zl) and all(sign * v < 0 for v in zu)
    # x0 sits at its lower bound with reduced cost 1.0878712; the sense of the objective gives its sign
    assert sol.primals[0] == pytest.approx(1.0, abs=1e-7)
    assert zl[0] == pytest.approx(sign * 1.0878712, abs=1e-6)


@pytest.mark.parametrize("binary", [False, True], ids=["text", "binary"])
def test_modelgen_reads_the_bound_multipliers(driver, tmp_path, binary):
    from modelgen.sol import read_sol as modelgen_read_sol
    nl = hs071_file(tmp_path, False, binary)
    assert run(driver, nl, "-AMPL", *QUIET).returncode == 0
    ours, theirs = read_sol(nl.with_suffix(".sol")), modelgen_read_sol(nl.with_suffix(".sol"))
    for name in (ZL, ZU):
        suffix = theirs.suffix(name, "var")
        assert suffix is not None and suffix.real
        assert suffix.dense(4).tolist() == ours.suffix_values(name, 4)
    assert theirs.solve_result_num == 0


def write_warm_nl(nl, sol, dst, with_z: bool):
    """The text .nl plus the .sol's primals and duals (x and d segments, which override the file's own) and,
    with_z, its bound multipliers as ipopt_zL_in / ipopt_zU_in (S segments: S<kind> <n> <name>)."""
    text = nl.read_text()
    text += f"x{sol.nvar}\n" + "".join(f"{i} {v!r}\n" for i, v in enumerate(sol.primals))
    text += f"d{sol.ncon}\n" + "".join(f"{i} {v!r}\n" for i, v in enumerate(sol.duals))
    if with_z:
        for out, name in ((ZL, "ipopt_zL_in"), (ZU, "ipopt_zU_in")):
            kind, values = sol.suffixes[out]
            text += f"S{kind} {len(values)} {name}\n" + "".join(f"{i} {v!r}\n" for i, v in sorted(values.items()))
    dst.write_text(text)


@pytest.mark.parametrize("maximize", [False, True], ids=["min", "max"])
def test_bound_multipliers_in_give_ipopt_its_own_z_back(driver, tmp_path, maximize):
    nl = hs071_file(tmp_path, maximize, False)
    z_L, z_U, _ = solve_printing_z(driver, nl)
    sol = read_sol(nl.with_suffix(".sol"))
    iterations = {}
    for with_z in (False, True):
        warm = tmp_path / f"warm{int(with_z)}.nl"
        write_warm_nl(nl, sol, warm, with_z)
        stats = tmp_path / f"warm{int(with_z)}.json"
        r = run(driver, warm, "-AMPL", "sb=yes", "print_level=8", *WARM, f"--stats={stats}")
        assert r.returncode == 0 and read_sol(warm.with_suffix(".sol")).solve_result_num == 0
        iterations[with_z] = json.loads(stats.read_text())["iterations"]
        first_z_L = printed_vector(r.stdout, "curr_z_L", first=True)
        first_z_U = printed_vector(r.stdout, "curr_z_U", first=True)
        if with_z:   # undoing the .sol's signs gives Ipopt exactly the multipliers it ended with
            assert first_z_L == pytest.approx(z_L, rel=1e-12)
            assert first_z_U == pytest.approx(z_U, rel=1e-12)
        else:        # without the suffixes z starts at 0, pushed to warm_start_mult_bound_push
            assert max(first_z_L + first_z_U) <= 1e-20
    assert iterations[True] <= 1 and iterations[False] >= iterations[True] + 3, iterations


@pytest.fixture(scope="module")
def slow_files(tmp_path_factory):
    """A large text .nl whose read is slow and a small one whose set-up and factorizations are slow."""
    d = tmp_path_factory.mktemp("slow")
    nlgen.write_sum_of_squares(d / "large.nl", LARGE_N)
    nlgen.write_dense_square(d / "dense.nl", DENSE_N)
    return {"large": (d / "large.nl", LARGE_N), "dense": (d / "dense.nl", DENSE_N)}


def check_stopped_sol(path, code: int, words: str, n: int):
    sol = read_sol(path)
    assert sol.solve_result_num == code and words in sol.message, sol.message
    assert len(sol.primals) == n and all(math.isfinite(v) for v in sol.primals)
    assert all(math.isfinite(v) for v in sol.duals)
    assert not path.with_name(path.name + ".tmp").exists()
    return sol


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_signal_during_the_iterations(driver, tmp_path, sig):
    """Ipopt stops in intermediate_callback and the .sol holds its current iterate and multipliers."""
    nl = hs071_file(tmp_path, False, False)
    after, out, err, status = signal_after([str(driver), str(nl), "-AMPL", *QUIET, *SLOW_SOLVE], 1.0, sig)
    assert status == 0, err
    assert after < 2.0
    sol = check_stopped_sol(nl.with_suffix(".sol"), 403, f"Stopped by the user ({sig.name})", 4)
    assert ZL in sol.suffixes and ZU in sol.suffixes
    assert any(d != 0 for d in sol.duals)


# Iteration 0's line comes before the first factorization (the dense file has no constraints, so no
# factorization computes initial multipliers); here the first step's factorizations took 1.7 s.
ITERATION_0 = r"^\s*0\s"


@pytest.mark.parametrize("phase,delay,sig,after_line", [
    ("large", 0.3, signal.SIGTERM, None),          # reading the .nl
    ("dense", 0.5, signal.SIGINT, None),           # the evaluator's set-up
    ("dense", 0.3, signal.SIGTERM, ITERATION_0),   # inside the first factorization
], ids=["reading", "set-up", "factorization"])
def test_signal_in_a_phase_that_never_calls_back(driver, tmp_path, slow_files, phase, delay, sig, after_line):
    """The watchdog writes the .sol itself (x0, or zeros before the x segment is read) about a second
    after the signal, unless the main thread reaches a checkpoint first."""
    nl, n = slow_files[phase]
    solpath = tmp_path / "out.sol"
    printing = QUIET if after_line is None else ("sb=yes", "print_level=5")   # the iteration lines
    after, out, err, status = signal_after([str(driver), str(nl), "-AMPL", "-o", str(solpath), *printing], delay, sig,
                                           after_line=after_line)
    assert status == 0, err
    assert after < 2.0
    check_stopped_sol(solpath, 403, f"Stopped by the user ({sig.name})", n)


@pytest.mark.parametrize("phase", ["large", "dense"], ids=["reading", "set-up"])
def test_max_wall_time_counts_reading_and_set_up(driver, tmp_path, slow_files, phase):
    nl, n = slow_files[phase]
    r = run(driver, nl, "--eval-only")
    assert r.returncode == 0, r.stderr
    before_solve = json.loads(r.stdout)
    before = before_solve["t_read"] + before_solve["t_setup"]
    assert before > 0.4   # long enough for a limit inside it to be measured
    limit = before / 2   # the limit passes before Ipopt starts, however fast the machine
    solpath = tmp_path / "out.sol"
    t0 = time.monotonic()
    r = run(driver, nl, "-AMPL", "-o", str(solpath), *QUIET, f"max_wall_time={limit:.3f}")
    assert r.returncode == 0, r.stderr
    assert time.monotonic() - t0 < limit + 2.0
    check_stopped_sol(solpath, 402, "Maximum wall time exceeded", n)

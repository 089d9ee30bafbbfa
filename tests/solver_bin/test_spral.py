"""linear_solver=spral: SPRAL SSIDS behind Ipopt's MA27 interface (solver_bin/src/spral_abi.cpp), on
the classic problems and a trajectory file, its summary line, its options and its errors."""
from __future__ import annotations

import re
import shutil

import pytest

from problems import PROBLEMS
from sb_common import FIXTURES, SOLVER_DIR, run, solve

SUMMARY = re.compile(r"^spral summary: factorizations=(\d+) singular=(\d+) orders=(\d+) .* factor_entries=(\d+) "
                     r"factor_flops=\S+ total_flops=\S+ ordering=(amd|metis|matching) kernel=ssids$", re.M)


@pytest.fixture(scope="module")
def spral(driver):
    library = SOLVER_DIR / "lib" / "libspral.so"
    if not library.exists():
        pytest.fail(f"{library} missing: bash setup.sh links it from the cmeel-spral wheel (bench extras)")
    return driver


@pytest.mark.parametrize("prob", PROBLEMS, ids=lambda p: p.name)
def test_classic_optimum_with_spral(spral, tmp_path, prob):
    st, sol = solve(spral, FIXTURES / f"{prob.name}.nl", tmp_path, "tol=1e-10", "linear_solver=spral")
    assert sol.solve_result_num == 0, sol.message
    assert st["objective"] == pytest.approx(prob.f_star, rel=prob.rtol, abs=1e-6)
    assert st["spral_factorizations"] >= st["iterations"] and st["spral_solves"] >= st["iterations"]


@pytest.mark.parametrize("ordering", ["amd", "metis", "matching"])
def test_spral_is_announced_and_summarized(spral, tmp_path, ordering):
    nl = tmp_path / "hs071.nl"
    shutil.copyfile(FIXTURES / "hs071.nl", nl)
    r = run(spral, nl, "-AMPL", "linear_solver=spral", f"spral_ordering={ordering}", "spral_threads=2")
    assert r.returncode == 0, r.stderr
    assert "running with linear solver spral." in r.stdout and "ma27" not in r.stdout
    assert "EXIT: Optimal Solution Found." in r.stdout
    found = SUMMARY.findall(r.stdout)
    assert len(found) == 1 and found[0][4] == ordering
    factorizations, singular, orders, entries, _ = found[0]
    assert int(factorizations) >= 1 and int(orders) == 1 and int(entries) > 0


def test_spral_dumps_what_it_factorizes(spral, tmp_path):
    nl = tmp_path / "hs071.nl"
    shutil.copyfile(FIXTURES / "hs071.nl", nl)
    r = run(spral, nl, "linear_solver=spral", f"kkt_dump={tmp_path / 'k'}", "kkt_dump_at=2", "sb=yes")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "k-2.kkt").read_bytes()[:8] == b"KKTLT01\n"


@pytest.mark.parametrize("words, message", [
    (["linear_solver=spral", "spral_library=/nonexistent/libspral.so"], "linear_solver=spral: cannot open /nonexistent/libspral.so"),
    (["linear_solver=spral", "spral_ordering=scotch"], "spral_ordering must be amd, metis or matching"),
    (["linear_solver=spral", "spral_threads=0"], "spral_threads must be a positive integer"),
])
def test_bad_spral_options_stop_before_solving(spral, tmp_path, words, message):
    nl = tmp_path / "hs071.nl"
    shutil.copyfile(FIXTURES / "hs071.nl", nl)
    r = run(spral, nl, *words)
    assert r.returncode == 1
    assert message in r.stderr
    assert not nl.with_suffix(".sol").exists()

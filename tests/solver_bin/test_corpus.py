"""The AMPL-written corpus (../shared/nl-corpus): every file is read and evaluated at its starting point
(compared with the manifest's f(x0), g(x0)), and solved where the manifest's reference solve succeeds.
Where Debian's Ipopt 3.11.9 ends elsewhere than the reference (CasADi's Ipopt 3.14.19), the file is named
below with the reason."""
from __future__ import annotations

import json
import pytest

from sb_common import CORPUS, corpus_path, eval_at_x0, run, solve

MANIFEST = json.loads((CORPUS / "MANIFEST.json").read_text()) if CORPUS.is_dir() else {"files": []}
ENTRIES = [e for e in MANIFEST["files"] if e.get("dir") != "extra"]
IDS = [f"{e.get('dir', '.')}/{e['name']}".replace("./", "") for e in ENTRIES]

# Files where 3.11.9 (this driver) and the 3.14.19 reference end at different points, with the reason.
# Each maps to (reason, relative tolerance used for that file instead of 1e-6).
DIFFERENT_END = {
    "binary/kissing.nl": ("another local minimum: 3.11.9 stops at 0.844409 after 378 iterations, 3.14.19 "
                          "at 0.846617 after 721 (both Solve_Succeeded; kissing-number problems have many)", 5e-3),
    "binary/expfitc.nl": ("3.11.9 stops at 0.0233033, 3.14.19 at 0.0233046 (relative gap 5.6e-5); the SIF "
                          "optimum is 0.023303, i.e. 3.11.9 is the closer one", 1e-4),
    "elec100.nl": ("100 electrons on a sphere: many local minima within 1e-5 of each other; which one 3.11.9 "
                   "reaches depends on last-bit rounding of the derivatives (4448.3506 = the reference, and "
                   "4448.4104 were both seen)", 3e-5),
    "binary/manne.nl": ("1,094 free variables and neighbouring local optima: with MUMPS, 3.11.9 ends at "
                        "-0.9741869 after 1,127 iterations under OpenBLAS's Haswell and Zen kernels and at "
                        "-0.9741681 under its Sandybridge kernel (OPENBLAS_CORETYPE), ldlt at -0.9741251; "
                        "the reference at -0.9741453 (relative gaps up to 4.3e-5)", 5e-5),
}
# Reference solves that do not succeed: the driver must not claim success either, except where named here.
REF_FAILS_BUT = {
    "modele_opti.nl": ("ill-conditioned robustness case (tan near its pole; dual infeasibility ~7e8 at the "
                       "end): 3.14.19 stops with Error_In_Step_Computation, 3.11.9 ends either 'Solved To "
                       "Acceptable Level' (1) or with 501/502, depending on last-bit rounding; never 0", {1}),
    "polak3.nl": ("3.14.19 runs into max_iter after exp overflows to inf; the driver reports a non-finite "
                  "constraint value as an evaluation error, Ipopt backtracks and reaches 5.9330033, the "
                  "stated optimum 5.93300252 (checked below)", {0}),
}
# Reference solves that succeed, where MUMPS's path turns on last-bit rounding of the system BLAS
# (Debian's reference BLAS, or OpenBLAS, which solver_bin/setup.sh installs and Debian then makes the
# system's libblas.so.3): the other ends allowed there, and the reason.  They must solve with ldlt.
BLAS_DEPENDENT = {
    "ex2_1_8.nl": ("with the reference BLAS MUMPS solves it (59 iterations, 15638.99989); with OpenBLAS its "
                   "restoration phase fails at iteration 44; ldlt solves it in 29 iterations (tested below)", {501}),
    "cresc4.nl": ("under OpenBLAS's Sandybridge kernel MUMPS solves it (104 iterations, 0.8718976); under its "
                  "Haswell and Zen kernels (OPENBLAS_CORETYPE; an AMD EPYC picks Zen) it converges to a point "
                  "of local infeasibility after 79 (200); ldlt solves it in 87 iterations (tested below)", {200}),
}
WALL = {"binary/cresc132.nl": 20}


@pytest.mark.parametrize("entry", ENTRIES, ids=IDS)
def test_corpus_eval_matches_manifest(driver, entry):
    d = eval_at_x0(driver, corpus_path(entry))
    assert d["n"] == entry["n_vars"] and d["m"] == entry["n_cons"]
    ref_f = entry["casadi"].get("f_x0")
    if entry["name"] == "bigbank.nl" and entry.get("dir") == "binary":
        ref_f = entry["independent_eval"]["f_x0"]   # CasADi misreads its 'l' constants (see the README)
    if ref_f is not None:
        assert d["f"] == pytest.approx(ref_f, rel=1e-10, abs=1e-12)
    ref_g = entry["casadi"].get("g_x0")
    if ref_g:
        assert d["g"] == pytest.approx(ref_g, rel=1e-10, abs=1e-12)


def test_corpus_extra_nonsmooth_refused(driver, tmp_path):
    f = CORPUS / "extra" / "small14.ampl.nl"
    if not f.exists():
        pytest.skip("corpus not found")
    r = run(driver, f, "-AMPL")
    assert r.returncode == 2
    assert "small14.ampl.nl" in r.stderr and "line" in r.stderr and "not supported" in r.stderr
    assert not (CORPUS / "extra" / "small14.ampl.sol").exists()


@pytest.mark.parametrize("entry", ENTRIES, ids=IDS)
def test_corpus_solve(driver, entry, tmp_path):
    key = f"{entry.get('dir', '.')}/{entry['name']}".replace("./", "")
    ref = entry["casadi"]["ipopt"]
    wall = WALL.get(key, 60)
    st, sol = solve(driver, corpus_path(entry), tmp_path, "max_iter=3000", f"max_wall_time={wall}")
    assert sol.nvar == entry["n_vars"] and len(sol.primals) == entry["n_vars"]
    assert sol.ncon == entry["n_cons"] and len(sol.duals) == entry["n_cons"]
    assert sol.binary == (entry.get("format") == "binary")
    if not ref["success"]:
        reason, allowed = REF_FAILS_BUT.get(key, ("", set()))
        assert sol.solve_result_num >= 200 or sol.solve_result_num in allowed, \
            f"reference ended with {ref['status']}, driver claims success {reason}"
        if sol.solve_result_num == 0 and entry.get("known_optimum"):
            assert st["objective"] == pytest.approx(entry["known_optimum"]["value"], rel=1e-6), reason
        return
    if sol.solve_result_num in BLAS_DEPENDENT.get(key, ("", set()))[1]:
        return
    assert sol.solve_result_num < 100, f"{key}: {sol.message}"
    reason, rtol = DIFFERENT_END.get(key, ("", 1e-6))
    assert st["objective"] == pytest.approx(ref["objective"], rel=rtol, abs=1e-7), f"{key} {reason}"


@pytest.mark.parametrize("name", sorted(BLAS_DEPENDENT))
def test_blas_dependent_file_solves_with_ldlt(driver, name, tmp_path):
    entries = [e for e in ENTRIES if e["name"] == name and e.get("dir", ".") == "."]
    if not entries:
        pytest.skip("corpus not found")
    entry = entries[0]
    st, sol = solve(driver, corpus_path(entry), tmp_path, "max_iter=3000", "linear_solver=ldlt")
    assert sol.solve_result_num == 0, sol.message
    assert st["objective"] == pytest.approx(entry["casadi"]["ipopt"]["objective"], rel=1e-6)

"""Ipopt's own derivative checker (derivative_test=second-order) on our generated models, on problems
with every supported operator (nlgen.coverage_spec) and on AMPL-written corpus files: no errors.

The checker compares the driver's exact gradient, Jacobian and Hessian with finite differences at the
starting point (after Ipopt has pushed it inside the bounds)."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import nlgen
from sb_common import CORPUS, FIXTURES, run
from problems import PROBLEMS

CHECK = ("derivative_test=second-order", "derivative_test_print_all=no", "max_iter=0", "sb=yes",
         "print_level=5")

# Corpus files checked (V segments of every kind, all opcodes that occur in the corpus, both formats).
# Not here: files on which the checker's one-sided differences (step 1e-8) drown in rounding because the
# functions are large (lakes ~1e12, qpcboei*, 3pk, chebyqad, coshfun, dittert, steenbrb, avion2, mancino;
# e.g. lakes reports grad_f[31] = -473.36 ~ 0: f changes by 5e-6, below one ulp of f), and files where
# the 3.11.9 second-order checker is too slow (it is quadratic in n: elec100 > 100 s, kissing 27 s).
# All of those are checked exactly against CasADi's AD in test_casadi.py instead; bin/nlcheck --fd (central
# differences) agrees too.
CORPUS_FILES = ["hs071.nl", "hs114.nl", "hs085.nl", "hs070.nl", "hs091.nl", "s365mod.nl", "weeds.nl",
                "aircrftb.nl", "minsurf.nl", "hs107.nl", "ex6.nl", "modele_opti.nl", "robot.nl", "cresc4.nl",
                "bearing.nl", "s332.nl", "yfit.nl", "hs099.nl", "hs087.nl", "hs109.nl", "hs110.nl", "polak1.nl",
                "makela3.nl", "dnieper.nl", "avgasb.nl", "camshape100.nl", "binary/oet2.nl", "binary/expfitc.nl",
                "binary/ksip.nl"]


def check(driver, nl, tmp_path):
    # run on a copy: the driver writes a .sol beside its input, and the corpus and fixtures stay clean
    local = tmp_path / Path(nl).name
    if Path(nl).resolve() != local.resolve():
        shutil.copyfile(nl, local)
    r = run(driver, local, *CHECK, timeout=120)
    out = r.stdout
    assert "Starting derivative checker for second derivatives" in out, out[-2000:]
    assert "No errors detected by derivative checker." in out, "\n".join(
        ln for ln in out.splitlines() if ln.lstrip().startswith("*") or "error" in ln.lower())[:3000]


@pytest.mark.parametrize("prob", PROBLEMS, ids=[p.name for p in PROBLEMS])
def test_checker_on_generated_models(driver, tmp_path, prob):
    check(driver, FIXTURES / f"{prob.name}.nl", tmp_path)


@pytest.mark.parametrize("binary", [False, True], ids=["text", "binary"])
@pytest.mark.parametrize("maximize", [False, True], ids=["min", "max"])
def test_checker_on_every_operator(driver, tmp_path, binary, maximize):
    spec = nlgen.coverage_spec(maximize)
    nl = tmp_path / "cover.nl"
    nlgen.write(spec, nl, binary=binary)
    check(driver, nl, tmp_path)


@pytest.mark.parametrize("name", CORPUS_FILES)
def test_checker_on_corpus(driver, tmp_path, name):
    f = CORPUS / name
    if not f.exists():
        pytest.skip("corpus not found")
    check(driver, f, tmp_path)


def test_every_operator_values(driver, tmp_path):
    """f(x0) and g(x0) of the coverage problem against a plain-Python evaluation (independent of C++)."""
    from sb_common import eval_at_x0
    for maximize in (False, True):
        spec = nlgen.coverage_spec(maximize)
        x = [spec.x0.get(j, 0.0) for j in range(spec.n)]
        f_ref, g_ref = nlgen.evaluate(spec, x)
        for binary in (False, True):
            nl = tmp_path / f"cov{int(maximize)}{int(binary)}.nl"
            nlgen.write(spec, nl, binary=binary)
            d = eval_at_x0(driver, nl)
            assert d["f"] == pytest.approx(f_ref, rel=1e-13)
            assert d["g"] == pytest.approx(g_ref, rel=1e-13)


def test_hessian_leaves_out_structural_zeros(driver, tmp_path):
    """(x0 + x1)·x2 joins x2 with x0 and with x1 only; x0/x1 adds (x1,x0) and (x1,x1); (0·x0 + x2)²
    adds (x2,x2) alone; x1·x1·3 adds nothing new: 5 of the 6 lower-triangle entries, where a dense
    block per term declares all 6. The derivative checker then confirms no entry is missing."""
    spec = nlgen.NLSpec(
        name="zeros", n=3, lb=[0.5] * 3, ub=[2.0] * 3, x0={0: 1.0, 1: 1.5, 2: 1.2},
        cons=[nlgen.Row(nlgen.parse("o2 o0 v0 v1 v2"), lo=0.0),
              nlgen.Row(nlgen.parse("o3 v0 v1"), hi=4.0),
              nlgen.Row(nlgen.parse("o5 o0 o2 n0 v0 v2 n2"), hi=9.0),
              nlgen.Row(nlgen.parse("o2 o2 v1 v1 n3"), hi=20.0)],
        obj=nlgen.Row([], lin={0: 1.0, 1: 1.0, 2: 1.0}))
    nl = tmp_path / "zeros.nl"
    nlgen.write(spec, nl)
    r = run(driver, nl, "max_iter=0", "sb=yes")
    assert "Number of nonzeros in Lagrangian Hessian.............:        5" in r.stdout, r.stdout[-1500:]
    check(driver, nl, tmp_path)
    # ldlt keeps each term's dense block (its static pivot order pairs zero diagonals within them)
    r = run(driver, nl, "max_iter=0", "sb=yes", "linear_solver=ldlt")
    assert "Number of nonzeros in Lagrangian Hessian.............:        6" in r.stdout, r.stdout[-1500:]

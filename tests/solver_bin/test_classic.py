"""Classic problems with known optima (problems.py), written as .nl by modelgen's writer: the stored
fixtures (text and binary) are solved to the literature optimum, and a fresh write of the same models
agrees with the stored files."""
from __future__ import annotations

import pytest

from sb_common import FIXTURES, eval_at_x0, solve
from problems import PROBLEMS

CASES = [(p, fmt) for p in PROBLEMS for fmt in ("text", "binary")]


def fixture_path(name: str, fmt: str):
    return FIXTURES / (f"{name}.nl" if fmt == "text" else f"{name}_bin.nl")


@pytest.mark.parametrize("prob,fmt", CASES, ids=[f"{p.name}-{f}" for p, f in CASES])
def test_classic_optimum(driver, tmp_path, prob, fmt):
    nl = fixture_path(prob.name, fmt)
    assert nl.read_bytes()[:1] == (b"g" if fmt == "text" else b"b")
    st, sol = solve(driver, nl, tmp_path, "tol=1e-10")
    assert sol.solve_result_num == 0, sol.message
    assert sol.binary == (fmt == "binary")
    assert st["objective"] == pytest.approx(prob.f_star, rel=prob.rtol, abs=1e-6)
    if prob.x_star is not None:
        # .sol primals are in .nl column order; modelgen may permute columns, so map them back
        assert _model_order(prob, sol.primals, tmp_path) == pytest.approx(prob.x_star, abs=2e-5)


def _model_order(prob, primals, tmp_path):
    import numpy as np
    import modelgen as mg
    nlmap = mg.write_nl(prob.build(), tmp_path / "perm", names=False)
    x = np.empty(len(primals))
    x[np.asarray(nlmap.var_perm)] = primals
    return list(x)


def test_at_least_15_classic_problems():
    assert len(PROBLEMS) >= 15


def test_fixtures_match_a_fresh_write(driver, tmp_path):
    """Regenerate every fixture into tmp_path and compare it with the stored one: same header counts and
    the same values at the starting point (byte equality is not required: the writer may change layout)."""
    from make_fixtures import write_all
    fresh = write_all(tmp_path)
    assert len(fresh) == 2 * len(PROBLEMS)
    for f in fresh:
        stored = FIXTURES / f.name
        assert stored.exists(), f"fixture {f.name} missing: run python tests/solver_bin/make_fixtures.py"
        a, b = eval_at_x0(driver, f), eval_at_x0(driver, stored)
        for k in ("n", "m", "nobj", "nnz_jac", "nnz_hess"):
            assert a[k] == b[k], (f.name, k)
        assert a["f"] == pytest.approx(b["f"], rel=1e-14, abs=1e-14)
        assert a["g"] == pytest.approx(b["g"], rel=1e-14, abs=1e-14)

"""Write -> read back -> same counts, bounds, ordering and values, for text and binary, with and without comments."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

import modelgen as mg
from modelgen.model.evaluate import constraint_values, objective_values
from modelgen.nl.evaluate import postfix
from nl_test_models import KNOWN_OPTIMA, every_function

MODELS = {name: (lambda f=f: f()[0]) for name, f in KNOWN_OPTIMA.items()} | {"every_function": every_function}
VARIANTS = list(itertools.product([False, True], [False, True]))


def _nonlinear_vars(expr) -> set[int]:
    return {t[1] for t in postfix(expr) if t[0] == "v"}


def _random_point(model: mg.Model, rng: np.random.Generator) -> np.ndarray:
    lb, ub, _ = model.flat_bounds()
    lo, hi = np.where(np.isfinite(lb), lb, -2.0), np.where(np.isfinite(ub), ub, 2.0)
    return lo + (hi - lo) * rng.random(model.n_vars)


@pytest.mark.parametrize("name", sorted(MODELS))
@pytest.mark.parametrize("binary,comments", VARIANTS)
def test_round_trip(tmp_path, name, binary, comments):
    model = MODELS[name]()
    nlmap = mg.write_nl(model, tmp_path / name, binary=binary, comments=comments)
    p = mg.read_nl(nlmap.nl_path)
    assert p.binary == binary
    assert (p.n_vars, p.n_cons, p.n_objs) == (model.n_vars, model.n_cons, len(model.objectives))
    lb, ub, init = model.flat_bounds()
    np.testing.assert_array_equal(p.var_lb, lb[nlmap.var_perm])
    np.testing.assert_array_equal(p.var_ub, ub[nlmap.var_perm])
    np.testing.assert_array_equal(p.x0, init[nlmap.var_perm])
    con_lo = np.concatenate([f.lo for f in model.constraints.values()])
    con_hi = np.concatenate([f.hi for f in model.constraints.values()])
    np.testing.assert_array_equal(p.con_lb, con_lo[nlmap.con_perm])
    np.testing.assert_array_equal(p.con_ub, con_hi[nlmap.con_perm])
    assert list(p.obj_sense) == [o.sense for o in model.objectives]
    rng = np.random.default_rng(7)
    for _ in range(3):
        x = _random_point(model, rng)
        np.testing.assert_allclose(mg.evaluate_constraints(p, x[nlmap.var_perm]),
                                   constraint_values(model, x)[nlmap.con_perm], rtol=1e-13, atol=1e-13)
        for i in range(p.n_objs):
            assert mg.evaluate_objective(p, x[nlmap.var_perm], i) == pytest.approx(objective_values(model, x)[i], rel=1e-13, abs=1e-13)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_ordering_rules_and_header_counts(tmp_path, name):
    """Nonlinear constraints first; variables ordered both / constraints-only / objectives-only / linear."""
    model = MODELS[name]()
    p = mg.read_nl(mg.write_nl(model, tmp_path / name).nl_path)
    h = p.header
    nonlinear_rows = [i for i, e in enumerate(p.con_exprs) if e[0] != "n"]
    assert nonlinear_rows == list(range(h["nlc"]))
    in_cons = set().union(*[_nonlinear_vars(e) for e in p.con_exprs]) if p.con_exprs else set()
    in_objs = set().union(*[_nonlinear_vars(e) for e in p.obj_exprs]) if p.obj_exprs else set()
    both, cons_only, objs_only = in_cons & in_objs, in_cons - in_objs, in_objs - in_cons
    assert both == set(range(len(both)))
    assert cons_only == set(range(len(both), len(in_cons)))
    assert objs_only == set(range(len(in_cons), len(in_cons) + len(objs_only)))
    assert (h["nlvb"], h["nlvc"]) == (len(both), len(in_cons))
    assert h["nlvo"] == (len(in_cons) + len(objs_only) if objs_only else len(both))
    assert h["nzc"] == sum(len(r) for r in p.jacobian)
    assert h["n_eqns"] == int(np.sum(p.con_lb == p.con_ub))
    assert h["n_ranges"] == int(np.sum(np.isfinite(p.con_lb) & np.isfinite(p.con_ub) & (p.con_lb < p.con_ub)))
    assert h["flags"] == 1
    counts = np.bincount([j for row in p.jacobian for j in row], minlength=p.n_vars)
    np.testing.assert_array_equal(p.column_counts, np.cumsum(counts)[:-1])


@pytest.mark.parametrize("binary,comments", VARIANTS)
def test_deterministic_bytes(tmp_path, binary, comments):
    first = mg.write_nl(every_function(), tmp_path / "a", binary=binary, comments=comments)
    second = mg.write_nl(every_function(), tmp_path / "b", binary=binary, comments=comments)
    for ext in (".nl", ".row", ".col"):
        assert first.nl_path.with_suffix(ext).read_bytes() == second.nl_path.with_suffix(ext).read_bytes()


def test_text_and_binary_and_comments_read_the_same(tmp_path):
    model = every_function()
    problems = [mg.read_nl(mg.write_nl(model, tmp_path / f"v{i}", binary=b, comments=c).nl_path)
                for i, (b, c) in enumerate(VARIANTS)]
    for other in problems[1:]:
        assert other.con_exprs == problems[0].con_exprs
        assert other.obj_exprs == problems[0].obj_exprs
        assert other.jacobian == problems[0].jacobian
        assert other.gradients == problems[0].gradients
        np.testing.assert_array_equal(other.con_lb, problems[0].con_lb)


def test_hs071_text_matches_ampl_layout(tmp_path):
    """Our hs071 has AMPL's header counts and segments (compare the corpus' AMPL-written hs071.nl)."""
    model, _ = KNOWN_OPTIMA["hs071"]()
    text = mg.write_nl(model, tmp_path / "hs071").nl_path.read_text().splitlines()
    assert text[1].split("\t")[0] == " 4 2 1 0 1"
    assert text[2].split("\t")[0] == " 2 1"
    assert text[4].split("\t")[0] == " 4 4 4"
    assert text[5].split("\t")[0] == " 0 0 0 1"
    assert text[7].split("\t")[0] == " 8 4"
    assert "r" in text and "b" in text and "k3" in text and "J0 4" in text and "G0 4" in text


def test_row_and_col_names(tmp_path):
    model = every_function()
    nlmap = mg.write_nl(model, tmp_path / "f")
    rows = nlmap.row_path.read_text().splitlines()
    cols = nlmap.col_path.read_text().splitlines()
    assert len(rows) == model.n_cons + 1 and rows[-1] == "obj"
    assert len(cols) == model.n_vars
    assert set(cols) == {f"x[{i}]" for i in range(4)} | {f"y[{i},{j}]" for i in range(3) for j in range(4)}
    assert "trig[2,3]" in rows and "lin[3]" in rows and "neg" in rows
    header = nlmap.nl_path.read_text().splitlines()[8].split("\t")[0].split()
    assert [int(v) for v in header] == [max(map(len, rows)), max(map(len, cols))]


def test_map_round_trip(tmp_path):
    model = every_function()
    nlmap = mg.write_nl(model, tmp_path / "f")
    nlmap.save(tmp_path / "f.map.json")
    again = mg.NLMap.load(tmp_path / "f.map.json")
    np.testing.assert_array_equal(again.var_perm, nlmap.var_perm)
    np.testing.assert_array_equal(again.con_perm, nlmap.con_perm)
    assert again.variables == nlmap.variables and again.constraints == nlmap.constraints
    values = np.arange(model.n_vars, dtype=float)
    np.testing.assert_array_equal(again.to_model_order(values[nlmap.var_perm]), values)


def test_dual_initial_values(tmp_path):
    model, _ = KNOWN_OPTIMA["hs071"]()
    nlmap = mg.write_nl(model, tmp_path / "d", dual_init=np.array([0.5, -2.0]))
    p = mg.read_nl(nlmap.nl_path)
    assert {i: v for i, v in p.duals0.items()} == {int(np.flatnonzero(nlmap.con_perm == 0)[0]): 0.5,
                                                    int(np.flatnonzero(nlmap.con_perm == 1)[0]): -2.0}

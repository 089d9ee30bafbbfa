"""Edge cases of the writer: odd but legal models, and bad models that must fail cleanly."""
from __future__ import annotations

import numpy as np
import pytest

import modelgen as mg
from modelgen.nl import writer


def _roundtrip(model, tmp_path, **kw):
    nlmap = mg.write_nl(model, tmp_path / model.name, **kw)
    return nlmap, mg.read_nl(nlmap.nl_path)


def test_purely_nonlinear_constraint_lists_its_variables_with_zero_coefficients(tmp_path):
    m = mg.Model("nolinear")
    x = m.var("x", 2, init=1)
    m.minimize(x[0] * x[1])
    m.subject_to("c", x[0] * x[1] >= 1)
    _, p = _roundtrip(m, tmp_path)
    assert p.jacobian == [{0: 0.0, 1: 0.0}]
    assert p.gradients == [{0: 0.0, 1: 0.0}]


def test_constant_only_constraint_moves_the_constant_into_its_bounds(tmp_path):
    m = mg.Model("constant")
    x = m.var("x", 2)
    m.minimize(mg.sum(x ** 2))
    m.subject_to("k", x[0] * 0 + 3 <= 5)
    _, p = _roundtrip(m, tmp_path)
    assert p.con_exprs == [("n", 0.0)] and p.jacobian == [{}]
    assert (p.con_lb[0], p.con_ub[0]) == (-np.inf, 2.0)


def test_free_and_one_sided_bounds_and_a_fixed_variable_written_as_a_constant(tmp_path):
    m = mg.Model("bounds")
    x = m.var("x", 4, lb=[-np.inf, 0, -np.inf, 1], ub=[np.inf, np.inf, 3, 2], init=[0, 1, 2, 1.5])
    x.fix(7.0, mask=[False, False, False, True])
    m.minimize(mg.sum(x))
    m.subject_to("free", x[0] + x[1], lb=-np.inf, ub=np.inf)
    nlmap, p = _roundtrip(m, tmp_path)
    lines = nlmap.nl_path.read_text().split("\nb\n")[1].splitlines()[:4]
    assert lines == ["3", "2 0", "1 3", "k2"]
    assert p.n_vars == 3 and list(nlmap.absent) == [3] and list(nlmap.absent_values) == [7.0]
    assert mg.evaluate_objective(p, np.array([1.0, 2.0, 3.0])) == 13.0
    assert p.con_lb[0] == -np.inf and p.con_ub[0] == np.inf
    assert nlmap.nl_path.read_text().split("\nr\n")[1].splitlines()[0] == "3"
    np.testing.assert_array_equal(nlmap.to_model_order(np.array([1.0, 2.0, 3.0])), [1, 2, 3, 7])


def test_maximize_and_several_objectives(tmp_path):
    m = mg.Model("objectives")
    x = m.var("x", 2, lb=0, ub=1)
    m.maximize(x[0] * x[1], name="area")
    m.minimize(x[0] + 2 * x[1] + 5, name="cost")
    _, p = _roundtrip(m, tmp_path)
    assert list(p.obj_sense) == [1, 0]
    assert p.header["nlo"] == 1 and p.n_objs == 2
    assert mg.evaluate_objective(p, np.array([0.5, 0.5]), 1) == pytest.approx(6.5)
    assert p.gradients[1] == {0: 1.0, 1: 2.0}


def test_very_long_names(tmp_path):
    m = mg.Model("long")
    name = "v" + "x" * 400
    x = m.var(name, 2)
    m.minimize(mg.sum(x ** 2))
    m.subject_to("c" * 300, x[0] + x[1] >= 1)
    nlmap, p = _roundtrip(m, tmp_path, comments=True)
    assert nlmap.col_path.read_text().splitlines()[0] == f"{name}[0]"
    assert nlmap.nl_path.read_text().splitlines()[8].split("\t")[0].split() == [str(300), str(len(name) + 3)]
    assert p.n_vars == 2


@pytest.mark.parametrize("bad", ["größe", "x y", "1x", "a#b", ""])
def test_names_that_would_corrupt_files_are_refused(tmp_path, bad):
    m = mg.Model("names")
    with pytest.raises(mg.ModelError, match="not allowed"):
        m.var(bad)
    assert not list(tmp_path.iterdir())


def test_model_without_constraints(tmp_path):
    m = mg.Model("unconstrained")
    x = m.var("x", 3, init=[1, 2, 3])
    m.minimize(mg.sum((x - 1) ** 2))
    nlmap, p = _roundtrip(m, tmp_path)
    assert p.n_cons == 0 and "\nr\n" not in nlmap.nl_path.read_text()
    assert mg.evaluate_objective(p, np.array([1.0, 2.0, 3.0])) == pytest.approx(5.0)


def test_empty_family(tmp_path):
    m = mg.Model("empty")
    x = m.var("x", 2)
    m.minimize(mg.sum(x ** 2))
    m.subject_to("none", x[np.zeros(0, dtype=int)] >= 1)
    _, p = _roundtrip(m, tmp_path)
    assert p.n_cons == 0


def test_variable_of_another_model_is_an_undefined_variable():
    other = mg.Model("other").var("z", 2)
    m = mg.Model("m")
    x = m.var("x", 2)
    with pytest.raises(mg.ModelError, match="not defined in this model"):
        m.subject_to("c", x + other >= 1)


def test_nan_coefficient_and_infinite_constant_are_refused():
    m = mg.Model("bad")
    x = m.var("x", 3)
    p = np.array([1.0, np.nan, 2.0])
    with pytest.raises(mg.ModelError, match=r"constraint c\[1\] has a NaN coefficient"):
        m.subject_to("c", p * x >= 1)
    with pytest.raises(mg.ModelError, match="infinite constant"):
        m.subject_to("d", x ** 2 + np.inf >= 1)
    with pytest.raises(mg.ModelError, match="NaN"):
        m.subject_to("e", x * x * np.array([1.0, np.nan, 1.0]) >= 1)
    with pytest.raises(mg.ModelError, match=r"constraint f\[0\] has a NaN constant"):
        m.subject_to("f", x >= np.nan)
    with pytest.raises(mg.ModelError, match="NaN bound"):
        m.subject_to("f", x, lb=np.nan)
    with pytest.raises(mg.ModelError, match="NaN bound"):
        m.var("w", 2, lb=np.nan)
    with pytest.raises(mg.ModelError, match="lower bound exceeds"):
        m.subject_to("g", x, lb=2, ub=1)
    assert m.n_cons == 0


def test_chained_comparison_gives_a_clear_message():
    m = mg.Model("chain")
    x = m.var("x")
    with pytest.raises(TypeError, match="lb=lo, ub=hi"):
        m.subject_to("c", 1 <= x ** 2 <= 4)


def test_failed_write_leaves_no_file_behind(tmp_path, monkeypatch):
    m = mg.Model("fails")
    x = m.var("x", 3)
    m.minimize(mg.sum(x ** 2))
    m.subject_to("c", x >= 1)
    previous = mg.write_nl(m, tmp_path / "fails").nl_path.read_bytes()

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(writer._Text, "entries", broken)
    with pytest.raises(OSError, match="No space left"):
        mg.write_nl(m, tmp_path / "fails")
    with pytest.raises(OSError):
        mg.write_nl(m, tmp_path / "fresh")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fails.col", "fails.nl", "fails.row"]
    assert (tmp_path / "fails.nl").read_bytes() == previous


def test_numbers_read_back_to_the_same_double(tmp_path):
    values = np.array([0.1, 1 / 3, 1e-300, 6.02214076e23, -2.5, 2.0**60 + 1, 5e-324, np.pi])
    m = mg.Model("numbers")
    x = m.var("x", len(values))
    m.minimize(mg.sum(values * x ** 2))
    m.subject_to("c", values * x >= values)
    _, p = _roundtrip(m, tmp_path)
    np.testing.assert_array_equal(p.con_lb, values)
    assert [p.jacobian[i][i] for i in range(len(values))] == values.tolist()


def test_folding_leaves_no_trivial_operators(tmp_path):
    m = mg.Model("fold")
    x = m.var("x", 2)
    e = (x * 1 + 0) / 1 - 0 + 2 * 3 * x * 0
    assert isinstance(e, mg.VarArray) or e.shape == (2,)
    m.minimize(mg.sum((x ** 1) * (np.ones(2) * 2)))
    m.subject_to("c", e >= 1)
    _, p = _roundtrip(m, tmp_path)
    assert p.header["nlc"] == 0 and p.header["nlo"] == 0


def test_repeated_variables_in_a_row_are_merged(tmp_path):
    m = mg.Model("repeats")
    x = m.var("x", 3)
    i, j = np.array([0, 1, 2]), np.array([0, 2, 1])
    m.minimize(mg.sum(x ** 2))
    m.subject_to("diff", 2 * x[i] - 2 * x[j] + x[0] >= 0)
    m.subject_to("mixed", x[i] * x[j] + x[i] - x[j] <= 4)
    _, p = _roundtrip(m, tmp_path)
    rows = dict(zip(["mixed[0]", "mixed[1]", "mixed[2]", "diff[0]", "diff[1]", "diff[2]"], p.jacobian))
    assert rows["diff[0]"] == {0: 1.0}
    assert rows["diff[1]"] == {0: 1.0, 1: 2.0, 2: -2.0}
    assert rows["mixed[0]"] == {0: 0.0}
    assert rows["mixed[1]"] == {1: 1.0, 2: -1.0}

"""Suffixes sent to the solver: ``Model.suffix`` on variables, constraint families and objectives,
written as S segments (text and binary), read back, listed by ``modelgen show``."""
from __future__ import annotations

import numpy as np
import pytest

import modelgen as mg
from modelgen.nl.listing import listing
from modelgen.nl.writer import NLSuffix


def suffix_model() -> mg.Model:
    m = mg.Model("suffixes")
    x = m.var("x", (2, 3), lb=-1, ub=1)
    y = m.var("y", 2, integer=True, lb=0, ub=9)
    m.minimize(mg.sum(x ** 2) + mg.sum(y))
    m.subject_to("lin", x[:, 0] + y >= 0)
    m.subject_to("sq", x[0] ** 2 + x[1] ** 2 <= 1.5)
    m.suffix("priority", y, [3, 7])
    m.suffix("priority", x, np.arange(6).reshape(2, 3))
    m.suffix("scaling", "sq", [0.5, 0.25, 2.0])
    m.suffix("scaling", m.constraints["lin"], 4.0)
    m.suffix("objweight", m.objectives[0], 2)
    return m


@pytest.mark.parametrize("binary", [False, True])
def test_suffixes_round_trip_in_nl_order(tmp_path, binary):
    model = suffix_model()
    nlmap = mg.write_nl(model, tmp_path / "s", binary=binary)
    p = mg.read_nl(nlmap.nl_path)
    assert set(p.suffixes) == {("var", "priority"), ("con", "scaling"), ("obj", "objweight")}
    priority = p.suffix("priority")
    assert not priority.real and priority.values.dtype == np.int64
    in_model_order = np.concatenate([np.arange(6), [3, 7]])
    np.testing.assert_array_equal(priority.dense(p.n_vars), in_model_order[nlmap.var_perm])
    assert 0 not in priority.values  # zeros are "no value" and are not written
    scaling = p.suffix("scaling", "con")
    assert scaling.real
    np.testing.assert_array_equal(scaling.dense(p.n_cons), np.array([4.0, 4.0, 0.5, 0.25, 2.0])[nlmap.con_perm])
    weight = p.suffix("objweight", "obj")
    assert not weight.real and weight.index.tolist() == [0] and weight.values.tolist() == [2]
    assert p.segment_counts["S"] == 3


def test_text_and_binary_suffixes_read_the_same(tmp_path):
    text = mg.read_nl(mg.write_nl(suffix_model(), tmp_path / "t").nl_path)
    binary = mg.read_nl(mg.write_nl(suffix_model(), tmp_path / "b", binary=True).nl_path)
    for key, suffix in text.suffixes.items():
        np.testing.assert_array_equal(binary.suffixes[key].index, suffix.index)
        np.testing.assert_array_equal(binary.suffixes[key].values, suffix.values)
        assert binary.suffixes[key].kind == suffix.kind


def test_real_declaration_makes_the_merged_suffix_real(tmp_path):
    m = mg.Model()
    a, b = m.var("a", 2), m.var("b", 2)
    m.minimize(mg.sum(a) + mg.sum(b))
    m.suffix("mix", a, [1, 2])
    m.suffix("mix", b, [0.5, 0])
    p = mg.read_nl(mg.write_nl(m, tmp_path / "mix").nl_path)
    assert p.suffix("mix").real
    np.testing.assert_array_equal(p.suffix("mix").dense(4), [1, 2, 0.5, 0])


def test_model_suffixes_and_passed_suffixes_are_both_written(tmp_path):
    model = suffix_model()
    extra = NLSuffix("ipopt_zL_in", "var", np.linspace(0.0, 1.0, model.n_vars))
    p = mg.read_nl(mg.write_nl(model, tmp_path / "s", suffixes=[extra]).nl_path)
    assert {("var", "priority"), ("var", "ipopt_zL_in")} <= set(p.suffixes)
    with pytest.raises(ValueError, match="given twice"):
        mg.write_nl(model, tmp_path / "s", suffixes=[NLSuffix("priority", "var", np.ones(model.n_vars, int))])


def test_bad_suffix_declarations():
    m = mg.Model()
    x = m.var("x", 3)
    m.minimize(mg.sum(x))
    other = mg.Model().var("x", 3)
    with pytest.raises(mg.ModelError, match="suffix name"):
        m.suffix("bad name", x, 1)
    with pytest.raises(mg.ModelError, match="no constraint family named 'nope'"):
        m.suffix("s", "nope", 1)
    with pytest.raises(mg.ModelError, match="of this model"):
        m.suffix("s", other, 1)
    with pytest.raises(mg.ModelError, match="do not fit"):
        m.suffix("s", x, [1, 2])
    with pytest.raises(mg.ModelError, match="integers or reals"):
        m.suffix("s", x, ["a", "b", "c"])
    with pytest.raises(mg.ModelError, match="32 bits"):
        m.suffix("s", x, [2 ** 40, 0, 0])
    with pytest.raises(mg.ModelError, match="finite"):
        m.suffix("s", x, [np.nan, 0, 0])
    assert m.suffixes == []
    assert m.suffix("flag", x, [True, False, True]).values.dtype == np.int64


def test_listing_and_show_print_suffixes(tmp_path, capsys):
    path = mg.write_nl(suffix_model(), tmp_path / "s").nl_path
    text = listing(mg.read_nl(path))
    assert "# suffixes     scaling (con), objweight (obj), priority (var)" in text
    assert "suffix priority (var, integer, 7 values)\n" in text
    assert "  y[1] = 7;\n" in text and "  x[1,2] = 5;\n" in text
    assert "suffix scaling (con, real, 5 values)\n" in text and "  sq[1] = 0.25;\n" in text
    assert "suffix objweight (obj, integer, 1 values)\n  obj = 2;\n" in text
    limited = listing(mg.read_nl(path), limit=2)
    assert "suffix priority (var, integer, 7 values)\n" in limited and "x[1,2] = 5" not in limited
    from modelgen.cli import main
    assert main(["show", str(path)]) == 0
    assert "suffix scaling (con, real, 5 values)" in capsys.readouterr().out
